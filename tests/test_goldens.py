"""Image regression against lossless PNG goldens made on lavapipe (``--regenerate-goldens`` rewrites them).

A failing comparison writes the rendered image and an amplified difference image to tests/output/.
The float64 oracle (test_exactness) says the images are right; the goldens say they did not change.
"""

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from renderer.gpu.offscreen_render import render_array
from renderer.io.image_io import to_8bit
from renderer.io.scene_file import load_default_scene, load_scene_file, scene_for_mesh
from renderer.scene.materials import ShadingModel

HERE = Path(__file__).parent
GOLDENS = HERE / "goldens"
# At most one 8-bit sRGB level anywhere, nothing excused (as pygfx and wgpu-py hold their screenshots).
# Measured on lavapipe (Mesa 22.3.6, LLVM 15, the CI machine's): every golden matches with a max
# difference of 0. The one level allows another LLVM's float rounding to move a value across a level
# boundary; a rasterizer that assigns an edge pixel differently, or a drifting highlight, fails.
MAX_LEVEL_DIFF = 1

SCENES = {
    "default": (lambda: load_default_scene(), (192, 96)),
    "torus_cube": (lambda: load_scene_file(HERE / "scenes" / "torus_cube.toml"), (128, 128)),
    "spot": (lambda: scene_for_mesh(HERE.parent / "meshes" / "spot.obj"), (128, 96)),
    "featuretype_crease30": (
        lambda: scene_for_mesh(HERE.parent / "meshes" / "featuretype.STL", "area", 30.0),
        (128, 96),
    ),
    "truck": (lambda: scene_for_mesh(HERE.parent / "meshes" / "CesiumMilkTruck.glb"), (128, 96)),
}


@pytest.mark.parametrize("model", list(ShadingModel))
@pytest.mark.parametrize("scene_name", list(SCENES))
def test_golden(scene_name, model, regenerate, output_dir):
    make, size = SCENES[scene_name]
    image = to_8bit(render_array(make(), size, model=model))
    path = GOLDENS / f"{scene_name}_{model.value}.png"
    if regenerate or not path.exists():
        if not regenerate:
            pytest.fail(f"missing golden {path.name}; run pytest --regenerate-goldens")
        Image.fromarray(image).save(path)
        pytest.skip(f"regenerated {path.name}")
    golden = np.asarray(Image.open(path).convert("RGB"))
    assert golden.shape == image.shape
    diff = np.abs(golden.astype(int) - image.astype(int)).max(axis=2)
    bad = diff > MAX_LEVEL_DIFF
    if bad.any():
        Image.fromarray(image).save(output_dir / f"{path.stem}_actual.png")
        Image.fromarray(np.clip(diff * 16, 0, 255).astype(np.uint8)).save(
            output_dir / f"{path.stem}_diff.png"
        )
        pytest.fail(
            f"{path.name}: {bad.sum()} pixels differ by more than {MAX_LEVEL_DIFF} levels "
            f"(max {diff.max()}); see tests/output/{path.stem}_diff.png"
        )


def test_models_differ_from_each_other():
    """The goldens would be worthless if the three models rendered the same picture."""
    make, size = SCENES["torus_cube"]
    images = {m: render_array(make(), size, model=m) for m in ShadingModel}
    for a in ShadingModel:
        for b in ShadingModel:
            if a != b:
                assert np.abs(images[a] - images[b])[..., :3].max() > 0.05
