"""`biped-adrc tune`: observer and controller gains with a certificate (paper sections 5-6)."""

from __future__ import annotations

import numpy as np

from biped_adrc.analysis import certificate_check, metrics
from biped_adrc.core import loop, toml
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.transport import SIMULATOR
from biped_adrc.run import transports
from biped_adrc.run.scenario import build
from biped_adrc.run.tuning import make_tuner

from .common import Progress, add_scenario_args, check_outputs, load_scenario, make_parent, write_json


def add_parser(sub) -> None:
    p = sub.add_parser("tune", help="design gains by Ackermann, Riccati (Theorem 1) or invariant ellipsoid (Lemma 3)",
                       description="Design GPI observer and ADRC gains for the scenario's robot and report the "
                                   "certificate: pole placement (Ackermann, eq. 15), the Riccati certificate of "
                                   "Theorem 1 (eq. 16-18) or the smallest invariant ellipsoid of Lemma 3. Tuner "
                                   "parameters come from the scenario's [tuning] table; the observer order and the "
                                   "bandwidths default to the scenario's [observer] and [controller].",
                       epilog="JSON: method, coordinates, gains (H, L, K), certified_tracking_bound, alpha_q, beta, "
                              "solver_status, solve_time_s, assumed_disturbance (f0, f1, x_star_max of Assumption 1), "
                              "certificate, and with --check the measured and certified bounds. See "
                              "docs/certificates.md.")
    add_scenario_args(p)
    p.add_argument("--method", help="tuner plugin: ackermann, riccati, ellipsoid, or an installed one "
                                    "(default: [tuning] name, else ackermann)")
    p.add_argument("--gains-out", metavar="PATH", help="write the gains as TOML, for simulate/compare --gains PATH")
    p.add_argument("--check", action="store_true",
                   help="simulate the scenario with the designed gains, measure the disturbance bound of "
                        "Assumption 1 on the run (second half), certify the gains for it and report the "
                        "measured / certified ultimate tracking bound")
    p.set_defaults(func=main)


def _first(value):
    """A per-system certificate entry as one number (the largest over coordinates)."""
    if isinstance(value, (list, tuple, np.ndarray)):
        arr = np.asarray(value, dtype=float)
        return float(np.max(arr)) if arr.size else None
    return None if value is None else float(value)


def main(args) -> int:
    check_outputs({"--json": args.json, "--gains-out": args.gains_out})
    scenario = load_scenario(args)
    if args.check:
        transports.require(scenario, SIMULATOR, "tune --check")
    exp = build(scenario)
    tuner, method = make_tuner(scenario, exp, args.method)
    bar = tuner.progress = Progress(method, not args.quiet)
    try:
        design = tuner.design()
    finally:
        bar.close()
    cert = design.certificate
    result = {
        "method": design.method,
        "coordinates": list(exp.context.nominal.names),
        "gains": {"H": np.asarray(design.H).tolist(), "L": np.asarray(design.L).tolist(), "K": np.asarray(design.K).tolist()},
        "certified_tracking_bound": cert.get("tracking_bound"),
        "alpha_q": _first(cert.get("alpha_Q")),
        "beta": _first(cert.get("beta")),
        "solver_status": _status(cert, method),
        "solve_time_s": cert.get("solve_time"),
        "assumed_disturbance": _assumption(tuner.params),
        "certificate": cert,
    }
    if args.check:
        result["check"] = _check(args, exp, tuner, design, method)
    if args.gains_out:
        _write_gains(args.gains_out, exp, design)
        if not args.quiet:
            print(f"wrote the gains to {args.gains_out} (simulate or compare --gains {args.gains_out})")
    if not args.quiet:
        print(f"# {scenario.source}; tuner {method}, {len(result['coordinates'])} coordinates")
        H, L, K = (np.asarray(x) for x in (design.H, design.L, design.K))
        print(f"observer injection gains [h1 h2 | l0..lp] (first coordinate): {np.r_[H[0], L[0]].round(4).tolist()}")
        print(f"controller gains [k_p k_d] (first coordinate): {K[0].round(4).tolist()}")
        if result["certified_tracking_bound"] is not None:
            line = f"certified ultimate bound on ||x - x*||: {result['certified_tracking_bound']:.4g}"
            a = result["assumed_disturbance"]
            if a:
                line += (f", assuming ||f~||^2 <= f0 + f1 ||x||^2 with f0 = {a['f0']:.4g}, f1 = {a['f1']:.4g} and "
                         f"|x*| <= {a['x_star_max']:.4g} (Assumption 1; [tuning] f0, f1, x_star_max; --check "
                         "measures f0 on a run)")
            print(line)
        for key in ("alpha_q", "beta", "solve_time_s"):
            if result[key] is not None:
                print(f"{key}: {result[key]:.4g}")
        if args.check:
            c = result["check"]
            print(f"check on a {c['duration_s']:.3g}-s run ({c['status']}): disturbance bound sqrt(f0) per coordinate "
                  f"{np.sqrt(c['f0']).round(3).tolist()} (t >= {c['since_s']:.3g} s)")
            print(f"measured ultimate bound {c['measured_tracking_bound']:.4g}, certified {c['certified_tracking_bound']:.4g}, "
                  f"measured / certified = {c['ratio']:.3g}")
    write_json(args.json, result)
    return 0


