"""One experiment = one TOML scenario: robot, contact, reference, observer, controller,
transport, duration, seed. The built-in paper scenario fills whatever a file leaves out,
so every command runs with no file at all.

A plugin table ([observer], [controller], [reference], [transport]) keeps the built-in
parameters only while it names the built-in plugin; naming another plugin starts from the
scenario's ``[observers.NAME]`` / ``[controllers.NAME]`` table for it, if there is one, else
from that plugin's own defaults. Those tables hold the parameters of the plugins that are
not the main one (``compare`` runs them), so ``--set observer.name=st`` and ``--observer st``
both run the super-twisting observer as ``compare`` does; keys of the main table win.
"""

from __future__ import annotations

import copy
import importlib.resources as ir
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core import params as params_mod
from ..core import channels, registry, toml
from ..core.context import Context
from ..core.errors import ConfigError
from ..model.contact import make_contact
from ..model.fall import FallParams
from ..model.input_gain import InputGain
from ..model.limits import Saturation
from ..model.perturbation import PlantPerturbation, perturbed
from ..model.plant import Plant, paper_initial_state
from ..model.push import pushes_from
from ..model.robot import DEFAULT_URDF, Robot, scenario_robot

# Tables whose other keys belong to the thing they name: switching the name drops them.
PLUGIN_TABLES = {"observer": "name", "controller": "name", "reference": "name", "transport": "name", "contact": "model"}
TOP_KEYS = {"duration", "seed", "robot", "nominal", "contact", "actuation", "reference", "observer",
            "controller", "transport", "observers", "controllers", "tuning", "plant_perturbation", "push", "fall",
            "compare"}
TABLE_KEYS = {
    "robot": {"urdf", "torso", "initial", "q0", "v0", "q0_spread", "v0_spread", "armature"},
    "nominal": {"urdf", "input_gain", "b0", "armature"},
    "actuation": {"mode", "limit"},
    "compare": {"runs"},
}


def builtin_text() -> str:
    return (ir.files("biped_adrc.run") / "scenarios" / "paper.toml").read_text()


def shipped() -> dict:
    """The scenarios shipped in framework/run/scenarios/, by name ('brat-hil' for brat_hil.toml)."""
    folder = ir.files("biped_adrc.run") / "scenarios"
    return {p.name[:-5].replace("_", "-"): p for p in sorted(folder.iterdir(), key=lambda p: p.name)
            if p.name.endswith(".toml")}


def catalogue() -> list[dict]:
    """The shipped scenarios: name, robot (its URDF) and description (the file's opening
    comment up to its first colon: its headline), in name order."""
    out = []
    for name, path in shipped().items():
        text = path.read_text()
        comment = []
        for line in text.splitlines():
            if not line.startswith("#"):
                break
            comment.append(line.lstrip("#").strip())
        headline = " ".join(comment).split(": ")[0].rstrip(".")
        robot = Scenario.load(name).config.get("robot", {}).get("urdf", DEFAULT_URDF)
        out.append({"name": name, "robot": robot, "description": headline})
    return out


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in over.items():
        sel = PLUGIN_TABLES.get(key)
        if sel and isinstance(value, dict) and value.get(sel, out.get(key, {}).get(sel)) != out.get(key, {}).get(sel):
            out[key] = copy.deepcopy(value)          # another plugin or model: its own defaults
        elif isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def set_key(config: dict, dotted: str, value) -> None:
    """Apply a command-line override such as ``observer.bandwidth=60``."""
    keys = dotted.split(".")
    node = config
    for k in keys[:-1]:
        node = node.setdefault(k, {})
        if not isinstance(node, dict):
            raise ConfigError(f"'{k}' is not a table", f"--set {dotted}")
    if len(keys) == 2 and PLUGIN_TABLES.get(keys[0]) == keys[1] and node.get(keys[1]) != value:
        node.clear()
    node[keys[-1]] = value


def parse_value(text: str, key: str = ""):
    """A command-line value in TOML syntax (numbers, true/false, [lists], {tables}, "strings");
    bare words are strings. What starts as a list, a table or a quoted string must parse."""
    try:
        return toml.value(text)
    except toml.DecodeError as exc:
        if text[:1] in "[{\"'":
            raise ConfigError(f"TOML syntax error in the value {text!r}: {exc}", f"--set {key}" if key else "--set") from None
        return text


