"""The certificates' solve times (paper sections 5-6), on the scenario's gains (its GPI
order and bandwidths), each the median of repeats:

- the Riccati equation (18) of the coupled system, N = 4n + n(p+1) (one solve at lambda = 1,
  and the whole lambda search of the riccati tuner);
- the decoupled invariant-ellipsoid SDPs (Lemma 3) of every coordinate with their alpha searches;
- the coupled invariant-ellipsoid SDP with its alpha search (solved through its block structure).
"""

from __future__ import annotations

import time

import numpy as np

from biped_adrc.run.scenario import build
from biped_adrc.run.tuning import make_tuner

TARGETS = {"riccati_coupled_ms": 50.0, "ellipsoid_decoupled_s": 2.0, "ellipsoid_coupled_s": 20.0}


def _median_time(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), out


def measure(scenario, repeat: int) -> dict:
    exp = build(scenario)
    ctx = exp.context
    tuner = lambda method, **extra: make_tuner(scenario, exp, method, extra)[0]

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
    return out
