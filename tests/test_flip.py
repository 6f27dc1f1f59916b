"""ꟻLIP on the GPU against the reference implementation (flip-evaluator, NVIDIA's C++ through nanobind) on
a set of pairs made here: renders against their exact references, noise, blur, sub-pixel shifts, colour
shifts, HDR values above 1, a mostly black pair, odd sizes and several viewing distances.

Goals (issue 29): the mean within 1e-4 (absolute) of flip-evaluator's, every pixel's value within 1e-3 at
the 99.9th percentile. Measured here (lavapipe): means agree to 7e-6 (the 1×1 pair), the worst pixel
anywhere to 8e-5 (float32 rounding: GPU pow is exp2(y·log2 x), FMA contraction, a tree sum for the mean).
"""

from functools import cache

import numpy as np
import pytest

from renderer.errors import ShadeError
from renderer.measure import flip as flip_metric
from renderer.measure.flip import DEFAULT_PPD, flip

fe = pytest.importorskip("flip_evaluator")

MEAN_TOLERANCE = 1e-4
PIXEL_TOLERANCE = 1e-3  # at the 99.9th percentile of |ours − reference|


def _rng(seed: int):
    return np.random.default_rng(seed)


def _blur(img: np.ndarray) -> np.ndarray:
    k = np.array([1, 4, 6, 4, 1], np.float32) / 16
    pad = np.pad(img, ((2, 2), (2, 2), (0, 0)), mode="edge")
    rows = sum(k[i] * pad[:, i : i + img.shape[1]] for i in range(5))
    return sum(k[i] * rows[i : i + img.shape[0]] for i in range(5)).astype(np.float32)


def _smooth(seed: int, h: int, w: int) -> np.ndarray:
    """A smooth colourful image with some edges: gradients, a disc and stripes."""
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    r = np.clip(0.5 + 0.5 * np.sin(x / 7 + seed), 0, 1)
    g = np.clip(y / max(h - 1, 1), 0, 1)
    b = ((x - w / 2) ** 2 + (y - h / 2) ** 2 < (min(h, w) / 3) ** 2).astype(np.float32) * 0.8
    return np.stack([r, g, b], axis=-1).astype(np.float32)


def _shift(img: np.ndarray, dx: float) -> np.ndarray:
    """Shifted by dx pixels along x (linear interpolation, edge clamped)."""
    x = np.clip(np.arange(img.shape[1]) - dx, 0, img.shape[1] - 1)
    x0 = np.floor(x).astype(int)
    x1 = np.minimum(x0 + 1, img.shape[1] - 1)
    f = (x - x0)[None, :, None].astype(np.float32)
    return (img[:, x0] * (1 - f) + img[:, x1] * f).astype(np.float32)


@cache
def _renders():
    """The default scene's three models (display sRGB values, and linear floats) and the exact reference
    shade compare uses (Phong on 16× finer shapes)."""
    from renderer.gpu.offscreen_render import render_array
    from renderer.io.image_io import srgb_encode
    from renderer.io.scene_file import load_default_scene
    from renderer.measure.compare import refined
    from renderer.scene.materials import ShadingModel

    scene, size = load_default_scene(), (96, 48)
    ref = render_array(refined(scene), size, model=ShadingModel.PHONG)[..., :3]
    out = {}
    for model in ShadingModel:
        img = render_array(scene, size, model=model)[..., :3]
        out[model.value] = (ref, img)
    return out, srgb_encode


def _render_pair(model: str, linear: bool):
    pairs, encode = _renders()
    ref, img = pairs[model]
    if linear:
        return ref.astype(np.float32), img.astype(np.float32)
    q = lambda a: (np.round(encode(a) * 255) / 255).astype(np.float32)  # noqa: E731 — the 8-bit PNG's values
    return q(ref), q(img)


def _ldr_pairs():
    base = _smooth(1, 48, 64)
    noise = np.clip(base + _rng(2).normal(0, 0.04, base.shape), 0, 1).astype(np.float32)
    hue = base[..., [1, 2, 0]] * 0.3 + base * 0.7
    black = np.zeros((32, 40, 3), np.float32)
    black_test = black.copy()
    black_test[10:13, 20:24] = (0.8, 0.2, 0.1)
    return {
        "noise": (base, noise),
        "blur": (base, _blur(base)),
        "shift 0.5 px": (base, _shift(base, 0.5)),
        "shift 0.25 px": (base, _shift(base, 0.25)),
        "colour shift": (base, hue.astype(np.float32)),
        "brightness": (base, np.clip(base * 1.08, 0, 1).astype(np.float32)),
        "mostly black": (black, black_test),
        "identical": (base, base.copy()),
        "1x1": (np.full((1, 1, 3), 0.2, np.float32), np.full((1, 1, 3), 0.7, np.float32)),
        "1x17": (base[:1, :17], noise[:1, :17]),
        "23x1": (base[:23, :1], noise[:23, :1]),
        "4097x3": (_smooth(3, 3, 4097), np.clip(_smooth(3, 3, 4097) + 0.05, 0, 1).astype(np.float32)),
    }


