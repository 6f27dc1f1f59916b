"""Textures under the three models, against float64 references.

A textured plane faces the camera head-on and exactly fills the image, so the texture coordinate at
each pixel centre is known in closed form: ((x + 0.5) / W, (y + 0.5) / H). Under a head-on directional
light with ks = 0 and no ambient, every model shows kd·T·Is, where T is the float64 bilinear lookup of the
linear (sRGB-decoded) texture (renderer/oracle/texture_reference.py): magnification reads level 0,
minification the CPU-built mip chain.
"""

import numpy as np
import pytest

from renderer.gpu.offscreen_render import render_array
from renderer.oracle import reference
from renderer.oracle.texture_reference import bilinear
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Interpolation, Material, ShadingModel
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene
from renderer.scene.textures import Texture, decode_8bit, encode_8bit

SIZE = (64, 64)
DISTANCE = 2.0
FOV = float(np.degrees(2.0 * np.arctan(1.0 / DISTANCE)))  # the unit plane exactly fills the view
KD = (0.8, 0.6, 0.45)
IS = (0.9, 1.0, 0.7)
# Measured on lavapipe (Mesa 22.3): max |GPU − float64| 8.1e-4 for bilinear magnification, 7.6e-4 at mip
# level 2. It comes from the GPU's sRGB decode, an approximation within 1.2e-3 of the IEC formula
# (test_srgb_decode_on_the_gpu), not from filtering.
MAG_TOL = 2e-3


def _plane_scene(texture: Texture, material: Material | None = None, lights=None, segments: int = 1) -> Scene:
    scene = Scene(
        camera=Camera(eye=(0.0, 0.0, DISTANCE), target=(0.0, 0.0, 0.0), fov_y=FOV, near=0.5, far=10.0),
        lights=lights or [DirectionalLight(direction=(0.0, 0.0, -1.0), color=IS)],
        ambient=(0.0, 0.0, 0.0),
    )
    material = material or Material(ambient=(0.0,) * 3, diffuse=KD, specular=(0.0,) * 3)
    material.texture = texture
    # Rotated 90° about X the plane (x, 0, z) lies at (x, −z, 0) facing +Z: t = (z + 1)/2 grows downwards.
    plane = build_shape("plane", {"segments": segments}, "analytic")
    scene.add(Node("plane", plane, rotate=(90.0, 0.0, 0.0), material=material))
    return scene


def _pixel_uvs(size=SIZE) -> np.ndarray:
    w, h = size
    x, y = np.meshgrid((np.arange(w) + 0.5) / w, (np.arange(h) + 0.5) / h)
    return np.stack([x, y], axis=-1)


def _random_texture(w: int, h: int, wrap=("repeat", "repeat"), seed: int = 1) -> Texture:
    rng = np.random.default_rng(seed)
    texels = rng.integers(0, 256, size=(h, w, 4), dtype=np.uint8)
    texels[..., 3] = 255
    return Texture(texels, f"random {w}x{h}", wrap)


@pytest.mark.parametrize("model", list(ShadingModel))
@pytest.mark.parametrize("wrap", ["repeat", "clamp-to-edge"])
def test_magnified_texture_is_kd_t_is(model, wrap):
    """5×3 texels over 64×64 pixels: every pixel is kd·Is times the bilinear lookup at its centre."""
    texture = _random_texture(5, 3, (wrap, wrap))
    image = render_array(_plane_scene(texture), SIZE, model=model)
    expected = (
        np.asarray(KD) * np.asarray(IS) * bilinear(texture.linear[0], _pixel_uvs(), texture.wrap)[..., :3]
    )
    err = np.abs(image[..., :3] - expected)
    assert (image[..., 3] == 1.0).all()
    assert err.max() < MAG_TOL, f"max error {err.max():.2e}"
    # Not trivially true: the wrong wrap mode, a flipped t or nearest filtering are all far off.
    other = "clamp-to-edge" if wrap == "repeat" else "repeat"
    wrong_wrap = (
        np.asarray(KD) * np.asarray(IS) * bilinear(texture.linear[0], _pixel_uvs(), (other, other))[..., :3]
    )
    assert np.abs(image[..., :3] - wrong_wrap).max() > 0.05
    flipped = expected[::-1]
    assert np.abs(image[..., :3] - flipped).max() > 0.05


