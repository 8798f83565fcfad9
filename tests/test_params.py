"""A plugin's parameters as its Params dataclass declares them (framework/core/params.py):
a wrong-typed value of any annotation a Params may use, a key with no default left out, or
a plugin class whose Params is missing or unusable is a one-line error, never a traceback."""

import math
import os
import shutil
import subprocess
import sys
import textwrap
from dataclasses import dataclass, field
from typing import Literal

import pytest

from biped_adrc.core import params
from biped_adrc.core.errors import ConfigError


@dataclass(frozen=True)
class Every:
    table: dict[str, float] = field(default_factory=dict)
    anything: dict = field(default_factory=dict)
    pair: tuple[float, str] = (0.0, "a")
    rows: tuple[tuple[float, ...], ...] = ()
    some: tuple[float, ...] | None = None
    mode: Literal["a", "b"] = "a"
    counts: list[int] = field(default_factory=list)
    flag: bool = False


@pytest.mark.parametrize("key, value, message", [
    ("table", 3, "[t] table: must be a table, got 3"),
    ("table", {"x": "y"}, "[t] table.x: must be a number, got 'y'"),
    ("anything", [1], "[t] anything: must be a table, got [1]"),
    ("pair", [1.0], "[t] pair: needs a list of 2 values (float, str), got [1.0]"),
    ("pair", [1.0, 2], "[t] pair: must be a string, got 2"),
    ("rows", [[1.0], "x"], "[t] rows: must be a list, got 'x'"),
    ("rows", [[1.0, "x"]], "[t] rows: must be a number, got 'x'"),
    ("some", [1.0, math.nan], "[t] some: is NaN"),
    ("some", "x", "[t] some: 'x' must be one of: tuple[float, ...] | NoneType"),
    ("mode", "c", "[t] mode: 'c' is not allowed; allowed: 'a', 'b'"),
    ("counts", [1, 2.5], "[t] counts: must be an integer, got 2.5"),
    ("flag", 1, "[t] flag: must be true or false, got 1"),
])
def test_a_wrong_typed_value_of_any_annotation_is_a_one_line_error(key, value, message):
    with pytest.raises(ConfigError) as err:
        params.build(Every, {key: value}, "[t]")
    assert str(err.value) == message


def test_values_are_given_as_their_annotations_say():
    got = params.build(Every, {"table": {"x": 1}, "pair": [1, "b"], "rows": [[1, 2], []], "counts": [3]}, "[t]")
    assert got.table == {"x": 1.0} and got.pair == (1.0, "b") and got.rows == ((1.0, 2.0), ()) and got.counts == (3,)


def test_a_key_with_no_default_must_be_given():
    @dataclass(frozen=True)
    class Needs:
        gain: float
    with pytest.raises(ConfigError, match=r"^\[t\] gain: needs a value \(it has no default\)$"):
        params.build(Needs, {}, "[t]")


def test_a_params_class_that_cannot_be_read_is_a_one_line_error():
    class Plain:
        gain = 1.0

    @dataclass(frozen=True)
    class Unreadable:
        gain: "Missing" = 1.0          # noqa: F821 - a name its module lacks

    class NoParams:
        pass

    for cls, needle in ((Plain, "is not a dataclass"), (Unreadable, "cannot be read")):
        with pytest.raises(ConfigError, match=needle):
            params.build(cls, {}, "[t]")
        with pytest.raises(ConfigError, match=needle):
            params.describe(cls)
    with pytest.raises(ConfigError, match="declares no Params"):
        params.of(NoParams, "[observer] name")


BROKEN = textwrap.dedent('''
    from dataclasses import dataclass, field

    from biped_adrc.api import Observer


    class NoParams(Observer):
        pass


    class PlainParams(Observer):
        class Params:
            bandwidth = 1.0


    class UnreadableParams(Observer):
        @dataclass(frozen=True)
        class Params:
            bandwidth: "Missing" = 1.0


    class TypedParams(Observer):
        @dataclass(frozen=True)
        class Params:
            weights: dict[str, float] = field(default_factory=dict)
            window: tuple[float, float] = (0.0, 1.0)
            rows: tuple[tuple[float, ...], ...] = ()
''')


@pytest.fixture
def broken_plugins(tmp_path):
    """A package on PYTHONPATH registering observers whose Params are missing or unusable."""
    (tmp_path / "broken_plugins.py").write_text(BROKEN)
    info = tmp_path / "broken_plugins-0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugins\nVersion: 0\n")
    (info / "entry_points.txt").write_text(
        "[biped_adrc.observers]\nno-params = broken_plugins:NoParams\nplain-params = broken_plugins:PlainParams\n"
        "unreadable = broken_plugins:UnreadableParams\ntyped = broken_plugins:TypedParams\n")
    exe = shutil.which("biped-adrc")
    base = [exe] if exe else [sys.executable, "-m", "biped_adrc.apps.cli"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(tmp_path), os.environ.get("PYTHONPATH")])),
           "PYTHONWARNINGS": "ignore"}
    return lambda *args: subprocess.run([*base, *map(str, args)], capture_output=True, text=True, cwd=tmp_path,
                                        env=env, timeout=300)


def _one_line(res, *needles):
    assert res.returncode == 2, (res.returncode, res.stderr)
    err = res.stderr.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    for n in needles:
        assert n in err, (n, err)


@pytest.mark.parametrize("name, needle", [("no-params", "declares no Params"),
                                          ("plain-params", "is not a dataclass"),
                                          ("unreadable", "cannot be read")])
def test_a_plugin_without_usable_params_is_a_one_line_error(broken_plugins, name, needle):
    _one_line(broken_plugins("simulate", "--set", f"observer.name={name}", "--duration", "0.01", "--quiet"),
              "[observer] name", needle)
    _one_line(broken_plugins("plugins", "--describe", name), needle)


@pytest.mark.parametrize("value, needle", [("weights=3", "[observer] weights: must be a table"),
                                           ("weights={a=\"x\"}", "[observer] weights.a: must be a number"),
                                           ("window=[1.0]", "[observer] window: needs a list of 2 values"),
                                           ("rows=[[1.0],2.0]", "[observer] rows: must be a list, got 2.0")])
def test_a_wrong_typed_plugin_value_is_a_one_line_error(broken_plugins, value, needle):
    _one_line(broken_plugins("simulate", "--set", "observer.name=typed", "--set", f"observer.{value}",
                             "--duration", "0.01", "--quiet"), needle)
