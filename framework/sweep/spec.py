"""A sweep file: which runs, over which scenario keys, how many samples.

    base = "paper"                        # a scenario file or a shipped name; "" = the built-in one
    runs = ["gpi+adrc", "st+pid"]         # as compare names them (observer+controller)
    samples = 16                          # draws of the random axes (or repeats, with new seeds)
    seed = 0

    [scenario]                            # keys set for every sample
    duration = 2.0

    [axes]                                # any scenario key, dotted
    "plant_perturbation.mass_scale" = {uniform = [0.7, 1.3]}
    "contact.stiffness" = {grid = [5000.0, 20000.0, 50000.0]}
    "transport.delay_ticks" = {list = [0, 1, 2]}
    "transport.command_delay_ticks" = {list = [0, 1, 1]}

``certify = ["ellipsoid", "riccati"]`` (optional) sets, for every GPI+ADRC-type run, the
certificate of those tuners for the disturbance the run measured beside its measured bound
(certificate_check.py; columns ``certified_bound_<method>``).

An axis is a ``grid`` (grids multiply: every combination is a point), a ``list`` (the lists
go together, their k-th values one point, like zip: they are of one length, and multiply
with the grids), or a distribution drawn once per sample: ``uniform = [a, b]``,
``normal = [mu, sigma]``, ``loguniform = [a, b]`` (0 < a < b). A sweep has (product of the
grids) x (the lists' length) x ``samples`` samples, numbered point by point. Sample i's seed
-- the scenario's ``seed`` and the stream its random axes are drawn from -- is derived from
the sweep's seed and i alone, so a sample gives the same metrics on every executor, in any
order, on any worker count.
"""

from __future__ import annotations

import hashlib
import importlib.resources as ir
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core import registry, toml
from ..core.errors import ConfigError, UserError
from ..core.transport import SIMULATOR
from ..run import transports
from ..run.runner import run_label
from ..run.scenario import Scenario, build

TOP_KEYS = ("base", "runs", "samples", "seed", "scenario", "axes", "certify")
DISTRIBUTIONS = {"uniform": 2, "normal": 2, "loguniform": 2}
KINDS = ("grid", "list", *DISTRIBUTIONS)


@dataclass(frozen=True)
class Axis:
    key: str                 # the dotted scenario key, as written in the file
    kind: str                # grid, list, uniform, normal, loguniform
    values: tuple            # the grid's or list's values, or the distribution's parameters

    @property
    def random(self) -> bool:
        return self.kind in DISTRIBUTIONS

    def draw(self, rng: np.random.Generator):
        a, b = self.values
        if self.kind == "uniform":
            return float(rng.uniform(a, b))
        if self.kind == "normal":
            return float(rng.normal(a, b))
        return float(math.exp(rng.uniform(math.log(a), math.log(b))))


@dataclass(frozen=True)
class Sample:
    index: int
    seed: int
    values: dict             # axis key -> value

    def overrides(self, spec: "SweepSpec") -> dict:
        """Scenario overrides of this sample: the sweep's [scenario], its axis values, its seed."""
        return {**spec.scenario, **self.values, "seed": self.seed}


@dataclass(frozen=True)
class SweepSpec:
    base: str
    runs: tuple[tuple[str, str], ...]
    samples: int
    seed: int
    scenario: dict           # dotted key -> value
    axes: tuple[Axis, ...]
    source: str = ""
    base_dir: str = ""
    certify: tuple[str, ...] = ()   # tuners whose certificate each GPI+ADRC run is checked against

    @property
    def grid(self) -> list[dict]:
        """Every point (axis key -> value) of the grids and lists, in order; one empty point
        without them."""
        grids = [a for a in self.axes if a.kind == "grid"]
        lists = [a for a in self.axes if a.kind == "list"]
        together = [dict(zip((a.key for a in lists), values)) for values in zip(*(a.values for a in lists))] or [{}]
        return [{**dict(zip((a.key for a in grids), combo)), **row}
                for combo in itertools.product(*(a.values for a in grids)) for row in together]

    @property
    def size(self) -> int:
        return len(self.grid) * self.samples

    def sample(self, index: int) -> Sample:
        if not 0 <= index < self.size:
            raise IndexError(f"sample {index} of a sweep of {self.size}")
        point, s = divmod(index, self.samples)
        seed = sample_seed(self.seed, index)
        rng = np.random.default_rng([self.seed, index])
        values = dict(self.grid[point])
        for axis in self.axes:
            if axis.random:
                values[axis.key] = axis.draw(rng)
        return Sample(index, seed, {a.key: values[a.key] for a in self.axes})

    @property
    def base_path(self) -> str | None:
        """The base scenario as Scenario.load takes it: a file (next to the sweep file first),
        a shipped name, or None (the built-in one)."""
        path = self.base or None
        if path is not None and self.base_dir and not Path(path).is_absolute() and (Path(self.base_dir) / path).is_file():
            path = str(Path(self.base_dir) / path)
        return path

    def scenario_of(self, sample: Sample | None = None) -> Scenario:
        """Sample ``sample``'s scenario; None: the base with the sweep's [scenario] keys only,
        which the axes complete (so it is not checked as a whole scenario)."""
        if sample is None:
            return Scenario.load(self.base_path, dict(self.scenario), check=False)
        return Scenario.load(self.base_path, sample.overrides(self))

    def as_dict(self) -> dict:
        """The sweep as written (normalised): what sweep.toml keeps and what identifies it."""
        out = {"base": self.base, "runs": [run_label(*r) for r in self.runs], "samples": self.samples,
               "seed": self.seed, "scenario": dict(self.scenario),
               "axes": {a.key: {a.kind: list(a.values)} for a in self.axes}}
        if self.certify:
            out["certify"] = list(self.certify)
        return out

    @property
    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.as_dict(), sort_keys=True).encode()).hexdigest()[:16]


