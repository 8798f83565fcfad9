"""The commands of the README, docs/quickstart.md and docs/robustness.md run as written, and docs/cli.md is what the
command line's parsers say (one source for every option's help).

Every `biped-adrc ...` line of a ```bash block is run, in the order of its page, in one
folder per page (with the files the page writes out, such as the quick start's slow.toml);
a line whose comment says it needs the robot is left out. A `$ biped-adrc ...` line of a
plain block is run too, and what it prints on stderr must be the line that follows it.
"""

from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = {"README.md": ROOT / "README.md", "quickstart.md": ROOT / "docs" / "quickstart.md",
         "robustness.md": ROOT / "docs" / "robustness.md"}
NEEDS_ROBOT = "needs the robot"


def blocks(text: str):
    """(language, lines) of each fenced block of a markdown page."""
    for m in re.finditer(r"^```(\w*)\n(.*?)^```", text, re.S | re.M):
        yield m.group(1), m.group(2).splitlines()


def commands(text: str) -> list[tuple[str, str | None]]:
    """(shell line, the stderr it must print or None), in the page's order."""
    out = []
    for lang, lines in blocks(text):
        for i, line in enumerate(lines):
            if lang == "bash" and "biped-adrc " in line and NEEDS_ROBOT not in line:
                code = line.split("  #")[0].split(" # ")[0].strip()
                if code.startswith("pip install"):       # installed by tests/run.sh: run what follows
                    code = code.split("&&", 1)[1].strip() if "&&" in code else ""
                if code.startswith("biped-adrc "):
                    out.append((code, None))
            elif lang == "" and line.startswith("$ biped-adrc "):
                out.append((line[2:], lines[i + 1] if i + 1 < len(lines) else ""))
    return out


def toml_files(text: str) -> dict[str, str]:
    """The TOML files a page shows, by the name its first comment gives (``# slow.toml: ...``)."""
    files = {}
    for lang, lines in blocks(text):
        if lang == "toml" and lines and (m := re.match(r"#\s*([\w.-]+\.toml)\b", lines[0])):
            files[m.group(1)] = "\n".join(lines) + "\n"
    return files


@pytest.mark.parametrize("page", sorted(PAGES))
def test_every_command_of_the_page_runs_as_written(page, tmp_path):
    text = PAGES[page].read_text()
    for name, content in toml_files(text).items():
        (tmp_path / name).write_text(content)
    found = commands(text)
    assert found, f"{page} shows no biped-adrc command"
    for line, stderr in found:
        res = subprocess.run(["bash", "-c", f"set -o pipefail; {line}"], cwd=tmp_path, capture_output=True,
                             text=True, timeout=900)
        if stderr is None:
            assert res.returncode == 0, f"{page}: `{line}` exited with {res.returncode}: {res.stderr[-800:]}"
        else:
            assert res.stderr.strip() == stderr.strip(), f"{page}: `{line}` printed {res.stderr!r}"


def test_the_command_pages_are_checked_for_every_command():
    """A page's command that is left out is left out on purpose (it says it needs the robot)."""
    text = PAGES["quickstart.md"].read_text()
    run = {line for line, _ in commands(text)}
    for lang, lines in blocks(text):
        for line in lines:
            if lang == "bash" and line.startswith("biped-adrc "):
                code = line.split(" # ")[0].split("  #")[0].strip()
                assert code in run or NEEDS_ROBOT in line, code
    assert all(shlex.split(line) for line in run)


def test_docs_cli_is_the_parsers_markdown(cli):
    res = cli("--markdown-help")
    assert res.returncode == 0, res.stderr
    assert (ROOT / "docs" / "cli.md").read_text() == res.stdout, (
        "docs/cli.md is stale: regenerate it with `biped-adrc --markdown-help > docs/cli.md`")
