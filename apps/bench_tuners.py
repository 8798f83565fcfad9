"""`biped-adrc bench --tuners`: the certificates' solve times (paper sections 5-6).

Measured on the scenario's gains (its GPI order and bandwidths), each the median of repeats:
- the Riccati equation (18) of the coupled system, N = 4n + n(p+1) (one solve at lambda = 1,
  and the whole lambda search of the riccati tuner);
- the decoupled invariant-ellipsoid SDPs (Lemma 3) of every coordinate with their alpha searches;
- the coupled invariant-ellipsoid SDP with its alpha search (solved through its block structure).
"""

from __future__ import annotations

import time

import numpy as np

from biped_adrc.scenario import build

TARGETS = {"riccati_coupled_ms": 50.0, "ellipsoid_decoupled_s": 2.0, "ellipsoid_coupled_s": 20.0}


def _median_time(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), out


def measure(scenario, repeat: int, say) -> dict:
    from .tune import make_tuner

    ctx = build(scenario).context
    tuner = lambda method, **extra: make_tuner(scenario, ctx, method, extra)[0]

    riccati_one = tuner("riccati", form="coupled", lambda_scale=1.0)
    riccati_search = tuner("riccati", form="coupled")
    decoupled = tuner("ellipsoid", form="decoupled")
    coupled = tuner("ellipsoid", form="coupled")
    N = 4 * ctx.n + ctx.n * (riccati_one.params.order + 1)
    out = {"n": ctx.n, "order": riccati_one.params.order, "N": N}
    t, design = _median_time(riccati_one.design, max(repeat, 5))
    out["riccati_coupled_ms"] = 1e3 * t
    out["riccati_coupled_bound"] = design.certificate["tracking_bound"]
    t, _ = _median_time(riccati_search.design, repeat)
    out["riccati_coupled_lambda_search_ms"] = 1e3 * t
    t, design = _median_time(decoupled.design, repeat)
    out["ellipsoid_decoupled_s"] = t
    out["ellipsoid_decoupled_bound"] = design.certificate["tracking_bound"]
    out["ellipsoid_decoupled_solves"] = sum(s["solves"] for s in design.certificate["systems"])
    t, design = _median_time(coupled.design, repeat)
    out["ellipsoid_coupled_s"] = t
    out["ellipsoid_coupled_bound"] = design.certificate["tracking_bound"]
    out["ellipsoid_coupled_solves"] = design.certificate["systems"][0]["solves"]
    out["targets"] = TARGETS
    say(f"Riccati (18), coupled N={N}: {out['riccati_coupled_ms']:.1f} ms a solve (target <= 50 ms), "
        f"{out['riccati_coupled_lambda_search_ms']:.0f} ms with the lambda search")
    say(f"ellipsoid SDPs (Lemma 3), {ctx.n} decoupled with alpha searches: {out['ellipsoid_decoupled_s']:.2f} s "
        f"({out['ellipsoid_decoupled_solves']} solves; target <= 2 s)")
    say(f"ellipsoid SDP (Lemma 3), coupled N={N} with its alpha search: {out['ellipsoid_coupled_s']:.2f} s "
        f"({out['ellipsoid_coupled_solves']} block solves; target <= 20 s)")
    return out


def add_args(p) -> None:
    p.add_argument("--tuners", action="store_true",
                   help="measure the tuners instead: Riccati (18) for the coupled system, the decoupled and "
                        "the coupled invariant-ellipsoid SDPs with their line searches")


def selected(args) -> bool:
    return bool(args.tuners)


def run(args) -> dict:
    from .common import load_scenario
    return measure(load_scenario(args), max(1, args.repeat), (lambda *a: None) if args.quiet else print)
