"""The docs as a reader meets them: the site builds with no warning, and every code block on it (and in the
README) runs as written.

The convention (docs/contributing.md, "Code blocks in the docs"):

- ```python blocks run as a script in a fresh interpreter, in a temporary folder that mirrors the repo
  root (a symbolic link to each top-level entry), so ``meshes/spot.obj`` resolves and what a block writes
  lands in the temporary folder. A block passes when it exits 0.
- ```console blocks: each line starting with ``$ `` is a command (a trailing ``\\`` continues it), run by
  bash in such a folder with this environment's ``shade`` first on PATH; each must exit 0. The other lines
  are output, not compared, except a line starting with ``shade: error:``: the command before it must exit
  non-zero and print that line.
- ```toml blocks must parse.
- Any other label (``text``, none) is output or a diagram and is not run; ``sh``, ``bash``, ``shell`` and
  ``py`` are refused, so no code escapes the test by its label.
- A block that cannot run here (it opens a window, installs system packages, runs the suite itself) has
  ``<!-- docs-test: skip: REASON -->`` on the line right above its fence; each is reported as a skipped
  test with its reason (``pytest -ra`` lists them).
"""

import os
import re
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SKIP = re.compile(r"<!--\s*docs-test:\s*skip:\s*(.+?)\s*-->")
FENCE = re.compile(r"^```(\S*)\s*$")
REFUSED = {"sh", "bash", "shell", "py", "python3", "shell-session"}
RUN = {"python", "console", "toml"}


@dataclass
class Block:
    page: Path
    line: int  # 1-based line of the opening fence
    lang: str
    code: str
    skip: str | None

    @property
    def name(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks_of(page: Path) -> list[Block]:
    """The fenced blocks of a Markdown page, with the skip marker (if any) on the line above each."""
    found, lines, i = [], page.read_text(encoding="utf-8").splitlines(), 0
    while i < len(lines):
        match = FENCE.match(lines[i])
        if not match:
            i += 1
            continue
        end = next((j for j in range(i + 1, len(lines)) if lines[j].startswith("```")), None)
        assert end is not None, f"{page.name}:{i + 1}: a code fence that never closes"
        skip = SKIP.search(lines[i - 1]) if i else None
        code = "\n".join(lines[i + 1 : end]) + "\n"
        found.append(Block(page, i + 1, match.group(1), code, skip.group(1) if skip else None))
        i = end + 1
    return found


ALL = [block for page in PAGES for block in blocks_of(page)]
CHECKED = [block for block in ALL if block.lang in RUN]


def mirror_of_root(tmp_path: Path) -> Path:
    """A folder that looks like the repo root to relative paths, without letting a block write into it."""
    for entry in ROOT.iterdir():
        if entry.name not in {".git", ".venv", "site"}:
            (tmp_path / entry.name).symlink_to(entry)
    return tmp_path


def environment() -> dict:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.setdefault("MPLBACKEND", "Agg")
    return env


def commands(code: str) -> list[tuple[str, list[str]]]:
    """(command, the error lines shown after it) for each ``$ `` line of a console block."""
    result, lines, i = [], code.splitlines(), 0
    while i < len(lines):
        line = lines[i]
        i += 1
        if not line.startswith("$ "):
            if line.startswith("shade: error:"):
                assert result, f"an error line before any command: {line}"
                result[-1][1].append(line)
            continue
        command = line[2:]
        while command.endswith("\\") and i < len(lines):
            command = command[:-1] + lines[i]
            i += 1
        result.append((command, []))
    return result


def test_every_block_has_a_label_the_convention_knows():
    refused = [f"{b.name} ```{b.lang}" for b in ALL if b.lang in REFUSED]
    assert not refused, f"use ```console ($ lines) or ```python instead: {refused}"
    empty = [b.name for b in ALL if b.lang == "console" and not b.skip and not commands(b.code)]
    assert not empty, f"console blocks without a '$ ' command: {empty}"


@pytest.mark.parametrize("block", CHECKED, ids=[b.name for b in CHECKED])
def test_the_block_runs_as_written(block, tmp_path):
    if block.skip:
        pytest.skip(block.skip)
    if block.lang == "toml":
        tomllib.loads(block.code)
        return
    cwd = mirror_of_root(tmp_path)
    if block.lang == "python":
        run = subprocess.run(
            [sys.executable, "-"], input=block.code, cwd=cwd, env=environment(), capture_output=True,
            text=True, timeout=600,
        )  # fmt: skip
        assert run.returncode == 0, f"{block.name}:\n{block.code}\n{run.stderr[-3000:]}"
        return
    for command, errors in commands(block.code):
        run = subprocess.run(
            ["bash", "-c", command], cwd=cwd, env=environment(), capture_output=True, text=True, timeout=600
        )
        where = f"{block.name}: $ {command}\n{run.stderr[-3000:]}"
        assert "Traceback" not in run.stderr, where
        if errors:
            assert run.returncode != 0, where
            assert all(line in run.stderr for line in errors), where
        else:
            assert run.returncode == 0, where


def test_the_site_builds_with_no_warning(tmp_path):
    pytest.importorskip("mkdocs", reason="the docs tools are in the dev extra: pip install -e '.[dev]'")
    run = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-f", str(ROOT / "mkdocs.yml"),
         "-d", str(tmp_path / "site")],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-4000:]
    assert (tmp_path / "site" / "index.html").is_file()
    api = (tmp_path / "site" / "api" / "index.html").read_text(encoding="utf-8")
    assert "Render <code>scene</code> offscreen" in api  # the reference is made from the docstrings


def test_every_page_is_in_the_nav():
    config = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    missing = [p.name for p in PAGES if p.parent == ROOT / "docs" and f" {p.name}" not in config]
    assert not missing, f"add these pages to nav: in mkdocs.yml: {missing}"
