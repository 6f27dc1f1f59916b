"""The package as a stranger gets it: self-contained, one version, strings wherever enums work."""

import subprocess
from importlib.metadata import metadata, version

import numpy as np
import pytest
from conftest import ROOT, shade

import renderer
from renderer.gpu.offscreen_render import render_array
from renderer.io.scene_file import load_default_scene
from renderer.scene.materials import Interpolation, ShadingModel

TEXT_SUFFIXES = {".py", ".md", ".toml", ".sh", ".txt", ".wgsl", ".cfg", ".yml", ".yaml", ".json", ""}


def _tracked_text_files():
    names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    for name in names.splitlines():
        path = ROOT / name
        if path.suffix in TEXT_SUFFIXES and path.is_file() and path.stat().st_size < 1_000_000:
            yield name, path


def test_nothing_refers_to_a_folder_beside_the_clone():
    # A user's clone has no sibling folders: the tests, docs and code must carry everything they use.
    needle = "../" + "shared"  # spelled apart so this file does not match itself
    hits = [name for name, path in _tracked_text_files() if needle in path.read_text(errors="replace")]
    assert not hits, f"files referring to {needle}: {hits}"


def test_one_version_everywhere():
    assert version("shade-wgpu") == renderer.__version__
    out = shade("--version")
    assert out.returncode == 0
    assert out.stdout.startswith(f"shade {renderer.__version__} (wgpu-py {version('wgpu')}")


def test_distribution_metadata_names_licence_and_classifiers():
    meta = metadata("shade-wgpu")
    assert meta["License-Expression"] == "MIT"
    assert any(c.startswith("Topic :: Multimedia :: Graphics") for c in meta.get_all("Classifier"))
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")


@pytest.mark.parametrize("model", list(ShadingModel))
def test_strings_work_wherever_the_enums_do(model):
    scene = load_default_scene()
    by_enum = render_array(scene, (48, 32), model=model, interpolation=Interpolation.LINEAR)
    by_string = render_array(scene, (48, 32), model=model.value, interpolation="linear")
    np.testing.assert_array_equal(by_enum, by_string)
    for node in scene.walk():
        node.model = model.value  # a string on the node itself, too
    np.testing.assert_array_equal(render_array(scene, (48, 32)), render_array(scene, (48, 32), model=model))


def test_an_unknown_model_string_names_it():
    with pytest.raises(ValueError, match="'lambert'"):
        render_array(load_default_scene(), (8, 8), model="lambert")
