"""The colours of the reference and the runs: one scheme for the figures, the report and
the meshcat view.

The paper's Fig. 5 convention: the reference blue, the first run red, the second green,
further runs orange, purple, teal, brown, pink. A run's colour is its place in the list
of runs, so the same files in the same order have the same colours in `report` and
`view`. RGB components are 0-1 floats (matplotlib takes them as they are).
"""

from __future__ import annotations

REFERENCE = (0.15, 0.35, 0.95)
REFERENCE_NAME = "blue"
GHOST_OPACITY = 0.45          # the reference drawn over the runs in meshcat: translucent
RUNS = ((0.90, 0.10, 0.10),
        (0.10, 0.70, 0.15),
        (0.95, 0.55, 0.05),
        (0.55, 0.20, 0.80),
        (0.05, 0.65, 0.70),
        (0.55, 0.35, 0.20),
        (0.90, 0.40, 0.70))
RUN_NAMES = ("red", "green", "orange", "purple", "teal", "brown", "pink")


def run_color(i: int) -> tuple[float, float, float]:
    """The colour of the ``i``-th run (0: the first); the scheme repeats past its end."""
    return RUNS[i % len(RUNS)]


def run_color_name(i: int) -> str:
    return RUN_NAMES[i % len(RUN_NAMES)]


def hex_color(rgb) -> str:
    """'#rrggbb', rounded as matplotlib rounds (its SVG strokes read the same)."""
    return "#" + "".join(f"{int(round(255 * float(c))):02x}" for c in rgb[:3])
