"""Image regression against lossless PNG goldens made on lavapipe (``--regenerate-goldens`` rewrites them).

A failing comparison writes the rendered image, an amplified difference image and the FLIP map to
tests/output/ (renderer.testing, the helper shade offers its users, does the comparing).
The float64 oracle (test_exactness) says the images are right; the goldens say they did not change.
"""

from pathlib import Path

import numpy as np
import pytest

from renderer.gpu.offscreen_render import render_array
from renderer.io.image_io import to_8bit
from renderer.io.scene_file import load_default_scene, load_scene_file, scene_for_mesh
from renderer.scene.materials import ShadingModel
from renderer.testing import assert_image_matches

HERE = Path(__file__).parent
GOLDENS = HERE / "goldens"
# At most one 8-bit sRGB level anywhere, nothing excused (as pygfx and wgpu-py hold their screenshots).
# Measured on lavapipe (Mesa 22.3.6, LLVM 15, the CI machine's): every golden matches with a max
# difference of 0. The one level allows another LLVM's float rounding to move a value across a level
# boundary; a rasterizer that assigns an edge pixel differently, or a drifting highlight, fails.
MAX_LEVEL_DIFF = 1
# Mean FLIP at 67 ppd, measured on these goldens: ±1 level of noise on every pixel 0.015, +1 level on every
# pixel 0.026-0.034 (the dark backgrounds), the image shifted by one pixel 0.038-0.064. Both gates hold:
# the level gate catches any drift; 0.01 would pass a few pixels off by a level, never a visible change.
MAX_MEAN_FLIP = 0.01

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
    if not regenerate and not path.exists():
        pytest.fail(f"missing golden {path.name}; run pytest --regenerate-goldens")
    # Two gates, through the helper users get (renderer.testing): the 8-bit level gate above, and mean
    # FLIP (what a viewer at 67 ppd would see) at most MAX_MEAN_FLIP. Failures write <name>_actual.png,
    # _diff.png (16x amplified) and _flip.png (the FLIP map in magma) to tests/output/.
    assert_image_matches(
        image,
        path,
        max_mean_flip=MAX_MEAN_FLIP,
        max_level_diff=MAX_LEVEL_DIFF,
        regenerate=regenerate,
        output_dir=output_dir,
    )
    if regenerate:
        pytest.skip(f"regenerated {path.name}")


def test_models_differ_from_each_other():
    """The goldens would be worthless if the three models rendered the same picture."""
    make, size = SCENES["torus_cube"]
    images = {m: render_array(make(), size, model=m) for m in ShadingModel}
    for a in ShadingModel:
        for b in ShadingModel:
            if a != b:
                assert np.abs(images[a] - images[b])[..., :3].max() > 0.05
