"""The scenario file's one declaration (framework/run/schema.py): it checks a scenario and
writes the reference, a plugin's parameters have one place, and build() is a few short
steps."""

import ast
import dataclasses
import inspect
import json
from dataclasses import dataclass, field

import pytest

from biped_adrc.apps import plugins_cmd
from biped_adrc.core import params
from biped_adrc.core.errors import ConfigError
from biped_adrc.run import scenario as scenario_mod
from biped_adrc.run import schema
from biped_adrc.run.scenario import Scenario, build

TABLE_CLASSES = [schema.TopLevel] + [t.params for t in schema.TABLES if t.params]


@pytest.mark.parametrize("cls", TABLE_CLASSES, ids=lambda c: c.__name__)
def test_every_scenario_key_is_declared_with_a_default_help_and_unit(cls):
    assert dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen
    for f in dataclasses.fields(cls):
        assert f.metadata.get("help"), f"{cls.__name__}.{f.name} has no help"
        assert "unit" in f.metadata, f"{cls.__name__}.{f.name} has no unit"
    assert params.describe(cls)            # every annotation readable


def test_the_schema_declares_every_table_a_shipped_scenario_uses():
    for name in scenario_mod.shipped():
        config = Scenario.load(name).config
        assert set(config) <= set(schema.top_keys()), name


def test_a_key_added_to_the_declaration_is_taken_and_documented(monkeypatch):
    """One declaration: a new field of [compare] is accepted by a scenario, typed, and in the
    reference, with nothing else changed."""

    @dataclass(frozen=True)
    class Wider(schema.CompareTable):
        repeats: int = field(default=1, metadata={"help": "how many times", "unit": ""})

    wider = dataclasses.replace(schema.BY_KEY["compare"], params=Wider)
    monkeypatch.setattr(schema, "TABLES", tuple(wider if t.key == "compare" else t for t in schema.TABLES))
    monkeypatch.setitem(schema.BY_KEY, "compare", wider)
    assert Scenario.load(None, {"compare.repeats": 3}).table("compare").repeats == 3
    with pytest.raises(ConfigError, match=r"\[compare\] repeats: must be an integer, got 'x'"):
        Scenario.load(None, {"compare.repeats": "x"})
    section = plugins_cmd.reference(builtin=True).split("### [compare]\n", 1)[1]
    assert "| `repeats` | int | `1` |  | how many times |" in section


# --- one place for a plugin's parameters --------------------------------------------------------

def test_setting_the_main_controllers_other_table_sets_the_main_controller():
    """planar-walk-rigid's [controller] is hzd-adrc at 20 rad/s: an override through
    [controllers.hzd-adrc] reaches it instead of being dropped."""
    s = Scenario.load("planar-walk-rigid", {"controllers.hzd-adrc.bandwidth": 10.0})
    assert s.plugin_table("controller")[1]["bandwidth"] == 10.0
    assert "hzd-adrc" not in s.config["controllers"]                      # one place
    assert s.plugin_table("controller", "hzd-pd")[1] == {"bandwidth": 20.0}  # compare's other runs as before


def test_both_overrides_run_the_same_loop(cli):
    def run(*extra):
        res = cli("simulate", "planar-walk-rigid", "--duration", "0.05", *extra, "--json", "-", "--quiet")
        assert res.returncode == 0, res.stderr
        return json.loads(res.stdout)["run"]
    other = run("--set", "controllers.hzd-adrc.bandwidth=10")
    assert other == run("--set", "controller.bandwidth=10")
    assert other != run()


def test_a_file_that_gives_a_key_in_both_places_with_two_values_is_a_one_line_error(cli, tmp_path):
    path = tmp_path / "both.toml"
    path.write_text('[observer]\nname = "gpi"\nbandwidth = 150.0\n[observers.gpi]\nbandwidth = 100.0\n')
    res = cli("simulate", path, "--duration", "0.01", "--quiet")
    err = res.stderr.strip()
    assert res.returncode == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "both.toml: [observers.gpi] bandwidth: 100.0 here and 150.0 in [observer]" in err and "give it once" in err
    path.write_text('[observer]\nname = "gpi"\nbandwidth = 150.0\n[observers.gpi]\nbandwidth = 150.0\n')
    assert Scenario.load(str(path)).plugin_table("observer")[1]["bandwidth"] == 150.0


def test_a_files_table_for_the_main_plugin_is_its_table(tmp_path):
    """A file's [observers.gpi], the built-in scenario's main observer: over the built-in
    [observer] (a later layer), not under it."""
    path = tmp_path / "s.toml"
    path.write_text("[observers.gpi]\nbandwidth = 100.0\n")
    assert Scenario.load(str(path)).plugin_table("observer") == ("gpi", {"order": 2, "bandwidth": 100.0},
                                                               f"{path}: [observer]")


def test_naming_another_main_plugin_starts_from_its_table_and_later_keys_win():
    s = Scenario.load(None, {"observer.name": "st", "observer.lipschitz": 500.0})
    assert s.plugin_table("observer")[1] == {"variant": "observer", "lipschitz": 500.0}
    s = Scenario.load(None, {"observer.name": "st", "observers.st.lipschitz": 700.0})
    assert s.plugin_table("observer")[1] == {"variant": "observer", "lipschitz": 700.0}
    assert Scenario.load(None).plugin_table("observer", "st")[1] == {"variant": "observer", "lipschitz": 300.0}


# --- build() in steps ---------------------------------------------------------------------------

def test_build_is_a_few_short_steps():
    tree = ast.parse(inspect.getsource(scenario_mod))
    lengths = {f.name: f.end_lineno - f.lineno + 1 for f in ast.walk(tree) if isinstance(f, ast.FunctionDef)}
    assert all(n < 40 for n in lengths.values()), {k: n for k, n in lengths.items() if n >= 40}
    calls = {c.func.id for c in ast.walk(next(f for f in ast.walk(tree) if getattr(f, "name", "") == "build"))
             if isinstance(c, ast.Call) and isinstance(c.func, ast.Name)}
    assert {"robots", "actuation", "plugins", "connect"} <= calls


def test_an_experiment_is_built_as_before():
    exp = build(Scenario.load(None, {"duration": 0.1}))
    assert exp.names == {"reference": "gait", "observer": "gpi", "controller": "adrc", "transport": "sim"}
    assert exp.saturation.limit.tolist() == [1000.0] * 7 and exp.context.period == 0.005
    assert exp.observer.params.bandwidth == 150.0 and exp.controller.params.bandwidth == 20.0
    assert exp.plant.contact.params.stiffness == 5000.0