def sample_seed(seed: int, index: int) -> int:
    """The scenario seed of sample ``index``: from the sweep's seed and the index alone."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1, dtype=np.uint32)[0])


def shipped() -> dict:
    """The studies shipped in framework/run/scenarios/sweeps/, by name ('mass-inertia' for
    mass_inertia.toml)."""
    folder = ir.files("biped_adrc.run") / "scenarios" / "sweeps"
    return {p.name[:-5].replace("_", "-"): p for p in sorted(folder.iterdir(), key=lambda p: p.name)
            if p.name.endswith(".toml")}


def load(path) -> SweepSpec:
    """The sweep file at ``path`` (or a shipped study's name: a file of that name wins),
    checked: one-line errors naming the file and the key."""
    names = shipped()
    if not Path(path).is_file() and str(path) in names:
        table = toml.loads(names[str(path)].read_text(), f"shipped study '{path}'")
        return parse(table, f"shipped study '{path}'")
    if not Path(path).exists():
        raise ConfigError(f"sweep file not found (nor a shipped study: {', '.join(names)})", str(path))
    table = toml.read(path, "sweep file")
    return parse(table, str(path), str(Path(path).resolve().parent))


def parse(table: dict, where: str, base_dir: str = "") -> SweepSpec:
    unknown = sorted(set(table) - set(TOP_KEYS))
    if unknown:
        raise ConfigError(f"unknown key; allowed: {', '.join(TOP_KEYS)}", f"{where}: {unknown[0]}")
    base = table.get("base", "")
    if not isinstance(base, str):
        raise ConfigError(f"must be a scenario file or a shipped scenario's name, got {base!r}", f"{where}: base")
    runs = _runs(table.get("runs", ["gpi+adrc"]), f"{where}: runs")
    samples = table.get("samples", 1)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ConfigError(f"must be a whole number >= 1, got {samples!r}", f"{where}: samples")
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"must be a non-negative integer, got {seed!r}", f"{where}: seed")
    scenario = _flatten(table.get("scenario", {}), f"{where}: [scenario]")
    axes_table = table.get("axes", {})
    if not isinstance(axes_table, dict):
        raise ConfigError("must be a table of scenario key = {grid | list | uniform | normal | loguniform = ...}",
                          f"{where}: [axes]")
    axes = tuple(_axis(key, spec, f"{where}: [axes] {key}") for key, spec in _flatten_axes(axes_table).items())
    lengths = {a.key: len(a.values) for a in axes if a.kind == "list"}
    if len(set(lengths.values())) > 1:
        first, *_, other = lengths
        raise ConfigError(f"lists go together and need one length: {first} has {lengths[first]} values, "
                          f"{other} {lengths[other]}", f"{where}: [axes]")
    certify = _certify(table.get("certify", []), f"{where}: certify")
    spec = SweepSpec(base, runs, samples, seed, scenario, axes, where, base_dir, certify)
    check_keys(spec, where)
    return spec


def check_keys(spec: SweepSpec, where: str) -> None:
    """Every axis and [scenario] key is one the scenario takes: the first sample is built (not
    run) for the first run, so an unknown table or key, or a value of the wrong kind, is the
    scenario's one-line error, naming the sweep file's key, before anything runs."""
    try:
        Scenario.load(spec.base_path)
    except UserError as exc:
        raise ConfigError(str(exc), f"{where}: base") from None
    sample = spec.sample(0)
    try:
        build(spec.scenario_of(sample), *spec.runs[0])
    except UserError as exc:
        message = exc.message if isinstance(exc, ConfigError) else str(exc)
        raise ConfigError(message, f"{where}: {_culprit(spec, sample)}") from None
    transports.require(spec.scenario_of(), SIMULATOR, "sweep")
    for name in {point["transport.name"] for point in spec.grid if "transport.name" in point}:
        transports.check_kind(name, SIMULATOR, "sweep", f"{where}: [axes] transport.name")


def _culprit(spec: SweepSpec, sample: Sample) -> str:
    """The first key of a failing sample 0 that fails alone; 'sample 0' when only together."""
    keys = [("[scenario]", k, v) for k, v in spec.scenario.items()] + [("[axes]", k, v) for k, v in sample.values.items()]
    for table, key, value in keys:
        try:
            build(Scenario.load(spec.base_path, {key: value}), *spec.runs[0])
        except UserError:
            return f"{table} {key} = {json.dumps(value)}" if table == "[axes]" else f"{table} {key}"
    return "sample 0"


def _certify(value, where: str) -> tuple[str, ...]:
    tuners = registry.names("tuner")
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"must be a list of tuner names such as [\"ellipsoid\", \"riccati\"], got {value!r}", where)
    for name in value:
        if name not in tuners:
            raise ConfigError(f"unknown tuner '{name}'; installed: {', '.join(tuners)}", where)
    return tuple(dict.fromkeys(value))


def _runs(value, where: str) -> tuple[tuple[str, str], ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"must be a list of runs such as [\"gpi+adrc\", \"st+pid\"], got {value!r}", where)
    out = []
    for label in value:
        observer, plus, controller = label.partition("+")
        if not plus:
            raise ConfigError(f"{label!r}: a run is observer+controller, e.g. 'gpi+adrc'", where)
        for kind, name in (("observer", observer), ("controller", controller)):
            if name not in registry.names(kind):
                raise ConfigError(f"{label!r}: unknown {kind} '{name}'; installed: {', '.join(registry.names(kind))}",
                                  where)
        out.append((observer, controller))
    return tuple(dict.fromkeys(out))


def _flatten(table, where: str, prefix: str = "") -> dict:
    """{a: {b: 1}} -> {'a.b': 1}; the leaves of a [scenario] table as dotted overrides. A
    plugin's name comes first in its table, so that setting it does not clear the others."""
    if not isinstance(table, dict):
        raise ConfigError("must be a table", where)
    out = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict) and value and not _is_axis(value):
            out.update(_flatten(value, where, dotted + "."))
        else:
            out[dotted] = value
    return dict(sorted(out.items(), key=lambda kv: not kv[0].endswith((".name", ".model"))))


