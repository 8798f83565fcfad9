"""The record of one run, filled tick by tick (preallocated; ``trimmed`` drops the unused tail).

Keys: t (N,), y, q_true, v_true, q_hat, v_hat, rho_hat, q_ref, v_ref, a_ref (N, n),
u_cmd, u (N, m: asked for and applied after saturation), tip_forces (N, k, 3),
flags (N,) with bit 1 = NaN measurement held. ``meta`` carries coordinate names,
actuated indices, plugin names and the scenario.
"""

from __future__ import annotations

import numpy as np

FLAG_NAN_MEASUREMENT = 1


class RunLog:
    def __init__(self, capacity: int, n: int, m: int, k: int, meta: dict):
        self.meta = meta
        self.size = 0
        z = lambda *shape: np.full(shape, np.nan)
        self.arrays = {
            "t": z(capacity), "y": z(capacity, n), "q_true": z(capacity, n), "v_true": z(capacity, n),
            "q_hat": z(capacity, n), "v_hat": z(capacity, n), "rho_hat": z(capacity, n),
            "q_ref": z(capacity, n), "v_ref": z(capacity, n), "a_ref": z(capacity, n),
            "u_cmd": z(capacity, m), "u": z(capacity, m), "tip_forces": z(capacity, k, 3),
            "flags": np.zeros(capacity, dtype=np.int64),
        }
        self.events: list[dict] = []
        a = self.arrays
        self._columns = tuple(a[key] for key in (
            "t", "y", "q_hat", "v_hat", "rho_hat", "q_ref", "v_ref", "a_ref", "u_cmd", "u",
            "q_true", "v_true", "tip_forces", "flags"))
        self._tip_shape = (k, 3)

    def append(self, t, y, est, ref, u_cmd, u, meas, flags: int = 0) -> None:
        i = self.size
        t_, y_, q_hat, v_hat, rho_hat, q_ref, v_ref, a_ref, u_cmd_, u_, q_true, v_true, forces, flags_ = self._columns
        t_[i] = t
        y_[i] = y
        q_hat[i] = est.q
        v_hat[i] = est.v
        if est.rho is not None:
            rho_hat[i] = est.rho
        q_ref[i] = ref.q
        v_ref[i] = ref.v
        a_ref[i] = ref.a
        u_cmd_[i] = u_cmd
        u_[i] = u
        if meas.true_q is not None:
            q_true[i] = meas.true_q
            v_true[i] = meas.true_v
        tip = meas.tip_forces
        if tip is not None and tip.shape == self._tip_shape:
            forces[i] = tip
        flags_[i] = flags
        self.size = i + 1

    def event(self, t: float, kind: str, detail: str = "") -> None:
        self.events.append({"t": float(t), "kind": kind, "detail": detail})

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key][: self.size]

    def save_npz(self, path) -> None:
        import json
        np.savez_compressed(path, **{k: v[: self.size] for k, v in self.arrays.items()},
                            meta=json.dumps(self.meta, default=str), events=json.dumps(self.events))
