"""Run metrics (paper section 8).

Estimation error Delta = x - x-hat over all coordinates (the paper's MSE = ||Delta||);
tracking error x - x* = Delta + sigma over the driven coordinates (MSE_tr = ||Delta + sigma||),
with x = (q, q') the true state -- or, for a run on a real robot, which has none, the measured
positions (velocities unknown): the summary's ``against`` says which. For each: the ultimate bound (max of the norm over the last second),
and for tracking the convergence time (first time after which the norm stays within twice
its ultimate bound; None when there is none: the norm was never outside that band, so the
error never came down from anything, or it is still outside at the end) and the RMS.
Effort: peak |u|, the time the command spent saturated (any coordinate clipped to its
limit) and its total variation (chattering). Stance slip: the loaded tips'
horizontal travel over the reference's last cycle (slip.py; the last second for a reference
with no cycle), where the log has contact forces and the tips' positions.

Walking, from the true state (the measured positions and the estimated velocities on a real
robot): the torso's forward travel ``distance_m`` (its x0 -- the virtual base's base_x --
from the first tick to the last), the mean speed over the run, the touchdowns (a tip whose
normal force rises above TOUCHDOWN_ON of the robot's weight after having fallen below
TOUCHDOWN_OFF of it) and the mechanical cost of transport sum_j int |u_j q'_j| dt / (m g
distance) over the driven coordinates -- the paper's virtual base included, when it is driven.

A log is self-contained: it carries the plant's mass (meta "mass_kg") and the tips' true
positions (the column "tip_positions"), so ``summarize(log)`` gives the same figures in the
run, in ``report`` of its file and in a sweep's row. ``METRICS`` is the one list of what a
run is judged by: the command line's tables and the sweep's columns are taken from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.logs.runlog import RunLog
from .slip import stance_slip
from .touchdowns import touchdowns

WINDOW_S = 1.0
G = 9.81                    # m/s^2: the weight m g of the cost of transport and of the touchdowns
TOUCHDOWN_ON, TOUCHDOWN_OFF = 0.05, 0.01    # of the weight: a tip loaded, and unloaded again
SETTLING_S = 0.05           # a tip loaded this soon after the start stood there: no step
FORWARD = ("x0", "base_x")  # the torso's forward coordinate: the planar biped's, the virtual base's



@dataclass(frozen=True)
class Metric:
    """One figure of a run: its key in ``summarize``, its column header and format, and the
    table it is printed in ('run': every run; 'walk': a run on the joints alone as well)."""

    key: str
    header: str
    fmt: str
    table: str = "run"


METRICS = (
    Metric("estimation_bound", "est.bound", ".4f"), Metric("tracking_bound", "trk.bound", ".4f"),
    Metric("convergence_time_s", "conv.t[s]", ".3f"), Metric("rms_tracking", "rms.trk", ".4f"),
    Metric("max_abs_u", "max|u|", ".1f"), Metric("saturation_s", "sat[s]", ".3f"),
    Metric("u_total_variation", "TV(u)", ".1f"), Metric("stance_slip_m", "slip[m]", ".5f"),
    Metric("distance_m", "dist[m]", ".2f", "walk"), Metric("steps", "steps", "d", "walk"),
    Metric("speed_mps", "speed[m/s]", ".3f", "walk"), Metric("cost_of_transport", "CoT", ".3f", "walk"),
    Metric("fell", "fell", "", "walk"),
)
METRIC_KEYS = tuple(m.key for m in METRICS)

# The comparison table of `simulate`, `compare` and `report`: (key of summarize, header, format);
# and what a run on the joints alone is judged by besides (a walk: simulate and compare print them).
COLUMNS = [(m.key, m.header, m.fmt) for m in METRICS if m.table == "run"]
WALK_COLUMNS = [(m.key, m.header, m.fmt) for m in METRICS if m.table == "walk"]


def cell(value, fmt: str) -> str:
    """A metric as a table cell; a value that does not exist (a run that never converges) is —."""
    return "—" if value is None else format(value, fmt)


def has_truth(log: RunLog) -> bool:
    """Whether the log knows the true state (a simulator or an emulator), else only what
    was measured (a real robot)."""
    return not np.isnan(log["q_true"]).all()


def _truth(log: RunLog) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) the errors are against: the true state, else (hardware) the measured positions."""
    if not has_truth(log):
        return log["y"], np.full_like(log["y"], np.nan)
    return log["q_true"], log["v_true"]