def _is_axis(value: dict) -> bool:
    return len(value) == 1 and next(iter(value)) in KINDS


def _flatten_axes(table: dict, prefix: str = "") -> dict:
    """Axes may be written dotted ("contact.stiffness" = {...}) or nested ([axes.contact])."""
    out = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict) and not _is_axis(value) and all(isinstance(v, dict) for v in value.values()) \
                and value:
            out.update(_flatten_axes(value, dotted + "."))
        else:
            out[dotted] = value
    return out


def _axis(key: str, spec, where: str) -> Axis:
    if not isinstance(spec, dict) or len(spec) != 1:
        raise ConfigError(f"needs one of {', '.join(KINDS)}, e.g. {{grid = [1.0, 2.0]}}, got {spec!r}", where)
    kind, values = next(iter(spec.items()))
    if kind not in KINDS:
        raise ConfigError(f"'{kind}' is not allowed; allowed: {', '.join(KINDS)}", where)
    if not isinstance(values, list):
        raise ConfigError(f"{kind} takes a list, got {values!r}", where)
    if kind in ("grid", "list"):
        if not values:
            raise ConfigError(f"a {kind} of zero values", where)
        return Axis(key, kind, tuple(values))
    arity = DISTRIBUTIONS[kind]
    if len(values) != arity or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                                       for v in values):
        raise ConfigError(f"{kind} takes {arity} numbers, got {values!r}", where)
    a, b = (float(v) for v in values)
    if kind == "normal" and not b >= 0:
        raise ConfigError(f"normal = [mu, sigma] needs sigma >= 0, got {values!r}", where)
    if kind in ("uniform", "loguniform") and not a < b:
        raise ConfigError(f"{kind} = [a, b] needs a < b, got {values!r}", where)
    if kind == "loguniform" and not a > 0:
        raise ConfigError(f"loguniform = [a, b] needs 0 < a, got {values!r}", where)
    return Axis(key, kind, (a, b))
