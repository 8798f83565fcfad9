"""`biped-adrc plugins`: what is registered, by kind; one plugin's parameters; the
configuration reference (docs/config-reference.md) generated from the parameter dataclasses."""

from __future__ import annotations

import sys
import textwrap

from biped_adrc.core import params, registry
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.transport import KINDS as TRANSPORT_KINDS
from biped_adrc.run import schema, transports
from biped_adrc.run.scenario import Scenario

from .common import write_json

WIDTH = 100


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


def _rows(cls, given: dict) -> list[dict]:
    """The rows of a dataclass of the scenario's own keys, each default the built-in
    scenario's where it sets the key (``given``), else the code's."""
    return [{**row, "default": given.get(row["name"], row["default"])} for row in params.describe(cls)]


def _builtin_settings(kind: str, name: str, builtin: dict) -> str:
    """What the built-in paper scenario sets for this plugin, as a sentence (or '')."""
    main, others = schema.MAIN[kind], schema.OTHERS.get(kind)
    if builtin.get(main.key, {}).get("name") == name:
        where, table = main.key, builtin[main.key]
    elif others is not None and name in builtin.get(others.key, {}):
        where, table = f"{others.key}.{name}", builtin[others.key][name]
    else:
        return ""
    keys = {k: v for k, v in table.items() if k not in schema.own_keys(main)}
    shown = ", ".join(f"`{k} = {toml(v)}`" for k, v in keys.items()) or "its defaults"
    return f"The built-in paper scenario uses it in `[{where}]` with {shown}."


def _contact(table: schema.Table, given: dict) -> list[str]:
    out = ["`model` picks the contact model: " + ", ".join(f"`\"{m}\"`" for m in table.models)
           + f" (default `\"compliant\"`; the built-in scenario: `{toml(given.get('model'))}` with "
           + ", ".join(f"`{k} = {toml(v)}`" for k, v in given.items() if k != "model")
           + "). The other keys are the model's:", ""]
    for model, cls in table.models.items():
        out += [f"#### model = \"{model}\"", "", _summary(cls), ""]
        out += _table(params.describe(cls.Params))
    return out


def _section(table: schema.Table, builtin: dict) -> list[str]:
    """The reference of one scenario table: what it is, then its keys."""
    heading = f"[[{table.key}]]" if table.array else f"[{table.key}]"
    given = builtin.get(table.key, {})
    out = [f"### {heading}", "", " ".join(filter(None, [table.what[0].upper() + table.what[1:] + ".", table.note])), ""]
    if table.models:
        return out + _contact(table, given)
    if table.params:
        out += _table(_rows(table.params, given if isinstance(given, dict) else {}))
    return out


def reference(builtin: bool = False) -> str:
    """The configuration reference as markdown: the scenario's keys (run/schema.py) and every
    registered plugin's (only biped-adrc's own with ``builtin``)."""
    paper = Scenario.load(None).config
    plugin_tables = ", ".join(f"`[{t.key}]`" for t in schema.TABLES if t.plugin)
    out = ["# Configuration reference", "",
           "<!-- Generated by `biped-adrc plugins --reference --builtin` from the parameter dataclasses; "
           "do not edit by hand (tests/test_config_reference.py checks it). -->", "",
           "One experiment is one TOML scenario file; the built-in paper scenario "
           "(`framework/run/scenarios/paper.toml`) fills whatever a file leaves out, and "
           "`--set TABLE.KEY=VALUE` overrides any key from the command line. A plugin table "
           f"({plugin_tables}) keeps the built-in scenario's parameters only while it names the same plugin: "
           "naming another starts from that plugin's `[observers.NAME]` / `[controllers.NAME]` table if the "
           "scenario has one, else from its defaults below. An unknown key, or a value of the wrong type, is an "
           "error that names the file, the table and what is allowed.", "",
           "A plugin's parameters have one place: the main observer's and controller's are in `[observer]` and "
           "`[controller]`, and `[observers.NAME]` / `[controllers.NAME]` hold those of the others (`compare`'s "
           "runs). A file or a `--set` that writes `[observers.NAME]` for the main observer NAME writes "
           "`[observer]`; a file that gives one key in both places with two values is an error.", "",
           "Defaults of the scenario's own keys are the values a file gets when it leaves the key out "
           "(the built-in scenario's, else the code's). `biped-adrc plugins --describe NAME` shows the "
           "parameters of an installed plugin, third-party ones included.", "",
           "## Scenario file", "", "### Top level", ""]
    out += _table(_rows(schema.TopLevel, paper))
    out += ["| table | what |", "| --- | --- |"]
    out += [f"| `[{t.key}]` | {_cell(t.what)} |" for t in schema.TABLES] + [""]
    for table in schema.TABLES:
        out += _section(table, paper)
    out += ["## Plugins", "",
            "Each plugin is configured in its kind's table, with `name` = the plugin's entry-point name: "
            + ", ".join(f"{kind}s in `[{schema.MAIN[kind].key}]`" for kind in registry.KINDS)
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
