"""Shared fixtures: the GPU renderer, golden-image regeneration, and a folder for failure artefacts."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MESHES = ROOT / "meshes"  # everything a test reads is inside the repository
OUTPUT = ROOT / "tests" / "output"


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