def _hdr_pairs():
    base = _smooth(4, 40, 48) * np.float32(6.0)
    base[10:14, 10:14] = 40.0  # a light source, values far above 1
    test = base * np.float32(1.15)
    test[20:, :] = _blur(base)[20:, :]
    black = np.zeros((32, 32, 3), np.float32)
    black[8:12, 8:12] = _rng(5).random((4, 4, 3)) * 4  # mostly black: the median luminance is 0
    black_test = black.copy()
    black_test[9, 9] *= 1.5
    return {
        "hdr light": (base, test.astype(np.float32)),
        "hdr noise": (base, np.maximum(base + _rng(6).normal(0, 0.3, base.shape), 0).astype(np.float32)),
        "hdr mostly black": (black, black_test),
    }


def _compare(ours, reference_map, reference_mean):
    d = np.abs(ours.error.astype(np.float64) - reference_map[..., 0])
    return abs(ours.mean - reference_mean), float(np.percentile(d, 99.9)), float(d.max())


def _check(ours, ref_map, ref_mean):
    mean_d, p999, worst = _compare(ours, ref_map, ref_mean)
    assert mean_d <= MEAN_TOLERANCE, f"mean {ours.mean} vs flip-evaluator {ref_mean}"
    assert p999 <= PIXEL_TOLERANCE, f"99.9th percentile of |Δ| {p999} (worst {worst})"


@pytest.mark.parametrize("name", list(_ldr_pairs()))
def test_ldr_matches_flip_evaluator(name):
    ref, test = _ldr_pairs()[name]
    ours = flip(ref, test)
    ref_map, ref_mean, _ = fe.evaluate(ref, test, "LDR", applyMagma=False)
    _check(ours, ref_map, ref_mean)
    if name == "identical":
        assert ours.mean == 0.0 and ours.maximum == 0.0


@pytest.mark.parametrize("ppd", [8.0, 30.0, DEFAULT_PPD, 120.0])
def test_ldr_at_several_viewing_distances(ppd):
    ref, test = _ldr_pairs()["noise"]
    ours = flip(ref, test, ppd=ppd)
    ref_map, ref_mean, params = fe.evaluate(ref, test, "LDR", applyMagma=False, parameters={"ppd": ppd})
    assert params["ppd"] == pytest.approx(ppd, rel=1e-7)
    _check(ours, ref_map, ref_mean)


@pytest.mark.parametrize("model", ["flat", "gouraud", "phong"])
def test_renders_against_their_exact_reference(model):
    ref, img = _render_pair(model, linear=False)
    ours = flip(ref, img)
    ref_map, ref_mean, _ = fe.evaluate(ref, img, "LDR", applyMagma=False)
    _check(ours, ref_map, ref_mean)
    lin_ref, lin_img = _render_pair(model, linear=True)  # the float render, as --float-out writes it
    ours = flip(lin_ref, lin_img, hdr=True)
    ref_map, ref_mean, _ = fe.evaluate(lin_ref, lin_img, "HDR", applyMagma=False)
    _check(ours, ref_map, ref_mean)


@pytest.mark.parametrize("name", list(_hdr_pairs()))
def test_hdr_matches_flip_evaluator(name):
    ref, test = _hdr_pairs()[name]
    ours = flip(ref, test, hdr=True)
    ref_map, ref_mean, params = fe.evaluate(ref, test, "HDR", applyMagma=False)
    s = ours.settings
    assert (s["start_exposure"], s["stop_exposure"], s["exposures"]) == pytest.approx(
        (params["startExposure"], params["stopExposure"], params["numExposures"]), abs=1e-6
    )
    _check(ours, ref_map, ref_mean)


@pytest.mark.parametrize("tonemapper", ["reinhard", "hable"])
def test_hdr_tone_mappers_and_given_exposures(tonemapper):
    ref, test = _hdr_pairs()["hdr light"]
    given = {"startExposure": -3.0, "stopExposure": 1.5, "numExposures": 4, "tonemapper": tonemapper}
    ours = flip(
        ref, test, hdr=True, tonemapper=tonemapper, start_exposure=-3.0, stop_exposure=1.5, num_exposures=4
    )
    ref_map, ref_mean, _ = fe.evaluate(ref, test, "HDR", applyMagma=False, parameters=given)
    _check(ours, ref_map, ref_mean)


