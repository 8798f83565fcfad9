"""Playback: a run resampled at a display rate into a meshcat Animation.

meshcat keys every animated node per frame and adds play / pause / reset / time-scrubber
/ speed controls under "Animations" in the page's control panel; a static page carries
the same animation and controls.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from meshcat.animation import Animation

LOOPS = 1_000_000      # "repeat for ever", as a count three.js accepts


def frame_ticks(t: np.ndarray, fps: float) -> np.ndarray:
    """Log rows shown at ``fps`` frames per second of run time (the last row included)."""
    t = np.asarray(t, dtype=float)
    finite = t[np.isfinite(t)]
    if finite.size == 0:
        return np.zeros(0, dtype=int)
    span = float(finite[-1] - finite[0])
    times = finite[0] + np.arange(int(np.floor(span * fps + 1e-9)) + 1) / fps
    rows = np.searchsorted(finite, times - 1e-9)
    rows = np.unique(np.append(np.minimum(rows, finite.size - 1), finite.size - 1))
    return rows


def build(viewer, frames: int, fps: float, draw: Callable[[object, int], None]):
    """An Animation of ``frames`` frames at ``fps``; ``draw(target, frame)`` poses the scene
    into ``target`` (an animation frame, used like the viewer)."""
    animation = Animation(default_framerate=fps)
    for f in range(frames):
        with animation.at_frame(viewer, f) as target:
            draw(target, f)
    return animation


def play(viewer, animation, loop: bool = True) -> None:
    viewer.set_animation(animation, play=True, repetitions=LOOPS if loop else 1)
