"""The `biped-adrc` command."""

from __future__ import annotations

import os

# The loop's matrices are 7 x 7: BLAS worker threads cannot speed them up, but they spin
# on the second core and add latency and jitter to every tick. Set before numpy loads.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import warnings  # noqa: E402

from biped_adrc import __version__  # noqa: E402
from biped_adrc.errors import UserError  # noqa: E402

from . import bench, compare, emulate, hil, plugins_cmd, report, simulate, tune, view

EXIT_STATUSES = """exit statuses:
  0  success
  1  internal error (a bug: please report it with the traceback)
  2  bad input (scenario, URDF, gains, arguments) or a design that fails; one line on stderr
  130 interrupted"""


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="biped-adrc", formatter_class=argparse.RawDescriptionHelpFormatter,
                                description="Output-feedback active disturbance rejection control of biped robots "
                                            "(GPI extended state observer + ADRC, Martinez-Fonseca et al. 2016) on "
                                            "Pinocchio. Every command runs the built-in paper scenario when no "
                                            "scenario file is given.",
                                epilog=EXIT_STATUSES)
    p.add_argument("--version", action="version", version=f"biped-adrc {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for mod in (simulate, compare, hil, emulate, view, report, tune, plugins_cmd, bench):
        mod.add_parser(sub)
    return p


def _format_warning(message, category, filename, lineno, line=None) -> str:
    """A warning is one line for the user (e.g. a CAN bus overloaded), not a source location."""
    return f"biped-adrc: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    warnings.formatwarning = _format_warning
    p = parser()
    args = p.parse_args(argv)
    if not getattr(args, "func", None):
        p.print_help()
        return 2
    if getattr(args, "json", None) == "-":
        args.quiet = True                  # stdout carries the JSON alone
    try:
        return args.func(args)
    except UserError as exc:
        print(f"biped-adrc: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("biped-adrc: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:                # e.g. `biped-adrc plugins | head`
        sys.stderr.close()                 # nothing more can be said on a closed pipe
        return 0


if __name__ == "__main__":
    sys.exit(main())
