"""docs/config-reference.md is generated from the parameter dataclasses: it must equal what
`biped-adrc plugins --reference --builtin` prints, so it cannot go stale."""

from pathlib import Path

from biped_adrc.apps import plugins_cmd
from biped_adrc.core import params, registry
from biped_adrc.run import schema

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "docs" / "config-reference.md"


def test_committed_reference_is_the_generators_output(cli):
    res = cli("plugins", "--reference", "--builtin")
    assert res.returncode == 0, res.stderr
    assert COMMITTED.read_text() == res.stdout, (
        "docs/config-reference.md is stale: regenerate it with "
        "`biped-adrc plugins --reference --builtin > docs/config-reference.md`")


def _section(text: str, heading: str) -> str:
    return text.split(f"{heading}\n", 1)[1].split("\n### ", 1)[0].split("\n## ", 1)[0]


def test_reference_has_every_scenario_key_and_every_builtin_parameter():
    text = plugins_cmd.reference(builtin=True)
    for table in schema.TABLES:
        section = _section(text, f"### [[{table.key}]]" if table.array else f"### [{table.key}]")
        assert table.what[1:] in section, table.key
        for row in params.describe(table.params) if table.params else []:
            assert f"| `{row['name']}` |" in section, f"[{table.key}] {row['name']}"
    for model, cls in schema.BY_KEY["contact"].models.items():
        section = _section(text, f'#### model = "{model}"')
        for row in params.describe(cls.Params):
            assert f"| `{row['name']}` |" in section, f"[contact] model {model}: {row['name']}"
    top = _section(text, "### Top level")
    assert all(f"| `{key}` |" in top for key in ("duration", "seed"))
    assert all(f"| `[{key}]` |" in top for key in schema.top_keys() if key in schema.BY_KEY)
    for kind in registry.KINDS:
        for name in registry.names(kind):
            if not plugins_cmd.is_builtin(kind, name):
                assert f"#### {name}\n" not in text
                continue
            section = text.split(f"#### {name}\n", 1)[1].split("\n#### ", 1)[0]
            for row in params.describe(registry.load(kind, name).Params):
                assert f"| `{row['name']}` |" in section, f"{kind} {name}: {row['name']}"


def test_the_scenario_keys_are_declared_once():
    """The reference and the loading read the same declaration: apps/plugins_cmd.py keeps no
    list of the scenario's keys of its own."""
    source = Path(plugins_cmd.__file__).read_text()
    for key in ("q0_spread", "input_gain", "control_period", "torso_min_height", "force"):
        assert f'"{key}"' not in source, key


def test_defaults_are_written_as_in_a_scenario_file():
    assert [plugins_cmd.toml(v) for v in (True, "zoh", (1.0, 2), None, 0.005, {})] == \
        ["true", '"zoh"', "[1.0, 2]", "(none)", "0.005", "{}"]
