"""`biped-adrc plugins`: what is registered, by kind; one plugin's parameters; the
configuration reference (docs/config-reference.md) generated from the parameter dataclasses."""

from __future__ import annotations

import sys
import textwrap

from biped_adrc.core import params, registry
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.transport import KINDS as TRANSPORT_KINDS
from biped_adrc.model import fall, perturbation, push
from biped_adrc.model.contact import MODELS as CONTACT_MODELS
from biped_adrc.run import scenario, transports

from .common import write_json

WIDTH = 100

# The scenario table each kind's main plugin is configured in, and where other plugins of
# that kind are (compare's runs).
PLUGIN_TABLE = {"observer": "observer", "controller": "controller", "reference": "reference",
                "transport": "transport", "tuner": "tuning"}
OTHER_TABLES = {"observer": "observers", "controller": "controllers"}

# The scenario's own keys (framework/run/scenario.py reads them): type, default when neither the
# file nor the built-in scenario gives one, unit, help. Every key of scenario.TOP_KEYS and
# scenario.TABLE_KEYS must be here: the reference refuses to be generated otherwise.
SCENARIO_KEYS = {
    "": {
        "duration": ("float", None, "s", "length of a run; `--duration` overrides it"),
        "seed": ("int", 0, "", "seed of everything random (sensor noise, ...); `--seed` overrides it"),
    },
    "robot": {
        "urdf": ("str", "urdf/planar_biped.urdf", "",
                 "the plant's URDF: a path (next to the scenario, in the working folder, or one of the "
                 "package's `urdf/` files) or `example-robot-data:NAME`"),
        "torso": ("str", "free", "", "`\"free\"`: the torso free on its base coordinates (a URDF that declares "
                                     "none, e.g. from example-robot-data, floats on a 6-DoF virtual base: base_x, "
                                     "base_y, base_z, base_yaw, base_pitch, base_roll); `\"supported\"`: the torso held "
                                     "by a virtual gantry (the base coordinates locked where they start)"),
        "initial": ("str", "paper", "", "`\"paper\"`: the initial conditions of section 8 (planar biped; "
                                        "`\"neutral\"` for other robots); `\"neutral\"`: zero, and on the "
                                        "virtual base the base raised until the lowest tip stands on the ground; "
                                        "`\"reference\"`: the reference's own start x*(0), v*(0) (a designed "
                                        "gait's orbit)"),
        "q0": ("list[float]", None, "rad or m", "initial positions, one per coordinate in declared order; "
                                                "replaces `initial`"),
        "v0": ("list[float]", None, "rad/s or m/s", "initial velocities, one per coordinate; replaces `initial`"),
        "q0_spread": ("float | list[float]", 0.0, "rad or m", "random offsets of the initial positions: a standard "
                                                              "deviation (one, or one per coordinate), drawn from `seed`"),
        "v0_spread": ("float | list[float]", 0.0, "rad/s or m/s", "random offsets of the initial velocities, as "
                                                                  "`q0_spread`"),
        "armature": ("float | list[float]", None, "kg m^2",
                     "rotor inertia reflected to each joint (one value, or one per joint); none = the URDF's"),
    },
    "nominal": {
        "urdf": ("str", None, "", "the controller's model; none = `[robot] urdf` (a different file is a "
                                  "model mismatch)"),
        "input_gain": ("str", "mass_matrix", "",
                       "`\"mass_matrix\"`: g(q) = M(q)^-1 S (eqs. 5, 13); `\"constant\"`: g = b0 S, no model"),
        "b0": ("float", 1.0, "1/kg or 1/(kg m^2)", "the input gain of `input_gain = \"constant\"`"),
        "armature": ("float | list[float]", None, "kg m^2", "rotor inertia of the nominal model's joints"),
    },
    "actuation": {
        "mode": ("str", "paper", "", "`\"paper\"`: every coordinate driven (g(x_a) in R^{n x n}: a virtual "
                                     "base actuation for a free torso); `\"joints\"`: the physical joints only"),
        "limit": ("float | list[float]", 400.0, "N or N m",
                  "saturation |u_i| <= limit (eq. 6), always applied; one value or one per driven coordinate"),
    },
    "compare": {
        "runs": ("list[str]", None, "", "the runs of `compare`, as `\"observer+controller\"` labels (the first "
                                        "is the one the others' observers are replayed on); none = the paper's: "
                                        "gpi+adrc, st+adrc, st+pid, hosm+adrc"),
    },
    "transport": {
        "control_period": ("float", 0.005, "s", "the loop's period T (every plugin is built for it)"),
        "clock": ("str", None, "", "the loop's clock (docs/concepts.md): `\"free\"` (the simulator's default), "
                                   "`\"lockstep\"` (an emulator's default) or `\"realtime\"` (a real device, always); "
                                   "none = the backend's default"),
    },
}

