"""The one error convention (renderer/measure/metrics.py) on synthetic images with known answers, and
every report that quotes an RMSE computing it through that module."""

import math

import numpy as np
import pytest

from renderer.measure import accuracy, compare, metrics


def _image(h=8, w=8, value=0.25):
    im = np.zeros((h, w, 4), dtype=np.float32)
    im[..., :3], im[..., 3] = value, 1.0
    return im


def test_rmse_over_the_pixels_both_cover():
    ref, img = _image(), _image()
    img[2, 3, 1] = 0.75  # one channel of one pixel off by 0.5
    img[0, 0] = (9.0, 9.0, 9.0, 0.0)  # not covered by the image: not compared
    assert metrics.rmse(img, ref) == pytest.approx(math.sqrt(0.25 / (63 * 3)))
    assert metrics.max_error(img, ref) == 0.5
    assert metrics.error_stats(img, ref)["pixels"] == 63


def test_eroded_mask_drops_the_border_and_every_pixel_next_to_a_hole():
    mask = np.ones((8, 8), dtype=bool)
    mask[3, 3] = False
    eroded = metrics.erode(mask)
    assert eroded.sum() == 6 * 6 - 9  # the 6x6 interior less the hole and its 8 neighbours
    ref, img = _image(), _image()
    img[0, 5, 0] = 1.0  # on the border: compared plainly, dropped when eroded
    assert metrics.rmse(img, ref) > 0 and metrics.rmse(img, ref, eroded=True) == 0.0


def test_a_given_mask_counts_pixels_the_image_fails_to_cover():
    ref, img = _image(), _image()
    img[4, 4] = (0.0, 0.0, 0.0, 0.0)  # a hole: background where the reference has surface
    assert metrics.rmse(img, ref) == 0.0  # both-covered mask: the hole is not compared
    assert metrics.rmse(img, ref, metrics.covered(ref)) == pytest.approx(math.sqrt(3 * 0.25**2 / (64 * 3)))


def test_empty_masks_and_non_finite_values_are_infinitely_wrong():
    ref = _image()
    nothing = _image()
    nothing[..., 3] = 0.0
    assert metrics.rmse(nothing, ref) == math.inf
    assert metrics.error_stats(nothing, ref) == {
        "rmse": math.inf, "max_error": math.inf, "p99": math.inf, "psnr_db": -math.inf, "pixels": 0
    }  # fmt: skip
    bad = _image()
    bad[1, 1, 2] = np.nan
    bad[2, 2, 0] = np.inf
    assert metrics.rmse(bad, ref) == math.inf and metrics.max_error(bad, ref) == math.inf
    assert metrics.nonfinite_pixels(bad, ref) == 2
    err = metrics.error_map(bad, ref)
    assert err[1, 1] == math.inf and err[3, 3] == 0.0
    assert np.isnan(metrics.error_map(nothing, ref)).all()  # NaN in a map: not compared


def test_accuracy_and_compare_report_the_metrics_module_figures():
    rng = np.random.default_rng(1)
    ref = _image(16, 16).astype(np.float64)
    img = (ref + rng.normal(0, 0.01, ref.shape)).astype(np.float32)
    img[..., 3] = 1.0
    img[0, :, 3] = 0.0  # a silhouette row: a coverage mismatch
    m = accuracy.error_metrics(img, ref)
    assert m["rmse"] == metrics.rmse(img, ref, eroded=True) and m["coverage_mismatch"] == 16
    err, rmse = compare._against(img, ref)
    assert rmse == metrics.rmse(img, ref) and np.array_equal(err, metrics.error_map(img, ref), equal_nan=True)
