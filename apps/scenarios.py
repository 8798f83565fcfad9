"""`biped-adrc scenarios`: the shipped scenarios, a line each; any command takes the name
where a scenario file goes."""

from __future__ import annotations

from biped_adrc.run.scenario import catalogue

from .common import write_json


def add_parser(sub) -> None:
    p = sub.add_parser("scenarios", help="list the shipped scenarios",
                       description="List the scenarios shipped with the package, a line each: name, robot, "
                                   "what it is. Give the name where a scenario file goes, e.g. "
                                   "'biped-adrc simulate bolt-stand' or 'biped-adrc compare bolt-ground' "
                                   "(a file of that name wins).")
    p.add_argument("--json", metavar="PATH", help="write the list as JSON ('-' for stdout): "
                                                  "[{\"name\", \"robot\", \"description\"}, ...]")
    p.set_defaults(func=run)


def run(args) -> int:
    rows = catalogue()
    if args.json != "-":
        width = max(len(r["name"]) for r in rows) + 2
        robot_width = max(len(r["robot"]) for r in rows) + 2
        for r in rows:
            print(f"{r['name']:<{width}}{r['robot']:<{robot_width}}{r['description']}")
    write_json(args.json, rows)
    return 0
