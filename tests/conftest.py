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