def estimation_norm(log: RunLog, q_hat: np.ndarray | None = None, v_hat: np.ndarray | None = None) -> np.ndarray:
    """||x - x-hat|| per tick over all coordinates, of the run's own estimate or of another
    (an observer replayed on the run, replay.py)."""
    qt, vt = _truth(log)
    q_hat = log["q_hat"] if q_hat is None else q_hat
    v_hat = log["v_hat"] if v_hat is None else v_hat
    return _norm(np.hstack([qt - q_hat, vt - v_hat]))


def error_norms(log: RunLog) -> tuple[np.ndarray, np.ndarray]:
    """(||x - x-hat||, ||x - x*|| over the driven coordinates) per tick."""
    act = np.asarray(log.meta["actuated"])
    qt, vt = _truth(log)
    trk = np.hstack([(qt - log["q_ref"])[:, act], (vt - log["v_ref"])[:, act]])
    return estimation_norm(log), _norm(trk)


def _norm(e: np.ndarray) -> np.ndarray:
    finite = np.isfinite(e)
    return np.sqrt(np.sum(np.where(finite, e, 0.0) ** 2, axis=1)) if finite.any() else np.full(len(e), np.nan)


def ultimate_bound(t: np.ndarray, norm: np.ndarray, window: float = WINDOW_S) -> float:
    if len(t) == 0:
        return float("nan")
    return float(np.max(norm[t >= t[-1] - window + 1e-12]))


def convergence_time(t: np.ndarray, norm: np.ndarray, bound: float) -> float | None:
    outside = np.flatnonzero(norm > 2.0 * bound)
    if len(outside) == 0 or outside[-1] + 1 >= len(t):
        return None
    return float(t[outside[-1] + 1])


def cycle_slip(log: RunLog, tips=None) -> float | None:
    """Stance slip over the last cycle of the reference (meta "reference_cycle_s"), from the
    logged tip positions; ``tips`` (q in the log's coordinates -> (k, 3) positions) stands in
    for a log that has none (before 0.2). None without truth or without a tip that ever carried
    load."""
    forces = log["tip_forces"]
    if not has_truth(log) or forces.shape[1] == 0 or not np.any(np.nan_to_num(forces[:, :, 2]) > 0):
        return None                                     # no truth, or no tip ever carried load
    t = log["t"]
    window = log.meta.get("reference_cycle_s") or WINDOW_S
    last = np.flatnonzero(t >= t[-1] - window + 1e-12)
    positions = log["tip_positions"][last]
    if not np.isfinite(positions).all():
        q = log["q_true"][last]
        if tips is None or not np.isfinite(q).all():
            return None
        positions = np.array([tips(row) for row in q])
    return stance_slip(positions, np.nan_to_num(forces[last]))


def saturation_time(log: RunLog) -> float:
    """Seconds during which the saturation clipped the command (u != u_cmd on a coordinate)."""
    u, asked = log["u"], log["u_cmd"]
    finite = np.isfinite(u).all(axis=1) & np.isfinite(asked).all(axis=1)
    clipped = np.any(u != asked, axis=1) & finite
    return float(np.count_nonzero(clipped) * log.meta.get("period", 0.0))


def _positions(log: RunLog) -> np.ndarray:
    """The positions the walking metrics are of: the true ones, else (a real robot) the measured."""
    return log["q_true"] if has_truth(log) else log["y"]


def distance(log: RunLog) -> float | None:
    """Forward travel of the torso (its coordinate of FORWARD, in m) from the first tick at
    which it is known to the last; None when the log has no such coordinate (a held torso)."""
    names = list(log.meta.get("coordinates", ()))
    forward = next((c for c in FORWARD if c in names), None)
    if forward is None:
        return None
    x = _positions(log)[:, names.index(forward)]
    known = np.flatnonzero(np.isfinite(x))
    return float(x[known[-1]] - x[known[0]]) if len(known) else None


