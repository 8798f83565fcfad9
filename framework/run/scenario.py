"""One experiment = one TOML scenario: robot, contact, reference, observer, controller,
transport, duration, seed. The built-in paper scenario fills whatever a file leaves out,
so every command runs with no file at all; run/layers.py stacks the file and the
command line's ``--set`` over it (and keeps each plugin's parameters in one place), and
run/schema.py declares and checks every table.

``build`` makes the run of a scenario in a few steps: the robots and the initial state,
the driven coordinates, the plugins, and the transport with the simulated plant.
"""

from __future__ import annotations

import importlib.resources as ir
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core import channels, registry, toml
from ..core import params as params_mod
from ..core.context import Context
from ..core.errors import ConfigError
from ..model.contact import contact_params
from ..model.input_gain import InputGain
from ..model.limits import Saturation
from ..model.perturbation import perturbed
from ..model.plant import Plant, paper_initial_state
from ..model.push import on_links
from ..model.robot import Robot, scenario_robot
from . import layers, schema

BUILTIN = "built-in paper scenario"
PAPER_COORDINATES = ("x0", "y0", "alpha", "beta_L", "beta_R", "gamma_L", "gamma_R")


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
        robot = Scenario.load(name).table("robot").urdf
        out.append({"name": name, "robot": robot, "description": headline})
    return out


@dataclass
class Scenario:
    config: dict
    source: str                 # file name, or "built-in paper scenario"
    base_dir: Path | None

    @classmethod
    def load(cls, path: str | None = None, overrides: dict | None = None, check: bool = True) -> "Scenario":
        """``path``: a scenario file, or the name of a shipped one (a file of that name wins);
        None: the built-in paper scenario, which fills whatever a file leaves out. ``check``
        False: not checked against the schema (a part of a scenario, such as a sweep's base
        before its axes fill it in)."""
        config = layers.stacked({}, toml.loads(builtin_text(), BUILTIN), BUILTIN)
        source, base_dir = BUILTIN, None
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
            config = layers.stacked(config, toml.loads(text, source), source)
            base_dir = p.resolve().parent
        for key, value in (overrides or {}).items():
            layers.set_key(config, key, value)
        if check:
            schema.check(config, source)
        return cls(config, source, base_dir)

    def where(self, table: str, key: str | None = None) -> str:
        return f"{self.source}: [{table}]" + (f" {key}" if key else "")

    def table(self, key: str):
        """The table ``key`` as run/schema.py declares it: its own keys typed, with their
        defaults where the scenario gives none."""
        return schema.read(self.config, key, self.source)

    @property
    def duration(self) -> float:
        return schema.top_level(self.config, self.source).duration

    @property
    def seed(self) -> int:
        return schema.top_level(self.config, self.source).seed

    @property
    def control_period(self) -> float:
        return self.table("transport").control_period

    @property
    def compare_runs(self) -> tuple[tuple[str, str], ...] | None:
        """``[compare] runs``: the (observer, controller) pairs ``compare`` runs; None: the paper's."""
        runs = self.table("compare").runs
        if runs is None:
            return None
        pairs = tuple(tuple(r.split("+")) for r in runs)
        for kind, index in (("observer", 0), ("controller", 1)):
            installed = registry.names(kind)
            for pair in pairs:
                if pair[index] not in installed:
                    raise ConfigError(f"{'+'.join(pair)}: unknown {kind} '{pair[index]}'; installed: "
                                      f"{', '.join(installed)}", self.where("compare", "runs"))
        return pairs

    def plugin_table(self, kind: str, name: str | None = None) -> tuple[str, dict, str]:
        """(name, parameters, where) of the main plugin of ``kind``, or of the plugin ``name``
        when it is not the main one (compare's others, from [observers.NAME])."""
        main_table = schema.MAIN[kind]
        main = self.config.get(main_table.key, {})
        if name is None or name == main.get("name"):
            name, table, where = main.get("name"), main, self.where(main_table.key)
        else:
            others = schema.OTHERS[kind].key
            table, where = self.config.get(others, {}).get(name, {}), f"{self.source}: [{others}.{name}]"
        if not isinstance(name, str):
            raise ConfigError(f"needs a 'name'; installed: {', '.join(registry.names(kind))}", where)
        own = schema.own_keys(main_table)
        return name, {k: v for k, v in table.items() if k not in own}, where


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
        raise ConfigError(f"needs a list of {n} numbers (one per coordinate), got {_listed(value)!r}", where)
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"contains NaN or infinity: {_listed(value)!r}", where)
    return arr


def _listed(value):
    """A value as the scenario file wrote it (a list, where the schema keeps a tuple)."""
    return list(value) if isinstance(value, tuple) else value


