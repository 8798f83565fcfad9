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
with no cycle), where the log has contact forces and ``tips`` gives the tips' positions.
"""

from __future__ import annotations

import numpy as np

from .runlog import RunLog
from .slip import stance_slip

WINDOW_S = 1.0

# The comparison table of `simulate`, `compare` and `report`: (key of summarize, header, format).
COLUMNS = [("estimation_bound", "est.bound", ".4f"), ("tracking_bound", "trk.bound", ".4f"),
           ("convergence_time_s", "conv.t[s]", ".3f"), ("rms_tracking", "rms.trk", ".4f"),
           ("max_abs_u", "max|u|", ".1f"), ("saturation_s", "sat[s]", ".3f"),
           ("u_total_variation", "TV(u)", ".1f"), ("stance_slip_m", "slip[m]", ".5f")]


def cell(value, fmt: str) -> str:
    """A metric as a table cell; a value that does not exist (a run that never converges) is —."""
    return "—" if value is None else format(value, fmt)


def has_truth(log: RunLog) -> bool:
    """Whether the log knows the true state (a simulator or an emulator), else only what
    was measured (a real robot)."""
    return not np.isnan(log["q_true"]).all()


def error_norms(log: RunLog) -> tuple[np.ndarray, np.ndarray]:
    act = np.asarray(log.meta["actuated"])
    qt, vt = log["q_true"], log["v_true"]
    if not has_truth(log):          # hardware: no truth; track the measured positions
        qt, vt = log["y"], np.full_like(log["y"], np.nan)
    est = np.hstack([qt - log["q_hat"], vt - log["v_hat"]])
    trk = np.hstack([(qt - log["q_ref"])[:, act], (vt - log["v_ref"])[:, act]])
    return _norm(est), _norm(trk)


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


def cycle_slip(log: RunLog, tips) -> float | None:
    """Stance slip over the last cycle of the reference (meta "reference_cycle_s"), or None
    without truth, without a tip that ever carried load, or without ``tips`` (q in the log's
    coordinates -> (k, 3) positions)."""
    forces = log["tip_forces"]
    if tips is None or not has_truth(log) or forces.shape[1] == 0 or not np.any(np.nan_to_num(forces[:, :, 2]) > 0):
        return None                                     # no truth, or no tip ever carried load
    t = log["t"]
    window = log.meta.get("reference_cycle_s") or WINDOW_S
    last = np.flatnonzero(t >= t[-1] - window + 1e-12)
    q = log["q_true"][last]
    if not np.isfinite(q).all():
        return None
    return stance_slip(np.array([tips(row) for row in q]), np.nan_to_num(forces[last]))


def saturation_time(log: RunLog) -> float:
    """Seconds during which the saturation clipped the command (u != u_cmd on a coordinate)."""
    u, asked = log["u"], log["u_cmd"]
    finite = np.isfinite(u).all(axis=1) & np.isfinite(asked).all(axis=1)
    clipped = np.any(u != asked, axis=1) & finite
    return float(np.count_nonzero(clipped) * log.meta.get("period", 0.0))


def summarize(log: RunLog, tips=None) -> dict:
    """The metrics of a run; ``tips``: the robot's tip positions of a configuration (for the
    stance slip), e.g. Robot.tip_positions of the plant."""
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
        "duration_s": float(t[-1] - t[0]) if len(t) else 0.0,
        "ticks": int(log.size),
        "nan_measurements": int(np.count_nonzero(log["flags"] & 1)),
        # What the errors are against: the true state, or (a real robot) the measured positions,
        # against which the estimation error is the observer's output error alone.
        "against": "true state" if has_truth(log) else "measured positions",
    }