@dataclass
class Scenario:
    config: dict
    source: str                 # file name, or "built-in paper scenario"
    base_dir: Path | None

    @classmethod
    def load(cls, path: str | None = None, overrides: dict | None = None) -> "Scenario":
        """``path``: a scenario file, or the name of a shipped one (a file of that name wins);
        None: the built-in paper scenario, which fills whatever a file leaves out."""
        config = toml.loads(builtin_text(), "built-in paper scenario")
        source, base_dir = "built-in paper scenario", None
        if path is not None:
            p, names = Path(path), shipped()
            if not p.is_file() and str(path) in names:
                p, source = Path(str(names[str(path)])), f"built-in scenario '{path}'"
            elif not p.is_file():
                raise ConfigError(f"scenario file not found (nor a shipped scenario: {', '.join(names)})", str(path))
            else:
                source = str(path)
            try:
                text = p.read_text()
            except (OSError, UnicodeDecodeError) as exc:
                raise ConfigError(f"cannot be read ({exc})", str(path)) from None
            config = _merge(config, toml.loads(text, source))
            base_dir = p.resolve().parent
        for key, value in (overrides or {}).items():
            set_key(config, key, value)
        scenario = cls(config, source, base_dir)
        scenario.check_keys()
        return scenario

    def where(self, table: str, key: str | None = None) -> str:
        return f"{self.source}: [{table}]" + (f" {key}" if key else "")

    def check_keys(self) -> None:
        unknown = sorted(set(self.config) - TOP_KEYS)
        if unknown:
            raise ConfigError(f"unknown key; allowed: {', '.join(sorted(TOP_KEYS))}", f"{self.source}: {unknown[0]}")
        for table, allowed in TABLE_KEYS.items():
            got = self.config.get(table, {})
            if not isinstance(got, dict):
                raise ConfigError("must be a table", f"{self.source}: [{table}]")
            bad = sorted(set(got) - allowed)
            if bad:
                raise ConfigError(f"unknown key; allowed: {', '.join(sorted(allowed))}", self.where(table, bad[0]))

    # --- scalar settings ------------------------------------------------------------------
    def number(self, key: str, positive: bool = True) -> float:
        value = self.config.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value) or (positive and value <= 0):
            raise ConfigError(f"must be a positive number, got {value!r}", f"{self.source}: {key}")
        return float(value)

    @property
    def duration(self) -> float:
        return self.number("duration")

    @property
    def seed(self) -> int:
        seed = self.config.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"must be a non-negative integer, got {seed!r}", f"{self.source}: seed")
        return seed

    @property
    def control_period(self) -> float:
        value = self.config.get("transport", {}).get("control_period", 0.005)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 or math.isinf(value):
            raise ConfigError(f"must be a positive number of seconds, got {value!r}", self.where("transport", "control_period"))
        return float(value)

    @property
    def compare_runs(self) -> tuple[tuple[str, str], ...] | None:
        """``[compare] runs``: the (observer, controller) pairs ``compare`` runs; None: the paper's."""
        runs = self.config.get("compare", {}).get("runs")
        if runs is None:
            return None
        where = self.where("compare", "runs")
        if not isinstance(runs, list) or not runs or not all(isinstance(r, str) and r.count("+") == 1 for r in runs):
            raise ConfigError(f'needs a list of "observer+controller" labels, e.g. ["gpi+adrc"], got {runs!r}', where)
        pairs = tuple(tuple(r.split("+")) for r in runs)
        for kind, index in (("observer", 0), ("controller", 1)):
            installed = registry.names(kind)
            for pair in pairs:
                if pair[index] not in installed:
                    raise ConfigError(f"{'+'.join(pair)}: unknown {kind} '{pair[index]}'; installed: {', '.join(installed)}", where)
        return pairs

    def plugin_table(self, kind: str, name: str | None = None) -> tuple[str, dict, str]:
        """(name, table, where) for the main plugin of ``kind`` or for a named one (compare)."""
        main = self.config.get(kind, {})
        if name is None or name == main.get("name"):
            name = main.get("name")
            others = self.config.get(kind + "s", {})
            table = {**(others.get(name, {}) if isinstance(others, dict) and isinstance(name, str) else {}), **main}
            where = self.where(kind)
        else:
            table = dict(self.config.get(kind + "s", {}).get(name, {}))
            where = f"{self.source}: [{kind}s.{name}]"
        if not isinstance(name, str):
            raise ConfigError(f"needs a 'name'; installed: {', '.join(registry.names(kind))}", where)
        table.pop("name", None)
        if kind == "transport":
            table.pop("control_period", None)
            table.pop("clock", None)
        return name, table, where


@dataclass
class Experiment:
    """Everything one run needs, built from a scenario. ``plant`` is the simulated robot when
    the transport simulates one (the simulator, an emulator; it is the transport's), None for
    a run on a real device."""

    scenario: Scenario
    context: Context
    plant_robot: Robot
    reference: object
    observer: object
    controller: object
    transport: object
    saturation: Saturation
    names: dict           # plugin names by kind
    q0: np.ndarray
    v0: np.ndarray
    actuation_mode: str
    plant: object = None


