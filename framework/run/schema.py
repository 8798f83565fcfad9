"""The scenario file, declared once: every table, and each of the scenario's own keys as a
field of a frozen dataclass (type, default, help, unit, and a ``validate()``), as a plugin
declares its ``Params``. Loading checks a scenario against it, ``--set`` reads from it which
key chooses what a table's other keys belong to, and ``biped-adrc plugins --reference``
(docs/config-reference.md) prints it; every error about a key reads as core/params.py
words it: ``FILE: [table] key: what is allowed``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Literal

from ..core import params
from ..core.errors import ConfigError
from ..model.contact import MODELS as CONTACT_MODELS
from ..model.contact import contact_params
from ..model.fall import FallParams
from ..model.perturbation import PlantPerturbation
from ..model.push import Push, pushes_from
from ..model.robot import DEFAULT_URDF


@dataclass(frozen=True)
class TopLevel:
    """The scenario's keys outside any table."""

    duration: float = field(metadata={"help": "length of a run; `--duration` overrides it", "unit": "s"})
    seed: int = field(default=0, metadata={
        "help": "seed of everything random (sensor noise, ...); `--seed` overrides it", "unit": ""})

    def validate(self) -> None:
        if not self.duration > 0:
            raise ValueError(f"key 'duration' must be a positive number, got {self.duration!r}")
        if self.seed < 0:
            raise ValueError(f"key 'seed' must be a non-negative integer, got {self.seed!r}")


def _spread(value) -> list[float]:
    return list(value) if isinstance(value, tuple) else [value]


@dataclass(frozen=True)
class RobotTable:
    """``[robot]``: the plant, the robot that is simulated."""

    urdf: str = field(default=DEFAULT_URDF, metadata={
        "help": "the plant's URDF: a path (next to the scenario, in the working folder, or one of the package's "
                "`urdf/` files) or `example-robot-data:NAME`", "unit": ""})
    torso: Literal["free", "supported"] = field(default="free", metadata={
        "help": "`\"free\"`: the torso free on its base coordinates (a URDF that declares none, e.g. from "
                "example-robot-data, floats on a 6-DoF virtual base: base_x, base_y, base_z, base_yaw, base_pitch, "
                "base_roll); `\"supported\"`: the torso held by a virtual gantry (the base coordinates locked where "
                "they start)", "unit": ""})
    initial: Literal["paper", "neutral", "reference"] = field(default="paper", metadata={
        "help": "`\"paper\"`: the initial conditions of section 8 (planar biped; `\"neutral\"` for other robots); "
                "`\"neutral\"`: zero, and on the virtual base the base raised until the lowest tip stands on the "
                "ground; `\"reference\"`: the reference's own start x*(0), v*(0) (a designed gait's orbit)",
        "unit": ""})
    q0: tuple[float, ...] | None = field(default=None, metadata={
        "help": "initial positions, one per coordinate in declared order; replaces `initial`", "unit": "rad or m"})
    v0: tuple[float, ...] | None = field(default=None, metadata={
        "help": "initial velocities, one per coordinate; replaces `initial`", "unit": "rad/s or m/s"})
    q0_spread: float | tuple[float, ...] = field(default=0.0, metadata={
        "help": "random offsets of the initial positions: a standard deviation (one, or one per coordinate), "
                "drawn from `seed`", "unit": "rad or m"})
    v0_spread: float | tuple[float, ...] = field(default=0.0, metadata={
        "help": "random offsets of the initial velocities, as `q0_spread`", "unit": "rad/s or m/s"})
    armature: float | tuple[float, ...] | None = field(default=None, metadata={
        "help": "rotor inertia reflected to each joint (one value, or one per joint); none = the URDF's",
        "unit": "kg m^2"})

    @property
    def given_state(self) -> bool:
        """q0 or v0 given: they replace ``initial``."""
        return self.q0 is not None or self.v0 is not None

    @property
    def on_reference(self) -> bool:
        """The run starts on the reference's own state (a designed gait's orbit)."""
        return self.initial == "reference" and not self.given_state

    def validate(self) -> None:
        for key in ("q0_spread", "v0_spread"):
            if not all(s >= 0 for s in _spread(getattr(self, key))):
                raise ValueError(f"key '{key}' must be >= 0 (a standard deviation per coordinate), got "
                                 f"{getattr(self, key)!r}")
        if self.on_reference and self.torso == "supported":
            raise ValueError("key 'initial' = 'reference' needs torso = \"free\"")