def _gains_tables(exp, design, where: str = "--gains-out") -> dict:
    """The designed gains as the [observer] and [controller] tables of the scenario's own
    plugins (each plugin's gains_table): what --gains-out writes and --check runs."""
    H, L, K = (np.asarray(x, dtype=float) for x in (design.H, design.L, design.K))
    out = {}
    for kind, gains in (("observer", {"H": H, "L": L}), ("controller", {"K": K})):
        plugin = getattr(exp, kind)
        try:
            table = type(plugin).gains_table(gains)
        except ConfigError as exc:
            raise ConfigError(f"{kind} '{exp.names[kind]}': {exc.message}", where) from None
        out[kind] = {"name": exp.names[kind], **table}
    return out


def _check(args, exp, tuner, design, method: str) -> dict:
    """The certificate against the nonlinear closed loop: simulate with the designed gains,
    measure f0 of Assumption 1 on the second half of the run, certify the gains for it and
    compare the ultimate bounds over the driven coordinates (biped_adrc.analysis.certificate_check)."""
    tables = _gains_tables(exp, design, "--check")
    scenario = load_scenario(args, {f"{kind}.{key}": value for kind, table in tables.items()
                                    for key, value in table.items()})
    exp = build(scenario)
    log = loop.run(exp, progress=Progress("check", not args.quiet))
    run = metrics.summarize(log)
    act = exp.context.actuated
    result = certificate_check.check(exp, log, tuner, method, run["tracking_bound"],
                                     gains=tuple(np.asarray(g)[act] for g in (design.H, design.L, design.K)))
    return {"status": run["status"], "duration_s": float(log["t"][-1]), **result}


def _assumption(params) -> dict | None:
    """The disturbance bound a certificate assumed (Assumption 1), when the tuner has one."""
    if not all(hasattr(params, k) for k in ("f0", "f1", "x_star_max")):
        return None
    return {"f0": float(params.f0), "f1": float(params.f1), "x_star_max": float(params.x_star_max)}


def _status(cert: dict, method: str) -> str:
    """The solver's own status words over every system solved ('optimal', ...)."""
    found = sorted({s["status"] for s in cert.get("systems", []) if "status" in s} | ({cert["status"]} if "status" in cert else set()))
    if found:
        return ", ".join(found)
    if method == "riccati":
        return "solved (Hamiltonian ordered Schur)"
    return "not applicable (pole placement)"


def _write_gains(path: str, exp, design) -> None:
    text = toml.dumps(_gains_tables(exp, design, path),
                      f"Gains designed by `biped-adrc tune --method {design.method}`; use with --gains {path}")
    make_parent(path)
    try:
        with open(path, "w") as f:
            f.write(text)
    except OSError as exc:
        raise ConfigError(f"cannot write gains ({exc.strerror})", path) from None
