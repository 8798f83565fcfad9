"""The architecture holds (docs/architecture.md): framework/ reads at a glance, its layers import
only downward with no cycles (import-linter's contracts in pyproject.toml), the framework never
imports a plugin or the command line, plugins never import the command line, and the commands
never import each other."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import missing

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