@dataclass(frozen=True)
class NominalTable:
    """``[nominal]``: the controller's model of the robot."""

    urdf: str | None = field(default=None, metadata={
        "help": "the controller's model; none = `[robot] urdf` (a different file is a model mismatch)", "unit": ""})
    input_gain: Literal["mass_matrix", "constant"] = field(default="mass_matrix", metadata={
        "help": "`\"mass_matrix\"`: g(q) = M(q)^-1 S (eqs. 5, 13); `\"constant\"`: g = b0 S, no model", "unit": ""})
    b0: float = field(default=1.0, metadata={
        "help": "the input gain of `input_gain = \"constant\"`", "unit": "1/kg or 1/(kg m^2)"})
    armature: float | tuple[float, ...] | None = field(default=None, metadata={
        "help": "rotor inertia of the nominal model's joints", "unit": "kg m^2"})

    def validate(self) -> None:
        if not self.b0 > 0:
            raise ValueError(f"key 'b0' must be a positive number, got {self.b0!r}")


@dataclass(frozen=True)
class ActuationTable:
    """``[actuation]``: which coordinates are driven, and the saturation."""

    mode: Literal["paper", "joints"] = field(default="paper", metadata={
        "help": "`\"paper\"`: every coordinate driven (g(x_a) in R^{n x n}: a virtual base actuation for a free "
                "torso); `\"joints\"`: the physical joints only", "unit": ""})
    limit: float | tuple[float, ...] = field(default=400.0, metadata={
        "help": "saturation |u_i| <= limit (eq. 6), always applied; one value or one per driven coordinate",
        "unit": "N or N m"})


@dataclass(frozen=True)
class CompareTable:
    """``[compare]``: what `biped-adrc compare` runs on this scenario."""

    runs: tuple[str, ...] | None = field(default=None, metadata={
        "help": "the runs of `compare`, as `\"observer+controller\"` labels (the first is the one the others' "
                "observers are replayed on); none = the paper's: gpi+adrc, st+adrc, st+pid, hosm+adrc", "unit": ""})

    def validate(self) -> None:
        if self.runs is not None and (not self.runs or not all(r.count("+") == 1 for r in self.runs)):
            raise ValueError(f'key \'runs\' needs a list of "observer+controller" labels, e.g. ["gpi+adrc"], '
                             f"got {list(self.runs)!r}")


@dataclass(frozen=True)
class PluginTable:
    """The key of a plugin's table that is the table's own: the plugin it names."""

    name: str | None = field(default=None, metadata={
        "help": "the plugin, by its entry-point name (`biped-adrc plugins` lists them); the table's other keys "
                "are its parameters", "unit": ""})


@dataclass(frozen=True)
class TransportTable(PluginTable):
    """``[transport]``'s own keys; the others are the transport plugin's."""

    control_period: float = field(default=0.005, metadata={
        "help": "the loop's period T (every plugin is built for it)", "unit": "s"})
    clock: str | None = field(default=None, metadata={
        "help": "the loop's clock (docs/concepts.md): `\"free\"` (the simulator's default), `\"lockstep\"` (an "
                "emulator's default) or `\"realtime\"` (a real device, always); none = the backend's default",
        "unit": ""})

    def validate(self) -> None:
        if not (self.control_period > 0 and math.isfinite(self.control_period)):
            raise ValueError(f"key 'control_period' must be a positive number of seconds, got {self.control_period!r}")


@dataclass(frozen=True)
class Table:
    """One table of a scenario file: what it holds and what declares its keys."""

    key: str
    what: str                          # one line, for the reference
    params: type | None = None         # the dataclass of its own keys
    plugin: str = ""                   # the kind of plugin its `name` chooses; its other keys are that plugin's
    models: dict | None = None         # [contact]: its `model` chooses one of these; the others are its Params
    array: bool = False                # [[push]]: an array of tables
    plugins_of: str = ""               # [observers.NAME]: the parameters of plugins of this kind but the main one
    note: str = ""                     # what the reference says of it besides ``what``

    @property
    def selector(self) -> str:
        """The key that chooses what the table's other keys belong to ('' when none does):
        naming another plugin or model starts the table from that one's defaults."""
        return "name" if self.plugin else "model" if self.models else ""

    def where(self, source: str, name: str = "") -> str:
        if self.array:
            return f"{source}: [[{self.key}]]"
        return f"{source}: [{self.key}.{name}]" if name else f"{source}: [{self.key}]"


