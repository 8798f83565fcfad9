"""`biped-adrc plugins`: what is registered, by kind."""

from __future__ import annotations


from biped_adrc import params, registry


def add_parser(sub) -> None:
    p = sub.add_parser("plugins", help="list the registered plugins by kind",
                       description="List observers, controllers, references, transports and tuners found through "
                                   "their entry-point groups (biped_adrc.observers, ...).")
    p.add_argument("--describe", metavar="NAME", help="show a plugin's parameters with defaults and units")
    p.add_argument("--json", metavar="PATH", help="write the listing as JSON ('-' for stdout)")
    p.set_defaults(func=main)


def main(args) -> int:
    if args.describe:
        found = [(k, registry.entry(k, args.describe)) for k in registry.KINDS if registry.entry(k, args.describe)]
        if not found:
            every = sorted({n for k in registry.KINDS for n in registry.names(k)})
            from biped_adrc.errors import ConfigError
            raise ConfigError(f"no plugin named '{args.describe}'; installed: {', '.join(every)}")
        for kind, ep in found:
            cls = registry.load(kind, args.describe)
            print(f"{args.describe} ({kind}, {ep.value})")
            doc = (cls.__doc__ or "").strip().splitlines()
            if doc:
                print(f"  {doc[0]}")
            for row in params.describe(cls.Params):
                unit = f" [{row['unit']}]" if row["unit"] else ""
                print(f"  {row['name']:<22} {row['type']:<16} default {row['default']!r}{unit}  {row['help']}")
        return 0
    listing = {kind: {n: registry.entry(kind, n).value for n in registry.names(kind)} for kind in registry.KINDS}
    if args.json:
        from .common import write_json
        write_json(args.json, listing)
        if args.json == "-":
            return 0
    for kind, entries in listing.items():
        print(f"{kind}s ({registry.KINDS[kind]}):")
        for name, value in entries.items():
            print(f"  {name:<12} {value}")
    return 0