def standing(scenario: Scenario, robot: Robot) -> np.ndarray:
    """The neutral configuration; on the virtual base (Robot.floating) raised so that the
    lowest tip stands on the ground, wherever the robot's feet are."""
    q = np.zeros(robot.n)
    if "base_z" in robot.names and len(robot.tip_names):
        ground = getattr(scenario.table("contact"), "ground_height", 0.0)
        q[robot.names.index("base_z")] = float(ground) - float(np.min(robot.tip_positions(q)[:, 2]))
    return q


def initial_state(scenario: Scenario, full: Robot) -> tuple[np.ndarray, np.ndarray]:
    rob = scenario.table("robot")
    if rob.given_state:
        zeros = (0.0,) * full.n
        return (_vector(zeros if rob.q0 is None else rob.q0, full.n, scenario.where("robot", "q0")),
                _vector(zeros if rob.v0 is None else rob.v0, full.n, scenario.where("robot", "v0")))
    if rob.initial == "paper" and full.names == PAPER_COORDINATES:
        return paper_initial_state(full)
    return standing(scenario, full), np.zeros(full.n)    # "reference": replaced by the reference's own (build)


def spread_initial_state(scenario: Scenario, robot: Robot, q0: np.ndarray, v0: np.ndarray):
    """q0 and v0 with random offsets of std ``[robot] q0_spread`` / ``v0_spread`` (one value or
    one per coordinate), drawn from the scenario's seed (a stream of its own)."""
    rob = scenario.table("robot")
    if rob.q0_spread == 0.0 and rob.v0_spread == 0.0:
        return q0, v0
    rng = np.random.default_rng([scenario.seed, 1])
    out = []
    for key, x in (("q0_spread", q0), ("v0_spread", v0)):
        std = getattr(rob, key)
        std = np.full(robot.n, std) if isinstance(std, float) else _vector(std, robot.n, scenario.where("robot", key))
        out.append(x + rng.normal(0.0, 1.0, robot.n) * std)
    return out[0], out[1]


def build(scenario: Scenario, observer: str | None = None, controller: str | None = None) -> Experiment:
    """Build nominal model, plugins and transport, and the plant when the transport simulates
    the robot. ``observer``/``controller`` choose other plugins than the scenario's main ones
    (their params from [observers.NAME])."""
    plant_robot, nominal, q0, v0 = robots(scenario)
    actuated, input_gain, saturation = actuation(scenario, plant_robot, nominal)
    if scenario.table("robot").on_reference:
        q0, v0 = reference_start(scenario, plant_robot, context(scenario, actuated, input_gain, q0, v0))
    ctx = context(scenario, actuated, input_gain, q0, v0)
    names, made = plugins(scenario, ctx, observer, controller)
    names["transport"], transport, plant = connect(scenario, ctx, plant_robot, q0, v0)
    channels.require(made["observer"], transport, names, scenario.where("observer"))
    return Experiment(scenario, ctx, plant_robot, made["reference"], made["observer"], made["controller"],
                      transport, saturation, names, q0, v0, ctx.extras["actuation_mode"], plant)


def robots(scenario: Scenario) -> tuple[Robot, Robot, np.ndarray, np.ndarray]:
    """The plant's robot, the nominal model and the plant's initial state (q0, v0). The full
    (unlocked) robot gives the initial state, and a supported torso locks its base there;
    the plant may be built otherwise than the nominal model: [plant_perturbation]."""
    rob = scenario.table("robot")
    full = scenario_robot({"urdf": rob.urdf, "torso": rob.torso}, scenario.base_dir)
    full = perturbed(full, scenario.table("plant_perturbation"), scenario.where("plant_perturbation"))
    q0_full, v0_full = spread_initial_state(scenario, full, *initial_state(scenario, full))
    locked = rob.torso == "supported" and len(full.base_index)
    plant_robot = full.locked(full.description.base, q0_full) if locked else full
    nominal = nominal_model(scenario, full, q0_full)
    for robot, name in ((plant_robot, "robot"), (nominal, "nominal")):
        set_armature(scenario, robot, name)
    if nominal.names != plant_robot.names:
        raise ConfigError(f"the nominal model's coordinates {list(nominal.names)} differ from the plant's "
                          f"{list(plant_robot.names)}", scenario.where("nominal", "urdf"))
    keep = [full.names.index(c) for c in plant_robot.names]
    return plant_robot, nominal, q0_full[keep], v0_full[keep]


def nominal_model(scenario: Scenario, full: Robot, q0_full: np.ndarray) -> Robot:
    """The controller's model: [nominal] urdf (else the plant's), its base locked at the
    plant's start for a supported torso."""
    rob, nom = scenario.table("robot"), scenario.table("nominal")
    nominal = scenario_robot({"urdf": rob.urdf if nom.urdf is None else nom.urdf, "torso": rob.torso},
                             scenario.base_dir)
    if rob.torso == "supported" and len(nominal.base_index):
        nominal = nominal.locked(nominal.description.base, q0_full if nominal.n == full.n else None)
    return nominal