def test_srgb_decode_on_the_gpu():
    """All 256 sRGB levels, one texel per pixel at its centre (no blending): the GPU decodes each within
    1.5e-3 of the IEC 61966-2-1 formula (lavapipe approximates it: 1.2e-3 at worst), and 0 and 255 exactly."""
    v = np.arange(256, dtype=np.uint8).reshape(16, 16)
    texels = np.stack([v, v, v, np.full_like(v, 255)], axis=-1)
    material = Material(ambient=(0.0,) * 3, diffuse=(1.0,) * 3, specular=(0.0,) * 3)
    scene = _plane_scene(Texture(texels, "ramp"), material, [DirectionalLight(direction=(0.0, 0.0, -1.0))])
    image = render_array(scene, (16, 16), model=ShadingModel.PHONG)[..., 0]
    err = np.abs(image - decode_8bit(texels)[..., 0])
    assert err.max() < 1.5e-3, f"max {err.max():.2e}"
    assert image[0, 0] == 0.0 and image[-1, -1] == 1.0


def test_minified_texture_reads_the_mip_level():
    """256×256 texels on 64×64 pixels: level 2 (64×64) has a texel centre at every pixel centre, so each
    pixel is exactly kd·Is times that level's texel; and the level is the linear box filter of level 0."""
    texture = _random_texture(256, 256)
    image = render_array(_plane_scene(texture), SIZE, model=ShadingModel.PHONG)
    level2 = texture.linear[2][..., :3]
    assert level2.shape[:2] == SIZE[::-1]
    expected = np.asarray(KD) * np.asarray(IS) * level2
    err = np.abs(image[..., :3] - expected)
    assert err.max() < MAG_TOL, f"max error {err.max():.2e}"
    # Independent of the chain's code: the mean of each 4×4 block of linear level 0, to the 8-bit sRGB
    # rounding of the stored level: half a level of sRGB, at most 0.5/255 · 2.4/1.055 = 4.5e-3 in linear.
    box = decode_8bit(texture.texels)[..., :3].reshape(64, 4, 64, 4, 3).mean(axis=(1, 3))
    assert np.abs(level2 - box).max() < 4.5e-3
    # Level 0 read at these pixel centres would be a different image.
    level0 = np.asarray(KD) * np.asarray(IS) * bilinear(texture.linear[0], _pixel_uvs())[..., :3]
    assert np.abs(image[..., :3] - level0).max() > 0.1