def _vector(value, n: int, where: str) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ConfigError(f"needs a list of {n} numbers (one per coordinate), got {value!r}", where)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"needs numbers, got {value!r}", where) from None
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"contains NaN or infinity: {value!r}", where)
    return arr


def standing(scenario: Scenario, robot: Robot) -> np.ndarray:
    """The neutral configuration; on the virtual base (Robot.floating) raised so that the
    lowest tip stands on the ground, wherever the robot's feet are."""
    q = np.zeros(robot.n)
    if "base_z" in robot.names and len(robot.tip_names):
        ground = scenario.config.get("contact", {}).get("ground_height", 0.0)
        q[robot.names.index("base_z")] = float(ground) - float(np.min(robot.tip_positions(q)[:, 2]))
    return q


def initial_state(scenario: Scenario, full: Robot) -> tuple[np.ndarray, np.ndarray]:
    rob = scenario.config.get("robot", {})
    if "q0" in rob or "v0" in rob:
        q0 = _vector(rob.get("q0", [0.0] * full.n), full.n, scenario.where("robot", "q0"))
        v0 = _vector(rob.get("v0", [0.0] * full.n), full.n, scenario.where("robot", "v0"))
        return q0, v0
    initial = rob.get("initial", "paper")
    if initial == "paper" and full.names == ("x0", "y0", "alpha", "beta_L", "beta_R", "gamma_L", "gamma_R"):
        return paper_initial_state(full)
    if initial in ("paper", "neutral", "reference"):      # "reference": replaced by the reference's own (build)
        return standing(scenario, full), np.zeros(full.n)
    raise ConfigError(f"'{initial}' is not allowed; allowed: 'paper', 'neutral', 'reference', or give q0/v0",
                      scenario.where("robot", "initial"))


def _starts_on_reference(scenario: Scenario) -> bool:
    rob = scenario.config.get("robot", {})
    return rob.get("initial") == "reference" and "q0" not in rob and "v0" not in rob


def spread_initial_state(scenario: Scenario, robot: Robot, q0: np.ndarray, v0: np.ndarray):
    """q0 and v0 with random offsets of std ``[robot] q0_spread`` / ``v0_spread`` (one value or
    one per coordinate), drawn from the scenario's seed (a stream of its own)."""
    rob = scenario.config.get("robot", {})
    if "q0_spread" not in rob and "v0_spread" not in rob:
        return q0, v0
    rng = np.random.default_rng([scenario.seed, 1])
    out = []
    for key, x in (("q0_spread", q0), ("v0_spread", v0)):
        std = rob.get(key, 0.0)
        std = np.full(robot.n, float(std)) if isinstance(std, (int, float)) and not isinstance(std, bool) \
            else _vector(std, robot.n, scenario.where("robot", key))
        if not np.all(std >= 0):
            raise ConfigError(f"must be >= 0 (a standard deviation per coordinate), got {rob.get(key)!r}",
                              scenario.where("robot", key))
        out.append(x + rng.normal(0.0, 1.0, robot.n) * std)
    return out[0], out[1]