TABLES = (
    Table("robot", "the plant: the robot that is simulated", RobotTable),
    Table("nominal", "the controller's model of the robot", NominalTable),
    Table("contact", "the plant's ground contact: `model` and that model's parameters", models=CONTACT_MODELS),
    Table("actuation", "which coordinates are driven, and the saturation", ActuationTable),
    Table("reference", "the reference trajectory x*(t) (eq. 14): `name` and that plugin's parameters", PluginTable,
          plugin="reference"),
    Table("observer", "the observer (eq. 12): `name` and that plugin's parameters", PluginTable, plugin="observer"),
    Table("controller", "the controller (eq. 13): `name` and that plugin's parameters", PluginTable,
          plugin="controller"),
    Table("transport", "the link to the robot: `name`, `control_period`, `clock` and that plugin's parameters",
          TransportTable, plugin="transport"),
    Table("observers", "`[observers.NAME]`: parameters of observer NAME when it is not the main one (`compare`)",
          plugins_of="observer"),
    Table("controllers", "`[controllers.NAME]`: parameters of controller NAME when it is not the main one "
                         "(`compare`)", plugins_of="controller"),
    Table("tuning", "the tuner of `biped-adrc tune`: `name` and that plugin's parameters", PluginTable, plugin="tuner"),
    Table("plant_perturbation", "the plant built otherwise than the controller's model (a robustness study's "
                                "mismatch)", PlantPerturbation,
          note="Applied to the plant only: the nominal model, and with it every observer, controller and tuner, "
               "never sees it."),
    Table("push", "`[[push]]`: force impulses on the simulated robot, each on a named link", Push, array=True,
          note="The force is held over each control period it covers (J(q)^T F at the period's start)."),
    Table("fall", "when a simulated run has fallen, besides the rules that always hold", FallParams,
          note="Those rules: a link's centre of mass, or a joint other than the base's and the feet's, below the "
               "ground."),
    Table("compare", "what `biped-adrc compare` runs on this scenario", CompareTable),
)
BY_KEY = {t.key: t for t in TABLES}
#: The table each kind's main plugin is configured in ("tuner": [tuning]).
MAIN = {t.plugin: t for t in TABLES if t.plugin}
#: The table of the plugins of a kind that are not the main one ("observer": [observers]).
OTHERS = {t.plugins_of: t for t in TABLES if t.plugins_of}


def top_keys() -> list[str]:
    """Every key a scenario may have at its top level, in the reference's order."""
    return [f.name for f in dataclasses.fields(TopLevel)] + [t.key for t in TABLES]


def own_keys(table: Table) -> set[str]:
    """The keys of ``table`` its declaration types (a plugin's table: besides its parameters)."""
    return _names(table.params) if table.params else set()


def _names(cls) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def _mapping(config: dict, table: Table, source: str) -> dict:
    value = config.get(table.key, {})
    if not isinstance(value, dict):
        raise ConfigError("must be a table", table.where(source))
    return value


def top_level(config: dict, source: str) -> TopLevel:
    return params.build(TopLevel, {k: v for k, v in config.items() if k in _names(TopLevel)}, f"{source}:")


def read(config: dict, key: str, source: str):
    """The table ``key`` of ``config`` as its declaration types it: its own keys' dataclass
    (a plugin's table: its own keys only), the pushes, or the contact model's Params."""
    table = BY_KEY[key]
    if table.array:
        return pushes_from(config.get(key), table.where(source))
    value = _mapping(config, table, source)
    if table.models:
        return contact_params(value, table.where(source))[1]
    if table.plugins_of:
        for name, own in value.items():
            if not isinstance(own, dict):
                raise ConfigError("must be a table", table.where(source, name))
        return value
    if table.plugin:
        value = {k: v for k, v in value.items() if k in own_keys(table)}
    return params.build(table.params, value, table.where(source))


def check(config: dict, source: str) -> None:
    """``config`` has only declared keys, and values its declaration allows (a plugin's own
    parameters are its Params' to check, when the plugin is built)."""
    allowed = top_keys()
    unknown = sorted(set(config) - set(allowed))
    if unknown:
        raise ConfigError(f"unknown key; allowed: {', '.join(sorted(allowed))}", f"{source}: {unknown[0]}")
    top_level(config, source)
    for key in config:
        if key in BY_KEY:
            read(config, key, source)
