"""docs/config-reference.md is generated from the parameter dataclasses: it must equal what
`biped-adrc plugins --reference --builtin` prints, so it cannot go stale."""

from pathlib import Path

import pytest

from biped_adrc.apps import plugins_cmd
from biped_adrc.core import params, registry
from biped_adrc.run import scenario

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "docs" / "config-reference.md"


def test_committed_reference_is_the_generators_output(cli):
    res = cli("plugins", "--reference", "--builtin")
    assert res.returncode == 0, res.stderr
    assert COMMITTED.read_text() == res.stdout, (
        "docs/config-reference.md is stale: regenerate it with "
        "`biped-adrc plugins --reference --builtin > docs/config-reference.md`")


def test_reference_has_every_scenario_key_and_every_builtin_parameter():
    text = plugins_cmd.reference(builtin=True)
    for table, keys in scenario.TABLE_KEYS.items():
        section = text.split(f"### [{table}]\n", 1)[1].split("\n### ", 1)[0]
        for key in keys:
            assert f"| `{key}` |" in section, f"[{table}] {key}"
    for kind in registry.KINDS:
        for name in registry.names(kind):
            if not plugins_cmd.is_builtin(kind, name):
                assert f"#### {name}\n" not in text
                continue
            section = text.split(f"#### {name}\n", 1)[1].split("\n#### ", 1)[0]
            for row in params.describe(registry.load(kind, name).Params):
                assert f"| `{row['name']}` |" in section, f"{kind} {name}: {row['name']}"


def test_a_scenario_key_without_a_description_stops_the_generator(monkeypatch):
    keys = {**scenario.TABLE_KEYS, "robot": scenario.TABLE_KEYS["robot"] | {"new_key"}}
    monkeypatch.setattr(scenario, "TABLE_KEYS", keys)
    with pytest.raises(RuntimeError, match="new_key"):
        plugins_cmd.reference(builtin=True)


def test_defaults_are_written_as_in_a_scenario_file():
    assert [plugins_cmd.toml(v) for v in (True, "zoh", (1.0, 2), None, 0.005, {})] == \
        ["true", '"zoh"', "[1.0, 2]", "(none)", "0.005", "{}"]