def set_armature(scenario: Scenario, robot: Robot, table: str) -> None:
    """The ``armature`` of [robot] or [nominal] on ``robot``, when the table gives one."""
    armature = scenario.table(table).armature
    if armature is None:
        return
    try:
        robot.set_armature(armature)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"one value or one per joint ({len(robot.joint_index)}): {exc}",
                          scenario.where(table, "armature")) from None


def actuation(scenario: Scenario, plant_robot: Robot, nominal: Robot) -> tuple[np.ndarray, InputGain, Saturation]:
    """The driven coordinates (every one in the paper's mode, or where the plant has no base;
    else its joints), the input gain g(q) of eq. (5) on them, and the saturation (eq. 6)."""
    act, nom = scenario.table("actuation"), scenario.table("nominal")
    actuated = np.arange(plant_robot.n) if act.mode == "paper" or not len(plant_robot.base_index) \
        else plant_robot.joint_index
    if len(actuated) == 0:
        raise ConfigError("no actuated coordinates", scenario.where("actuation", "mode"))
    saturation = Saturation(act.limit, len(actuated), scenario.where("actuation", "limit"))
    return actuated, InputGain(nominal, actuated, nom.input_gain, nom.b0), saturation


def context(scenario: Scenario, actuated: np.ndarray, input_gain: InputGain, q0, v0) -> Context:
    """What every plugin is built with, for a run that starts at (q0, v0)."""
    return Context(nominal=input_gain.robot, actuated=actuated, input_gain=input_gain,
                   period=scenario.control_period, seed=scenario.seed, base_dir=scenario.base_dir,
                   extras={"actuation_mode": scenario.table("actuation").mode, "q0": q0, "v0": v0,
                           "duration": scenario.duration})


def plugin(scenario: Scenario, kind: str, name: str | None = None):
    """(name, class, its Params) of the scenario's main plugin of ``kind``, or of ``name``."""
    name, table, where = scenario.plugin_table(kind, name)
    cls = registry.load(kind, name, where + " name")
    return name, cls, params_mod.build(cls.Params, table, where)


def reference_start(scenario: Scenario, plant_robot: Robot, ctx: Context) -> tuple[np.ndarray, np.ndarray]:
    """The reference's own start, x*(0) and v*(0) (a designed gait's orbit), spread as any."""
    _, cls, p = plugin(scenario, "reference")
    start = cls(p, ctx).at(0.0)
    return spread_initial_state(scenario, plant_robot, np.array(start.q, float), np.array(start.v, float))


def plugins(scenario: Scenario, ctx: Context, observer: str | None, controller: str | None) -> tuple[dict, dict]:
    """(names, plugins) by kind: the reference, the observer and the controller (attached to
    the reference); ``observer``/``controller``: others than the scenario's main ones."""
    names, made = {}, {}
    for kind, choice in (("reference", None), ("observer", observer), ("controller", controller)):
        names[kind], cls, p = plugin(scenario, kind, choice)
        made[kind] = cls(p, ctx)
    made["controller"].attach(made["reference"])
    return names, made


def connect(scenario: Scenario, ctx: Context, plant_robot: Robot, q0, v0):
    """(name, transport, plant): the scenario's transport on its clock, with the simulated
    plant when it simulates the robot (Transport.needs_plant), else no plant."""
    name, cls, p = plugin(scenario, "transport")
    if cls.needs_plant(p):
        plant = simulated_plant(scenario, plant_robot, ctx.actuated, q0, v0)
        transport = cls(p, ctx, plant=plant)
    else:
        plant, transport = None, cls(p, ctx)
    transport.use_clock(scenario.table("transport").clock, scenario.where("transport", "clock"))
    return name, transport, plant


def simulated_plant(scenario: Scenario, robot: Robot, actuated: np.ndarray, q0, v0) -> Plant:
    """Ground truth: the plant's robot on its [contact] (its friction scaled by
    [plant_perturbation]), with its [[push]]es and [fall] rules, at (q0, v0)."""
    table, where = scenario.config.get("contact", {}), scenario.where("contact")
    model, contact = contact_params(table, where)
    scale = scenario.table("plant_perturbation").friction_scale
    if scale != 1.0 and hasattr(contact, "friction"):
        model, contact = contact_params({**table, "friction": contact.friction * scale}, where)
    pushes = on_links(scenario.table("push"), robot, schema.BY_KEY["push"].where(scenario.source))
    plant = Plant(robot, model(contact, robot), actuated, pushes, fall=scenario.table("fall"))
    plant.reset(q0, v0, 0.0)
    return plant