def test_magma_map_is_the_references():
    ref, test = _ldr_pairs()["colour shift"]
    ours = flip(ref, test)
    magma, _, _ = fe.evaluate(ref, test, "LDR")
    theirs = np.round(magma * 255).astype(np.uint8)
    # An error within float32 rounding of a level boundary may pick the neighbouring entry: allow 1 %.
    assert (ours.magma != theirs).any(axis=2).mean() <= 0.01
    assert ours.magma.shape == ref.shape and ours.magma.dtype == np.uint8


def test_histogram_and_maximum_are_the_error_maps():
    ref, test = _ldr_pairs()["noise"]
    ours = flip(ref, test)
    counts, _ = np.histogram(np.minimum(ours.error, 0.999999), bins=100, range=(0.0, 1.0))
    assert ours.histogram.sum() == ref.shape[0] * ref.shape[1]
    assert np.abs(ours.histogram - counts).sum() <= 2  # values on a bin edge may round either way
    assert ours.maximum == ours.error.max()
    assert ours.mean == pytest.approx(ours.error.astype(np.float64).mean(), abs=1e-7)


def test_parameters_are_the_references():
    # Radii and weights from the pixels per degree, computed in float32 as FLIP.h does.
    assert flip_metric.spatial_radius(DEFAULT_PPD) == 10 and flip_metric.feature_radius(DEFAULT_PPD) == 9
    w = flip_metric.spatial_filters(DEFAULT_PPD)
    assert w[:, 0].sum() == pytest.approx(1.0, abs=1e-6) and w[:, 1].sum() == pytest.approx(1.0, abs=1e-6)
    f = flip_metric.feature_filter(DEFAULT_PPD)
    assert f[:, 1][f[:, 1] > 0].sum() == pytest.approx(1.0, abs=1e-6)
    assert f[:, 2][f[:, 2] < 0].sum() == pytest.approx(-1.0, abs=1e-6)
    zero = np.zeros((1, 1, 3), np.float32)
    reference_ppd = fe.evaluate(zero, zero, "LDR")[2]["ppd"]
    assert reference_ppd == pytest.approx(DEFAULT_PPD, rel=1e-9)


@pytest.mark.parametrize(
    ("ref", "test", "message"),
    [
        (np.zeros((4, 5, 3)), np.zeros((5, 4, 3)), "differ in size: reference 5x4, test 4x5"),
        (np.zeros((4, 4, 3)), np.full((4, 4, 3), np.nan), r"test: 16 pixel\(s\) hold NaN or Inf"),
        (np.zeros((4, 4, 3)), np.full((4, 4, 3), np.inf), "NaN or Inf"),
        (np.zeros((4, 4, 2)), np.zeros((4, 4, 2)), r"expected an \(H, W\)"),
        (np.zeros((0, 4, 3)), np.zeros((0, 4, 3)), "expected an"),
        (np.array([["a"]]), np.array([["a"]]), "expected an array of numbers"),
    ],
)
def test_hostile_arrays_are_one_line_errors(ref, test, message):
    with pytest.raises(ShadeError, match=message):
        flip(ref, test)