def build(scenario: Scenario, observer: str | None = None, controller: str | None = None,
          observer_table: dict | None = None) -> Experiment:
    """Build nominal model, plugins and transport, and the plant when the transport simulates
    the robot. ``observer``/``controller`` choose other plugins than the scenario's main ones
    (their params from [observers.NAME])."""
    cfg = scenario.config
    rob = cfg.get("robot", {})
    urdf = rob.get("urdf", DEFAULT_URDF)
    torso = rob.get("torso", "free")
    if torso not in ("free", "supported"):
        raise ConfigError(f"'{torso}' is not allowed; allowed: 'free', 'supported'", scenario.where("robot", "torso"))
    supported = torso == "supported"
    # The full (unlocked) robot gives the initial state; a supported torso locks its base there.
    # The plant may be built otherwise than the nominal model: [plant_perturbation].
    perturbation = params_mod.build(PlantPerturbation, cfg.get("plant_perturbation", {}),
                                    scenario.where("plant_perturbation"))
    fall_table = cfg.get("fall", {})
    if not isinstance(fall_table, dict):
        raise ConfigError("must be a table", scenario.where("fall"))
    fall = params_mod.build(FallParams, fall_table, scenario.where("fall"))
    full = scenario_robot(rob, scenario.base_dir)
    full = perturbed(full, perturbation, scenario.where("plant_perturbation"))
    q0_full, v0_full = initial_state(scenario, full)
    q0_full, v0_full = spread_initial_state(scenario, full, q0_full, v0_full)
    plant_robot = full.locked(full.description.base, q0_full) if supported and len(full.base_index) else full
    keep = [full.names.index(c) for c in plant_robot.names]
    q0, v0 = q0_full[keep], v0_full[keep]

    nom = cfg.get("nominal", {})
    nominal = scenario_robot({"urdf": nom.get("urdf", urdf), "torso": torso}, scenario.base_dir)
    if supported and len(nominal.base_index):
        nominal = nominal.locked(nominal.description.base, q0_full if nominal.n == full.n else None)
    for robot, table, name in ((plant_robot, rob, "robot"), (nominal, nom, "nominal")):
        if "armature" in table:
            try:
                robot.set_armature(table["armature"])
            except (ValueError, TypeError) as exc:
                raise ConfigError(f"one value or one per joint ({len(robot.joint_index)}): {exc}",
                                  scenario.where(name, "armature")) from None
    if nominal.names != plant_robot.names:
        raise ConfigError(f"the nominal model's coordinates {list(nominal.names)} differ from the plant's {list(plant_robot.names)}",
                          scenario.where("nominal", "urdf"))

    act = cfg.get("actuation", {})
    mode = act.get("mode", "paper")
    if mode not in ("paper", "joints"):
        raise ConfigError(f"'{mode}' is not allowed; allowed: 'paper', 'joints'", scenario.where("actuation", "mode"))
    if mode == "paper" or not len(plant_robot.base_index):
        actuated = np.arange(plant_robot.n)
    else:
        actuated = plant_robot.joint_index
    if len(actuated) == 0:
        raise ConfigError("no actuated coordinates", scenario.where("actuation", "mode"))

    kind = nom.get("input_gain", "mass_matrix")
    if kind not in ("mass_matrix", "constant"):
        raise ConfigError(f"'{kind}' is not allowed; allowed: 'mass_matrix', 'constant'", scenario.where("nominal", "input_gain"))
    b0 = nom.get("b0", 1.0)
    if isinstance(b0, bool) or not isinstance(b0, (int, float)) or not b0 > 0:
        raise ConfigError(f"must be a positive number, got {b0!r}", scenario.where("nominal", "b0"))
    input_gain = InputGain(nominal, actuated, kind, b0)
    saturation = Saturation(act.get("limit", 400.0), len(actuated), scenario.where("actuation", "limit"))

    contact_table = dict(cfg.get("contact", {}))
    period = scenario.control_period

    def context_of(q0, v0) -> Context:
        return Context(nominal=nominal, actuated=actuated, input_gain=input_gain, period=period,
                       seed=scenario.seed, base_dir=scenario.base_dir,
                       extras={"actuation_mode": mode, "q0": q0, "v0": v0, "duration": scenario.duration})

    def plugin(kind: str, name: str | None, table_override: dict | None = None):
        name, table, where = scenario.plugin_table(kind, name)
        if table_override is not None:
            table = table_override
        cls = registry.load(kind, name, where + " name")
        return name, cls, params_mod.build(cls.Params, table, where)

    if _starts_on_reference(scenario):
        # The reference's own start, x*(0) and v*(0) (a designed gait's orbit), spread as any.
        if supported:
            raise ConfigError("'reference' needs torso = \"free\"", scenario.where("robot", "initial"))
        _, cls, p = plugin("reference", None)
        start = cls(p, context_of(q0, v0)).at(0.0)
        q0, v0 = spread_initial_state(scenario, plant_robot, np.array(start.q, float), np.array(start.v, float))
    context = context_of(q0, v0)

    names = {}
    made = {}
    for kind, choice, override in (("reference", None, None), ("observer", observer, observer_table),
                                   ("controller", controller, None)):
        names[kind], cls, p = plugin(kind, choice, override)
        made[kind] = cls(p, context)
    made["controller"].attach(made["reference"])
    names["transport"], cls, p = plugin("transport", None)
    plant = None
    if cls.needs_plant(p):
        # Ground truth, built only for a transport that simulates the robot (Transport.needs_plant).
        contact = make_contact(contact_table, plant_robot, where=scenario.where("contact"))
        if perturbation.friction_scale != 1.0 and hasattr(contact.params, "friction"):
            contact = make_contact({**contact_table, "friction": contact.params.friction * perturbation.friction_scale},
                                   plant_robot, where=scenario.where("contact"))
        pushes = pushes_from(cfg.get("push"), plant_robot, f"{scenario.source}: [[push]]")
        plant = Plant(plant_robot, contact, actuated, pushes, fall=fall)
        plant.reset(q0, v0, 0.0)
        transport = cls(p, context, plant=plant)
    else:
        transport = cls(p, context)
    transport.use_clock(cfg.get("transport", {}).get("clock"), scenario.where("transport", "clock"))
    channels.require(made["observer"], transport, names, scenario.where("observer"))
    return Experiment(scenario, context, plant_robot, made["reference"], made["observer"], made["controller"],
                      transport, saturation, names, q0, v0, mode, plant)
