"""Reports of runs: the paper's Figs. 2-5, the comparison table, report.md and report.html.

- ``runs``: the report of a set of saved runs (``open_runs``, ``write_report``);
- ``figures``: the figure set; ``stick_figure``: the robot drawn from a run's meta;
- ``palette``: the colours every view and figure shares.
"""

from .runs import open_runs, write_report

__all__ = ["open_runs", "write_report"]