def test_integer_grey_and_alpha_arrays_are_read_as_the_reference_reads_files():
    rng = _rng(7)
    rgb8 = rng.integers(0, 256, (12, 14, 3)).astype(np.uint8)
    other = np.clip(rgb8.astype(int) + 9, 0, 255).astype(np.uint8)
    as_float = flip(rgb8.astype(np.float32) / 255, other.astype(np.float32) / 255)
    with_alpha = np.concatenate([other, np.full((12, 14, 1), 7, np.uint8)], axis=2)
    assert flip(rgb8, with_alpha).mean == as_float.mean  # alpha is not compared
    grey = rng.integers(0, 65536, (12, 14)).astype(np.uint16)
    as_rgb = np.repeat((grey.astype(np.float32) / 65535)[..., None], 3, axis=2)
    assert (
        flip(grey, grey // 2).mean
        == flip(as_rgb, np.repeat(((grey // 2).astype(np.float32) / 65535)[..., None], 3, axis=2)).mean
    )


def test_bad_settings_are_refused():
    ref = np.zeros((4, 4, 3), np.float32)
    for ppd in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ShadeError, match="pixels per degree"):
            flip(ref, ref, ppd=ppd)
    with pytest.raises(ShadeError, match="unknown tone mapper"):
        flip(ref, ref, hdr=True, tonemapper="filmic")
    with pytest.raises(ShadeError, match="start exposure"):
        flip(ref, ref, hdr=True, start_exposure=2.0, stop_exposure=1.0)


def test_an_image_too_large_for_memory_is_refused_before_allocating(monkeypatch):
    monkeypatch.setenv("SHADE_MEMORY_LIMIT", str(50 * 2**20))
    big = np.broadcast_to(np.float32(0.5), (1024, 1024, 3))  # no memory of its own
    with pytest.raises(ShadeError, match=r"FLIP of a 1024x1024 pair needs about"):
        flip(big, big)


@pytest.mark.parametrize(
    "image",
    [
        _rng(8).random((37, 29, 3), dtype=np.float32) * 50,  # odd pixel count
        np.zeros((16, 16, 3), np.float32),  # all equal: every key in one bin
        _hdr_pairs()["hdr mostly black"][0],  # median 0
        np.full((1, 1, 3), 3.0, np.float32),
        np.concatenate([_rng(9).random((6, 10, 3), dtype=np.float32) - 0.5, np.ones((6, 10, 3), np.float32)]),
        _smooth(3, 3, 4097) * np.float32(1e4),
    ],
    ids=["random", "constant", "mostly black", "1x1", "negatives and ties", "4097x3"],
)
def test_exposure_statistics_are_selected_exactly_on_the_gpu(image):
    from renderer.gpu.device import get_device
    from renderer.gpu.flip import luminance_max_median

    lum = flip_metric.luminance(image).ravel()
    y_max, y_median = luminance_max_median(get_device(), image)
    assert y_max == pytest.approx(float(lum.max()), rel=1e-6, abs=1e-30)
    assert y_median == pytest.approx(
        float(np.partition(lum, lum.size // 2)[lum.size // 2]), rel=1e-6, abs=1e-30
    )


def test_the_largest_filters_the_passes_hold():
    # 7560 ppd: a spatial filter over 1021 pixels, 2 · 2045 of the 4096 weight slots; 7600 ppd needs more.
    a = _rng(11).random((5, 7, 3), dtype=np.float32)
    b = np.clip(a + 0.1, 0, 1).astype(np.float32)
    ours = flip(a, b, ppd=7560.0)
    ref_map, ref_mean, _ = fe.evaluate(a, b, "LDR", applyMagma=False, parameters={"ppd": 7560.0})
    _check(ours, ref_map, ref_mean)
    with pytest.raises(
        ShadeError, match="7600 pixels per degree needs filters over 1027 pixels: at most 1022"
    ):
        flip(a, b, ppd=7600.0)


def test_a_pair_above_the_storage_binding_limit():
    # 4097x1031 holds more pixels than the 2048x2048 that fitted one storage binding before (lavapipe:
    # 128 MiB). The test image differs from the reference only in its bottom-right corner, so every error
    # outside a crop around it is exactly 0 and inside it equals flip-evaluator's on the crop (its borders
    # are further from the difference than the filters reach: 2 + 2 pixels at 8 ppd).
    w, h, ppd = 4097, 1031, 8.0
    assert w * h > 2048 * 2048
    x, y = np.arange(w)[None, :], np.arange(h)[:, None]
    ref = np.empty((h, w, 3), np.float32)
    ref[..., 0] = 0.5 + 0.5 * np.sin(x / 7)
    ref[..., 1] = y / (h - 1)
    ref[..., 2] = 0.2 + 0.6 * ((x // 64 + y // 64) % 2)  # a checkerboard: edges
    test = ref.copy()
    test[h - 20 :, w - 30 :] = np.clip(ref[h - 20 :, w - 30 :] + _rng(10).normal(0, 0.05, (20, 30, 3)), 0, 1)
    ours = flip(ref, test, ppd=ppd, magma=False)
    crop = (slice(h - 40, h), slice(w - 60, w))
    ref_map, ref_mean, _ = fe.evaluate(
        np.ascontiguousarray(ref[crop]),
        np.ascontiguousarray(test[crop]),
        "LDR",
        applyMagma=False,
        parameters={"ppd": ppd},
    )
    assert np.percentile(np.abs(ours.error[crop] - ref_map[..., 0]), 99.9) <= PIXEL_TOLERANCE
    outside = ours.error.copy()
    outside[crop] = 0.0
    assert not outside.any()
    assert ours.mean == pytest.approx(ref_mean * ref_map.size / (w * h), abs=1e-7)
