"""Shared fixtures: the GPU renderer, golden-image regeneration, and a folder for failure artefacts."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MESHES = ROOT / "meshes"  # everything a test reads is inside the repository
OUTPUT = ROOT / "tests" / "output"
# A child's limit: far above any command here on a loaded machine, so that only a hang reaches it.
CHILD_TIMEOUT = 300

# The signal tests send their children SIGINT as a terminal's Ctrl-C reaches a foreground command. A
# suite started as a background job (`pytest &` in a script) has SIGINT ignored, which every child would
# inherit and keep (Python does, and so does shade: a background job ignores the terminal's Ctrl-C).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def python(*argv, cwd=None, timeout: float = CHILD_TIMEOUT, text: bool = True, env: dict | None = None):
    """This interpreter with ``argv`` in a child process importing this checkout (PYTHONPATH), its output
    captured (a ``subprocess.CompletedProcess``); ``env``: the child's environment instead of this one's.
    ``python("-c", SCRIPT)`` runs a script, ``shade`` a command."""
    return subprocess.run(
        [sys.executable, *map(str, argv)],
        cwd=cwd,
        capture_output=True,
        text=text,
        timeout=timeout,
        env=dict(os.environ if env is None else env, PYTHONPATH=str(ROOT)),
    )


def shade(*args, cwd=None, timeout: float = CHILD_TIMEOUT, text: bool = True, env: dict | None = None):
    """``shade ARGS`` (as ``python -m renderer``) in a child process, as ``python`` runs it."""
    return python("-m", "renderer", *args, cwd=cwd, timeout=timeout, text=text, env=env)


def pytest_addoption(parser):
    parser.addoption(
        "--regenerate-goldens", action="store_true", help="rewrite tests/goldens/*.png from this machine"
    )


@pytest.fixture(scope="session")
def regenerate(request) -> bool:
    return request.config.getoption("--regenerate-goldens")


@pytest.fixture(scope="session")
def output_dir() -> Path:
    OUTPUT.mkdir(parents=True, exist_ok=True)
    return OUTPUT
