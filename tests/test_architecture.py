"""The architecture holds (docs/architecture.md): framework/ reads at a glance, its layers import
only downward with no cycles (import-linter's contracts in pyproject.toml), the framework never
imports a plugin or the command line, plugins never import the command line, and the commands
never import each other."""

from __future__ import annotations

import ast
import importlib
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import missing

import biped_adrc

ROOT = Path(__file__).resolve().parents[1]


def imports_of(path: Path, package: str) -> list[tuple[int, str]]:
    """(line, absolute module) of every biped_adrc import in ``path``, a module of ``package``
    (for an __init__.py, its own package), at any depth: an import inside a function counts
    too. ``from X import a`` gives X and X.a (a may be a module)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            parts = package.split(".")
            base = parts[: len(parts) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            out += [(node.lineno, module)] + [(node.lineno, f"{module}.{a.name}") for a in node.names]
    return [(line, m) for line, m in out if m.startswith("biped_adrc")]


def modules(folder: str, package: str):
    """(path, the package its imports are relative to) of every module under ``folder``."""
    for path in sorted((ROOT / folder).rglob("*.py")):
        parts = list(path.relative_to(ROOT / folder).parts[:-1])
        yield path, ".".join([package, *parts])


def test_the_framework_reads_at_a_glance():
    entries = sorted(p.name for p in (ROOT / "framework").iterdir() if p.name != "__pycache__")
    assert len(entries) <= 12, entries


def test_the_layers_import_only_downward_and_without_cycles():
    linter = shutil.which("lint-imports", path=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    if linter is None:
        missing("import-linter (lint-imports)")
    res = subprocess.run([linter, "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-1000:]
    assert "BROKEN" not in res.stdout and res.stdout.count("KEPT") >= 2, res.stdout[-3000:]


def test_the_framework_never_imports_a_plugin_or_the_command_line():
    bad = [(str(p.relative_to(ROOT)), line, m) for p, pkg in modules("framework", "biped_adrc")
           for line, m in imports_of(p, pkg) if m.startswith(("biped_adrc.plugins", "biped_adrc.apps"))]
    assert not bad, bad


def test_plugins_never_import_the_command_line():
    bad = [(str(p.relative_to(ROOT)), line, m) for p, pkg in modules("plugins", "biped_adrc.plugins")
           for line, m in imports_of(p, pkg) if m.startswith("biped_adrc.apps")]
    assert not bad, bad


def test_commands_never_import_each_other():
    """apps/common.py is their shared argument parsing and printing; cli.py lists the commands."""
    bad = []
    for p, pkg in modules("apps", "biped_adrc.apps"):
        if p.name in ("cli.py", "__init__.py"):
            continue
        for line, m in imports_of(p, pkg):
            if m.startswith("biped_adrc.apps") and m not in ("biped_adrc.apps", "biped_adrc.apps.common") \
                    and not m.startswith("biped_adrc.apps.common."):
                bad.append((p.name, line, m))
    assert not bad, bad


def test_the_import_checker_sees_what_it_must_refuse(tmp_path):
    """The AST reader above resolves relative imports, and sees imports inside functions."""
    f = tmp_path / "m.py"
    f.write_text("def f():\n    from ..plugins.observers import gpi\nfrom . import common\n")
    got = {m for _, m in imports_of(f, "biped_adrc.apps")}
    assert {"biped_adrc.plugins.observers.gpi", "biped_adrc.apps.common"} <= got


BEYOND = "# beyond the API:"


def test_built_in_plugins_import_the_api_or_say_why_not():
    """A built-in plugin imports biped_adrc.api like a third-party one (and its own package's
    modules); any other biped_adrc import carries, on its line, a comment saying what it needs
    beyond the API."""
    bad = []
    for path, pkg in modules("plugins", "biped_adrc.plugins"):
        lines = path.read_text().splitlines()
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, (ast.Import, ast.ImportFrom)) or getattr(node, "level", 0):
                continue
            names = [node.module] if isinstance(node, ast.ImportFrom) else [a.name for a in node.names]
            inner = [m for m in names if m and m.startswith("biped_adrc")
                     and m != "biped_adrc.api" and not m.startswith("biped_adrc.plugins")]
            text = "\n".join(lines[node.lineno - 1:node.end_lineno])
            if inner and BEYOND not in text:
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {inner[0]} without '{BEYOND} <why>'")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("old", sorted(biped_adrc.MOVED))
def test_an_old_import_path_is_the_module_at_its_new_place_until_its_removal(old):
    """What lived at the framework's top level before 0.2 still imports, as the very module at
    its new place (one module object, so no class or state is duplicated), with a
    DeprecationWarning that says where it went and when the old name goes."""
    new = importlib.import_module(f"biped_adrc.{biped_adrc.MOVED[old]}")
    sys.modules.pop(f"biped_adrc.{old}", None)
    with pytest.warns(DeprecationWarning, match=rf"moved to biped_adrc\.{re.escape(biped_adrc.MOVED[old])} .* goes in "
                                                rf"{re.escape(biped_adrc.REMOVED_IN)}"):
        got = importlib.import_module(f"biped_adrc.{old}")
    assert got is new


@pytest.mark.filterwarnings("ignore:biped_adrc.:DeprecationWarning")
def test_the_imports_the_docs_name_work():
    """The old paths docs and user code name, a submodule of a moved package included (their
    warnings are checked by test_an_old_import_path_is_the_module_at_its_new_place_until_its_removal)."""
    from biped_adrc.contact.compliant import CompliantContact
    from biped_adrc.logs import open_log
    from biped_adrc.model.contact.compliant import CompliantContact as moved
    from biped_adrc.plant import paper_initial_state
    from biped_adrc.report import open_runs, write_report
    from biped_adrc.scenario import Scenario, build

    assert CompliantContact is moved and callable(open_log) and callable(paper_initial_state)
    assert callable(open_runs) and callable(write_report) and callable(build) and Scenario.load
