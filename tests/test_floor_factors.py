"""The one-factor variants of the wgpu-py floor (renderer/measure/peers/floor_factors.py) draw the floor's
picture, so their timings compare like with like: the depth variants pixel for pixel, the linear target the
same colours before the sRGB encode (within one level), the constant shader the same coverage."""

import numpy as np

from renderer.measure.peers.floor_factors import FloorVariant

SPEC = {"mesh": "icosphere", "subdivisions": 2, "model": "phong", "size": [96, 64], "readback": "display"}


def _image(side) -> np.ndarray:
    side.setup(SPEC)
    return side.frame().astype(int)


def test_each_variant_draws_the_floors_picture():
    base = _image(FloorVariant())
    covered = base[..., 3] > 0
    assert 1000 < covered.sum() < covered.size  # a sphere, not an empty or a full frame
    for depth, reversed_z in (("depth24plus", False), ("depth32float", False)):
        np.testing.assert_array_equal(_image(FloorVariant(depth=depth, reversed_z=reversed_z)), base)
    linear = _image(FloorVariant(fmt="rgba8unorm"))
    encoded = np.round(255 * np.where(
        (c := linear[..., :3] / 255) <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055
    ))  # fmt: skip
    # Re-encoding an 8-bit linear value loses the dark end's resolution: compare above level 10.
    lit = covered[..., None] & (linear[..., :3] > 10)
    assert lit.sum() > 1000 and np.abs(encoded - base[..., :3])[lit].max() <= 1
    constant = _image(FloorVariant(fragment="fs_constant"))
    np.testing.assert_array_equal(constant[..., 3] > 0, covered)
