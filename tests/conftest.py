import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def cli(tmp_path):
    """Run the installed console script; returns CompletedProcess (text)."""
    exe = shutil.which("biped-adrc")
    base = [exe] if exe else [sys.executable, "-m", "biped_adrc.apps.cli"]

    def run(*args, cwd=None, timeout=600):
        return subprocess.run([*base, *map(str, args)], capture_output=True, text=True,
                              cwd=cwd or tmp_path, timeout=timeout, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    return run


# A headless chromium for the meshcat pages (tests/test_view*.py): Debian's, through playwright.
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--disable-quic"]


def missing(what: str):
    """Fail under CI (tests/run.sh installs everything), skip elsewhere."""
    if os.environ.get("CI") == "true":
        pytest.fail(f"{what} is missing (CI must have it: tests/run.sh installs it)")
    pytest.skip(f"{what} is missing")


@pytest.fixture(scope="module")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing("the playwright package")
    exe = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
    if exe is None:
        missing("Debian's chromium")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        yield b
        b.close()