TABLES = {
    "robot": "the plant: the robot that is simulated",
    "nominal": "the controller's model of the robot",
    "contact": "the plant's ground contact: `model` and that model's parameters",
    "actuation": "which coordinates are driven, and the saturation",
    "reference": "the reference trajectory x*(t) (eq. 14): `name` and that plugin's parameters",
    "observer": "the observer (eq. 12): `name` and that plugin's parameters",
    "controller": "the controller (eq. 13): `name` and that plugin's parameters",
    "transport": "the link to the robot: `name`, `control_period` and that plugin's parameters",
    "observers": "`[observers.NAME]`: parameters of observer NAME when it is not the main one (`compare`)",
    "controllers": "`[controllers.NAME]`: parameters of controller NAME when it is not the main one (`compare`)",
    "tuning": "the tuner of `biped-adrc tune`: `name` and that plugin's parameters",
    "plant_perturbation": "the plant built otherwise than the controller's model (a robustness study's mismatch)",
    "push": "`[[push]]`: force impulses on the simulated robot, each on a named link",
    "fall": "when a simulated run has fallen, besides the rules that always hold",
    "compare": "what `biped-adrc compare` runs on this scenario",
}

PUSH_KEYS = {
    "link": ("str", None, "", "a link of the plant's URDF (a wrong name's error lists them)"),
    "t": ("float", None, "s", "when the push starts"),
    "duration": ("float", None, "s", "how long it lasts"),
    "force": ("list[float]", None, "N", "[fx, fy, fz] in the world frame, at the link's centre of mass"),
}