def steps(log: RunLog, mass: float | None = None) -> int | None:
    """The steps: touchdowns of a tip other than the one that touched down last. A touchdown is
    a tip's normal force (z) rising above TOUCHDOWN_ON of the weight after having been below
    TOUCHDOWN_OFF of it (the gap between the two keeps a compliant floor's chatter from
    counting), and a foot that bounces and lands again makes no new step. A tip above
    TOUCHDOWN_OFF at the first tick stands from the start, and one that takes its load within
    SETTLING_S of it was set on the ground there (a rigid floor holds it from its first
    physics step on): neither is a step. The weight is ``mass``
    times G; without a mass, the time mean of the tips' summed normal force -- which is the
    weight when the feet alone carry the robot, and less when a virtual base carries part of
    it. None when the log has no contact forces (a real robot's)."""
    fz = log["tip_forces"][:, :, 2]
    if fz.shape[1] == 0 or len(fz) == 0 or not np.isfinite(fz).any():
        return None
    fz = np.nan_to_num(fz)
    weight = mass * G if mass else float(np.mean(np.sum(fz, axis=1)))
    if not weight > 0:
        return 0
    t = log["t"]
    found = [(row, tip) for row, tip in touchdowns(fz, TOUCHDOWN_ON * weight, TOUCHDOWN_OFF * weight)
             if t[row] - t[0] >= SETTLING_S]          # a foot set on the ground at the start takes its load
    if fz.shape[1] == 1:
        return len(found)
    # A step lands the other foot: a foot that bounces back onto the ground is the same step.
    tips = np.array([tip for _, tip in found])
    return int(np.count_nonzero(np.diff(tips) != 0) + (len(tips) > 0))


def cost_of_transport(log: RunLog, mass: float | None, travelled: float | None) -> float | None:
    """sum_j int |u_j q'_j| dt / (mass G travelled) over the driven coordinates (meta
    "actuated"), u held over each tick (a left-rectangle sum over the ticks' intervals); q'
    the true velocity where it is known, else the estimated one. None without a mass or with
    no more than 1 mm travelled."""
    if not mass or travelled is None or travelled <= 1e-3:
        return None
    act = np.asarray(log.meta["actuated"], dtype=int)
    t, u = log["t"], log["u"]
    if len(t) < 2:
        return None
    vt, vh = log["v_true"][:, act], log["v_hat"][:, act]
    qdot = np.where(np.isfinite(vt), vt, vh)
    power = np.nan_to_num(np.abs(u * qdot)).sum(axis=1)
    work = float(np.sum(power[:-1] * np.diff(t)))
    return work / (mass * G * travelled)


def summarize(log: RunLog, tips=None, mass: float | None = None) -> dict:
    """The metrics of a run, from its log alone: the mass is the log's (meta "mass_kg": the
    touchdowns' weight and the cost of transport; none, as in a log before 0.2: the touchdowns
    weigh by the tip forces, and there is no cost of transport) and the slip is of its logged
    tip positions. ``tips`` and ``mass`` stand in for what an older log lacks."""
    mass = log.meta.get("mass_kg") if mass is None else mass
    t = log["t"]
    u = log["u"]
    ended = log.status()
    if ended == "diverged":
        # No ultimate bound exists for a run that blew up: report it as unbounded.
        est_bound = trk_bound = rms = float("inf")
        conv = slip = None
    else:
        est, trk = error_norms(log)
        est_bound, trk_bound = ultimate_bound(t, est), ultimate_bound(t, trk)
        conv = convergence_time(t, trk, trk_bound)
        rms = float(np.sqrt(np.mean(trk ** 2))) if len(trk) else float("nan")
        slip = cycle_slip(log, tips) if len(t) else None
    ending = [ev for ev in log.events if ev["kind"] == ended]
    duration = float(t[-1] - t[0]) if len(t) else 0.0
    travelled = distance(log) if len(t) else None
    return {
        "status": ended,
        "ended_at_s": float(ending[-1]["t"]) if ending else (float(t[-1]) if len(t) else 0.0),
        "estimation_bound": est_bound,
        "tracking_bound": trk_bound,
        "convergence_time_s": conv,
        "rms_tracking": rms,
        "max_abs_u": float(np.max(np.abs(u))) if len(u) else 0.0,
        "saturation_s": saturation_time(log),
        "u_total_variation": float(np.sum(np.abs(np.diff(u, axis=0)))) if len(u) > 1 else 0.0,
        "stance_slip_m": slip,
        "duration_s": duration,
        "ticks": int(log.size),
        "nan_measurements": int(np.count_nonzero(log["flags"] & 1)),
        # What the errors are against: the true state, or (a real robot) the measured positions,
        # against which the estimation error is the observer's output error alone.
        "against": "true state" if has_truth(log) else "measured positions",
        "distance_m": travelled,
        "steps": steps(log, mass),
        "fell": ended == "fell",
        "speed_mps": travelled / duration if travelled is not None and duration > 0 else None,
        "cost_of_transport": cost_of_transport(log, mass, travelled),
    }