def test_minified_checkerboard_does_not_alias():
    """A one-texel checkerboard minified 3.75× (trilinear between levels 1 and 2, both uniform) is the
    linear mean of its two colours everywhere: no moiré, and not the darker mean of the sRGB values."""
    a, b = 30, 220
    checker = np.where((np.add.outer(np.arange(240), np.arange(240)) % 2)[..., None] == 0, a, b)
    texels = np.concatenate([np.repeat(checker, 3, axis=2), np.full((240, 240, 1), 255)], axis=2)
    texture = Texture(texels.astype(np.uint8), "checker 240")
    material = Material(ambient=(0.0,) * 3, diffuse=(1.0,) * 3, specular=(0.0,) * 3)
    scene = _plane_scene(texture, material, [DirectionalLight(direction=(0.0, 0.0, -1.0))])
    image = render_array(scene, SIZE, model=ShadingModel.PHONG)[..., :3]
    mean = decode_8bit(np.array([a, b, b, 255], dtype=np.uint8)[None, :])[0, :2].mean()
    assert np.abs(image - mean).max() < 3e-3
    srgb_mean = decode_8bit(np.array([(a + b) // 2] * 4, dtype=np.uint8)[None, :])[0, 0]
    assert abs(srgb_mean - mean) > 0.1  # the test tells linear from sRGB filtering
    # Without the chain (level 0 only, bilinear) the same pixels swing between the two colours.
    without = bilinear(decode_8bit(texture.texels), _pixel_uvs())[..., 0]
    assert without.max() - without.min() > 0.3


def test_mip_chain_is_built_in_linear_space_and_odd_sizes_keep_their_area():
    texels = np.zeros((3, 5, 4), dtype=np.uint8)
    texels[..., 3] = 255
    texels[:, 0, :3] = 255  # the first column white: 1/5 of the area
    mips = Texture(texels, "odd").mips
    assert [m.shape[:2] for m in mips] == [(3, 5), (1, 2), (1, 1)]
    # 5 → 2 with weights (2, 2, 1)/5 and (0, 2, 1)... : level 1's first texel covers 2.5 source columns.
    linear_top = decode_8bit(mips[-1])[0, 0, 0]
    assert abs(linear_top - 0.2) < 2e-3  # the area mean in linear light, not sRGB's 0.2 → 0.48 linear
    assert encode_8bit(np.array([[0.2, 0.2, 0.2, 1.0]]))[0, 0] == mips[-1][0, 0, 0]


def _plane_world(size=SIZE) -> np.ndarray:
    uv = _pixel_uvs(size)
    return np.stack([2.0 * uv[..., 0] - 1.0, 1.0 - 2.0 * uv[..., 1], np.zeros(uv.shape[:2])], axis=-1)


@pytest.mark.parametrize("model", [ShadingModel.PHONG, ShadingModel.GOURAUD, ShadingModel.FLAT])
def test_texture_multiplies_ambient_and_diffuse_only(model):
    """A point light with a highlight, ambient, emissive and a texture: colour = T·modulated + added,
    with the two parts from the float64 oracle where each model evaluates them (Phong per pixel centre,
    Gouraud at the vertices interpolated, flat at each triangle's centroid)."""
    texture = _random_texture(4, 4, seed=3)
    material = Material(emissive=(0.02, 0.01, 0.0), ambient=(0.5, 0.6, 0.7), diffuse=KD,
                        specular=(0.6, 0.6, 0.6), shininess=20.0)  # fmt: skip
    light = PointLight(position=(0.3, 0.2, 1.2), color=(1.0, 0.95, 0.9), attenuation=(1.0, 0.1, 0.0))
    scene = _plane_scene(texture, material, [light], segments=2)
    scene.ambient = (0.1, 0.1, 0.1)
    image = render_array(scene, SIZE, model=model)[..., :3]
    eye = scene.camera.eye
    p = _plane_world()
    normal = np.broadcast_to([0.0, 0.0, 1.0], p.shape)
    t = bilinear(texture.linear[0], _pixel_uvs())[..., :3]
    args = (eye, material, scene.lights, scene.ambient)
    if model is ShadingModel.PHONG:
        modulated, added = reference.shade_parts(p, normal, *args)
        mask = np.ones(p.shape[:2], dtype=bool)
    else:
        # The 2×2-segment plane: vertices on a grid of spacing 1, each cell split along its v00–v11
        # diagonal; locate each pixel centre's triangle and its barycentrics in the (x, y) plane.
        cell = np.floor(p[..., :2] + 1.0).clip(0, 1)
        f = (p[..., :2] + 1.0) - cell  # position within the cell, [0, 1)²
        # In the plane's own (x, z) with z = −y: v00 at (x0, z0), v10 at (x0, z0 + 1), v11 at (x0+1, z0+1).
        fx, fz = f[..., 0], 1.0 - f[..., 1]
        x0, z0 = cell[..., 0] - 1.0, (1.0 - cell[..., 1]) - 1.0
        lower = fz >= fx  # triangle (v00, v10, v11)
        corners_a = [(0, 0), (0, 1), (1, 1)]
        corners_b = [(0, 0), (1, 1), (1, 0)]
        w_a = np.stack([1 - fz, fz - fx, fx], axis=-1)
        w_b = np.stack([1 - fx, fz, fx - fz], axis=-1)
        mask = np.abs(fz - fx) > 2.0 / SIZE[0]  # off the diagonals
        mask &= (np.abs(f - 0.5) < 0.5 - 2.0 / SIZE[0]).all(axis=-1)  # off the cell edges

        def world(dx, dz):
            return np.stack([x0 + dx, -(z0 + dz), np.zeros_like(x0)], axis=-1)

        modulated = np.zeros_like(p)
        added = np.zeros_like(p)
        for corners, weights, sel in ((corners_a, w_a, lower), (corners_b, w_b, ~lower)):
            points = [world(dx, dz) for dx, dz in corners]
            if model is ShadingModel.GOURAUD:
                parts = [reference.shade_parts(q, normal, *args) for q in points]
                m = sum(weights[..., k, None] * parts[k][0] for k in range(3))
                a = sum(weights[..., k, None] * parts[k][1] for k in range(3))
            else:
                m, a = reference.shade_parts(sum(points) / 3.0, normal, *args)
            modulated[sel], added[sel] = m[sel], a[sel]
    expected = t * modulated + added
    err = np.abs(image - expected)[mask]
    assert err.max() < MAG_TOL, f"{model}: max error {err.max():.2e}"
    # The textured-everything alternative T·(modulated + added) is measurably different here.
    assert np.abs(image - t * (modulated + added))[mask].max() > 0.05


def test_gouraud_linear_interpolation_textured():
    """--interpolation linear has a textured variant; on a head-on plane (w constant) it equals
    perspective-correct interpolation."""
    texture = _random_texture(4, 4, seed=5)
    scene = _plane_scene(texture)
    a = render_array(scene, SIZE, model=ShadingModel.GOURAUD, interpolation=Interpolation.LINEAR)
    b = render_array(scene, SIZE, model=ShadingModel.GOURAUD)
    assert np.abs(a - b).max() < 1e-5
    assert a[..., :3].std() > 0.05


def test_untextured_scenes_keep_the_untextured_pipelines():
    """A texture is one more thing a scene may not need: untextured nodes draw through the two-group
    pipelines with the untextured vertex layout, and no texture is uploaded for them."""
    from renderer.gpu.offscreen import Offscreen
    from renderer.gpu.offscreen_render import get_renderer
    from renderer.io.scene_file import load_default_scene

    renderer = get_renderer()
    target = Offscreen(renderer.device, (32, 16))
    stats = renderer.render(load_default_scene(), target.target)
    assert stats.draws == 4 and stats.textured_draws == 0
    assert not any(key.variant.textured for key in stats.pipeline_keys)
    textured = renderer.render(_plane_scene(_random_texture(4, 4)), target.target)
    assert textured.textured_draws == 1 and all(key.variant.textured for key in textured.pipeline_keys)
    target.destroy()


@pytest.mark.parametrize("shape", [(64, 48), (45, 33), (1, 7)])
def test_fast_mip_chain_matches_the_float64_box_filter(shape):
    """The chain's float32 table path equals a plain float64 box filter (decode, average, encode) to one
    8-bit code, and to the code almost everywhere (float32 sums differ from float64 only at thresholds)."""
    from renderer.scene.textures import _halve

    texels = np.random.default_rng(7).integers(0, 256, (*shape, 4), dtype=np.uint8)
    fast = Texture(texels, "random").mips
    linear, reference = decode_8bit(texels), [texels]
    while linear.shape[0] > 1 or linear.shape[1] > 1:
        linear = _halve(_halve(linear, 0), 1)
        reference.append(encode_8bit(linear))
    assert [m.shape for m in fast] == [m.shape for m in reference]
    diffs = [np.abs(a.astype(int) - b.astype(int)) for a, b in zip(fast, reference, strict=True)]
    assert max(d.max() for d in diffs) <= 1
    assert np.mean(np.concatenate([d.ravel() for d in diffs]) > 0) < 0.01


def test_fractional_mip_level_blends_the_two_levels_around_it():
    """192×192 random texels on 64×64 pixels: the level of detail is log2(3) = 1.585, between levels 1
    (96²) and 2 (48²), which differ at every pixel. Trilinear filtering blends their bilinear lookups
    0.415 : 0.585 (the float64 reference); nearest-mip filtering would show one level alone, 0.09–0.12
    away. Measured on lavapipe: 4.6e-3 from the reference, its blend weight fitted at 0.564 (its log2
    is approximate), plus its approximate sRGB decode (test_srgb_decode_on_the_gpu)."""
    texture = _random_texture(192, 192, seed=3)
    image = render_array(_plane_scene(texture), SIZE, model=ShadingModel.PHONG)[..., :3]
    k = np.asarray(KD) * np.asarray(IS)
    lod = np.log2(192 / SIZE[0])
    level1, level2 = (bilinear(texture.linear[i], _pixel_uvs())[..., :3] for i in (1, 2))
    trilinear = k * ((2.0 - lod) * level1 + (lod - 1.0) * level2)
    assert np.abs(image - trilinear).max() < 1e-2
    for one_level in (level1, level2):  # what a nearest-mip sampler would show
        assert np.abs(image - k * one_level).max() > 0.05
    # The blend weight of level 2 fitted to the image lies strictly between the levels (nearest-mip: 0 or 1).
    weight = np.sum((image / k - level1) * (level2 - level1)) / np.sum((level2 - level1) ** 2)
    assert 0.45 < weight < 0.7, weight
