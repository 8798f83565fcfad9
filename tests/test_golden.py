"""The docs' tables reproduce: every case of tests/golden/cases.toml, run through the
command line (`biped-adrc` on PATH) by tests/golden/capture.py, gives the numbers stored in
tests/data/golden/<case>.json to 1e-12 relative (1e-300 absolute for zeros; None, NaN, inf,
bools and statuses exactly).

The fast cases (together about 4 minutes) run by default; the others are marked golden_full
and run on demand: `pytest -m golden_full tests/test_golden.py` (or with
BIPED_ADRC_GOLDEN_FULL=1). To capture again after a change of behaviour that is meant:
`python tests/golden/capture.py --out tests/data/golden --only NAME`.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
GOLDEN = TESTS / "data" / "golden"
RTOL, ATOL = 1e-12, 1e-300
FAST_BUDGET_S = 240.0

_spec = importlib.util.spec_from_file_location("golden_capture", TESTS / "golden" / "capture.py")
capture = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(capture)
CFG = capture.load_cases()


def executable() -> str:
    exe = shutil.which("biped-adrc") or str(Path(sys.executable).with_name("biped-adrc"))
    if not os.access(exe, os.X_OK):
        pytest.fail("no biped-adrc executable on PATH (the golden cases run the command line)")
    return exe


def full_selected(config) -> bool:
    return "golden_full" in (config.getoption("markexpr") or "") or os.environ.get("BIPED_ADRC_GOLDEN_FULL") == "1"


CASES = [pytest.param(case, id=case["name"], marks=() if case.get("fast") else (pytest.mark.golden_full,))
         for case in CFG["case"]]


@pytest.mark.parametrize("case", CASES)
def test_golden_case(case, request, tmp_path):
    name = case["name"]
    if not case.get("fast") and not full_selected(request.config):
        pytest.skip("a golden_full case: run with -m golden_full")
    stored = GOLDEN / f"{name}.json"
    if not stored.exists():
        if case.get("fast"):
            pytest.fail(f"{name}: no golden values in {stored}")
        pytest.skip(f"{name}: no golden values captured ({stored.name} absent)")
    exe = executable()
    why = capture.missing_requirement(case, exe)
    if why:
        if os.environ.get("CI") == "true":
            pytest.fail(f"{name}: {why} (CI must have it: tests/run.sh installs it)")
        pytest.skip(f"{name}: {why}")
    golden = json.loads(stored.read_text())
    try:
        got = capture.run_case(case, CFG, exe)
    except capture.CaseError as exc:
        pytest.fail(f"{name}: {exc}")
    diff = capture.differences(golden["values"], got["values"], RTOL, ATOL)
    if diff:
        shown = "\n  ".join(diff[:40]) + (f"\n  ... and {len(diff) - 40} more" if len(diff) > 40 else "")
        pytest.fail(f"golden case {name} ({'; '.join(golden['commands'])}): {len(diff)} of "
                    f"{len(golden['values'])} values differ beyond {RTOL:g} relative:\n  {shown}", pytrace=False)


def test_the_fast_cases_are_captured_and_fit_the_budget():
    fast = [c for c in CFG["case"] if c.get("fast")]
    assert fast, "no fast golden case"
    missing = [c["name"] for c in fast if not (GOLDEN / f"{c['name']}.json").exists()]
    assert not missing, f"fast golden cases without stored values: {missing}"
    total = sum(c.get("seconds", 0.0) for c in fast)
    assert total <= FAST_BUDGET_S, f"the fast golden cases take {total:.0f} s, over the {FAST_BUDGET_S:.0f}-s budget"


def test_every_stored_file_is_a_case():
    names = {c["name"] for c in CFG["case"]}
    stray = sorted(p.stem for p in GOLDEN.glob("*.json") if p.stem not in names)
    assert not stray, f"tests/data/golden has files of no case in cases.toml: {stray}"


def test_the_comparison_is_strict_where_it_must_be():
    """The rule itself: 1e-12 relative on numbers, exact on None, bools, NaN/inf and words."""
    nan, inf = {"$float": "nan"}, {"$float": "inf"}
    assert capture.same(1.0, 1.0 + 5e-13) and not capture.same(1.0, 1.0 + 5e-12)
    assert capture.same(0.0, 0.0) and not capture.same(0.0, 1e-200)
    assert not capture.same(None, 0.0) and not capture.same(False, 0) and capture.same(None, None)
    assert capture.same(nan, nan) and not capture.same(nan, inf) and not capture.same(inf, 1e308)
    assert capture.same(3, 3) and not capture.same(3, 4) and not capture.same("completed", "fell")
    assert capture.differences({"a": 1.0, "b": 2.0}, {"a": 1.0, "c": 3.0}) == [
        "b: missing (golden 2.0)", "c: new (got 3.0)"]