def add_parser(sub) -> None:
    p = sub.add_parser("plugins", help="list the registered plugins by kind, describe one, or print the config reference",
                       description="List observers, controllers, references, transports and tuners found through "
                                   "their entry-point groups (biped_adrc.observers, ...); describe one plugin's "
                                   "parameters; or print the configuration reference (markdown) generated from "
                                   "every plugin's parameter dataclass and the scenario's own keys.",
                       epilog="--reference --builtin is docs/config-reference.md. An unknown --describe name is exit "
                              "status 2 with the installed names. See docs/plugins.md.")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--describe", metavar="NAME", help="show a plugin's parameters with defaults and units")
    what.add_argument("--reference", action="store_true",
                      help="print the configuration reference as markdown (docs/config-reference.md)")
    p.add_argument("--builtin", action="store_true",
                   help="only the plugins that come with biped-adrc (with --reference: the committed page)")
    p.add_argument("--json", metavar="PATH", help="write the listing or the description as JSON ('-' for stdout)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=main)


def is_builtin(kind: str, name: str) -> bool:
    return registry.entry(kind, name).value.startswith("biped_adrc.")


def plugin_names(kind: str, builtin: bool) -> list[str]:
    return [n for n in registry.names(kind) if not builtin or is_builtin(kind, n)]


def describe(name: str) -> dict:
    """{kind: {entry_point, summary, params}} for every kind that has a plugin named ``name``."""
    found = {}
    for kind in registry.KINDS:
        ep = registry.entry(kind, name)
        if ep is None:
            continue
        cls = registry.load(kind, name)
        found[kind] = {"entry_point": ep.value, "group": registry.KINDS[kind],
                       "summary": _summary(cls), "params": params.describe(cls.Params)}
    if not found:
        every = sorted({n for k in registry.KINDS for n in registry.names(k)})
        raise ConfigError(f"no plugin named '{name}'; installed: {', '.join(every)}", "--describe")
    return found


def main(args) -> int:
    if args.reference:
        if args.json:
            raise ConfigError("--json is for the listing and --describe; --reference prints markdown", "--json")
        sys.stdout.write(reference(builtin=args.builtin))
        return 0
    if args.describe:
        found = describe(args.describe)
        write_json(args.json, {args.describe: found})
        if not args.quiet and args.json != "-":
            for kind, d in found.items():
                print(f"{args.describe} ({kind}, {d['entry_point']})")
                if d["summary"]:
                    print(textwrap.fill(d["summary"].replace("`", ""), WIDTH, initial_indent="  ",
                                        subsequent_indent="  "))
                for row in d["params"]:
                    unit = f" {row['unit']}" if row["unit"] else ""
                    print(f"  {row['name']} = {toml(row['default'])}{unit}    ({row['type']})")
                    if row["help"]:
                        print(textwrap.fill(row["help"], WIDTH, initial_indent="      ", subsequent_indent="      "))
        return 0
    listing = {kind: {n: registry.entry(kind, n).value for n in plugin_names(kind, args.builtin)}
               for kind in registry.KINDS}
    write_json(args.json, listing)
    if not args.quiet and args.json != "-":
        of_kind = {name: kind for kind in TRANSPORT_KINDS for name in transports.names_of(kind)}
        for kind, entries in listing.items():
            print(f"{kind}s ({registry.KINDS[kind]}):")
            for name, value in entries.items():
                note = f"{of_kind.get(name, '?'):<10}" if kind == "transport" else ""
                print(f"  {name:<12} {note}{value}")
    return 0


# --- the configuration reference ---------------------------------------------------------

def _summary(cls) -> str:
    """The first paragraph of the class docstring (else of its module's), on one line, in
    markdown (reStructuredText's double-backquoted literals as code)."""
    doc = cls.__doc__ or getattr(sys.modules.get(cls.__module__), "__doc__", None) or ""
    return " ".join(doc.strip().split("\n\n")[0].split()).replace("``", "`")


def toml(value) -> str:
    """A default as it is written in a scenario file."""
    if value is None:
        return "(none)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(rows: list[dict]) -> list[str]:
    if not rows:
        return ["No parameters.", ""]
    out = ["| key | type | default | unit | help |", "| --- | --- | --- | --- | --- |"]
    for r in rows:
        out.append(f"| `{r['name']}` | {_cell(r['type'])} | `{_cell(toml(r['default']))}` | "
                   f"{_cell(r['unit'])} | {_cell(r['help'])} |")
    return out + [""]


def _scenario_rows(table: str, builtin: dict) -> list[dict]:
    given = builtin if table == "" else builtin.get(table, {})
    return [{"name": key, "type": tp, "default": given.get(key, default), "unit": unit, "help": help_}
            for key, (tp, default, unit, help_) in SCENARIO_KEYS[table].items()]


def _check_scenario_keys() -> None:
    """Every key the scenario reads is described here, and nothing else."""
    if set(scenario.TOP_KEYS) != set(SCENARIO_KEYS[""]) | set(TABLES):
        raise RuntimeError(f"scenario top-level keys {sorted(scenario.TOP_KEYS)} and the reference's "
                           f"{sorted(SCENARIO_KEYS[''])} + {sorted(TABLES)} differ")
    for table, keys in scenario.TABLE_KEYS.items():
        if set(keys) != set(SCENARIO_KEYS.get(table, {})):
            raise RuntimeError(f"[{table}] keys {sorted(keys)} and the reference's "
                               f"{sorted(SCENARIO_KEYS.get(table, {}))} differ")


def _builtin_settings(kind: str, name: str, builtin: dict) -> str:
    """What the built-in paper scenario sets for this plugin, as a sentence (or '')."""
    main = builtin.get(PLUGIN_TABLE[kind], {})
    if main.get("name") == name:
        where, table = PLUGIN_TABLE[kind], main
    elif name in builtin.get(OTHER_TABLES.get(kind, ""), {}):
        where, table = f"{OTHER_TABLES[kind]}.{name}", builtin[OTHER_TABLES[kind]][name]
    else:
        return ""
    keys = {k: v for k, v in table.items() if k not in ("name", "control_period")}
    shown = ", ".join(f"`{k} = {toml(v)}`" for k, v in keys.items()) or "its defaults"
    return f"The built-in paper scenario uses it in `[{where}]` with {shown}."


def reference(builtin: bool = False) -> str:
    """The configuration reference as markdown: the scenario's keys and every registered
    plugin's (only biped-adrc's own with ``builtin``)."""
    _check_scenario_keys()
    paper = scenario.Scenario.load(None).config
    out = ["# Configuration reference", "",
           "<!-- Generated by `biped-adrc plugins --reference --builtin` from the parameter dataclasses; "
           "do not edit by hand (tests/test_config_reference.py checks it). -->", "",
           "One experiment is one TOML scenario file; the built-in paper scenario "
           "(`framework/run/scenarios/paper.toml`) fills whatever a file leaves out, and "
           "`--set TABLE.KEY=VALUE` overrides any key from the command line. A plugin table "
           "(`[observer]`, `[controller]`, `[reference]`, `[transport]`, `[tuning]`) keeps the built-in "
           "scenario's parameters only while it names the same plugin: naming another starts from that "
           "plugin's defaults below. An unknown key, or a value of the wrong type, is an error that names "
           "the file, the table and what is allowed.", "",
           "Defaults of the scenario's own keys are the values a file gets when it leaves the key out "
           "(the built-in scenario's, else the code's). `biped-adrc plugins --describe NAME` shows the "
           "parameters of an installed plugin, third-party ones included.", "",
           "## Scenario file", "", "### Top level", ""]
    out += _table(_scenario_rows("", paper))
    out += ["| table | what |", "| --- | --- |"]
    out += [f"| `[{t}]` | {_cell(what)} |" for t, what in TABLES.items()] + [""]
    for table in ("robot", "nominal", "actuation", "compare"):
        out += [f"### [{table}]", "", TABLES[table][0].upper() + TABLES[table][1:] + ".", ""]
        out += _table(_scenario_rows(table, paper))
    out += ["### [plant_perturbation]", "", _summary(perturbation) + " Applied to the plant only: the nominal "
            "model, and with it every observer, controller and tuner, never sees it.", ""]
    out += _table(params.describe(perturbation.PlantPerturbation))
    out += ["### [[push]]", "", _summary(push) + " The force is held over each control period it covers "
            "(J(q)^T F at the period's start).", ""]
    out += _table([{"name": k, "type": tp, "default": d, "unit": u, "help": h} for k, (tp, d, u, h) in PUSH_KEYS.items()])
    out += ["### [fall]", "", _summary(fall.FallParams), ""]
    out += _table(params.describe(fall.FallParams))
    out += ["### [contact]", "",
            "`model` picks the contact model: " + ", ".join(f"`\"{m}\"`" for m in CONTACT_MODELS)
            + f" (default `\"compliant\"`; the built-in scenario: `{toml(paper.get('contact', {}).get('model'))}` "
              "with " + ", ".join(f"`{k} = {toml(v)}`" for k, v in paper.get("contact", {}).items() if k != "model")
            + "). The other keys are the model's:", ""]
    for model, cls in CONTACT_MODELS.items():
        out += [f"#### model = \"{model}\"", "", _summary(cls), ""]
        out += _table(params.describe(cls.Params))
    out += ["### [transport] control_period", ""]
    out += _table(_scenario_rows("transport", paper))
    out += ["## Plugins", "",
            "Each plugin is configured in its kind's table, with `name` = the plugin's entry-point name: "
            + ", ".join(f"{kind}s in `[{PLUGIN_TABLE[kind]}]`" for kind in registry.KINDS)
            + "; observers and controllers that `compare` runs besides the main ones in "
              "`[observers.NAME]` and `[controllers.NAME]`.", ""]
    for kind, group in registry.KINDS.items():
        out += [f"### {kind.capitalize()}s (`{group}`)", ""]
        for name in plugin_names(kind, builtin):
            cls = registry.load(kind, name)
            out += [f"#### {name}", "", f"`{registry.entry(kind, name).value}` -- {_summary(cls)}", ""]
            note = _builtin_settings(kind, name, paper)
            if note:
                out += [note, ""]
            out += _table(params.describe(cls.Params))
    return "\n".join(out).rstrip("\n") + "\n"
