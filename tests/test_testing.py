"""renderer.testing: the image-regression helper shade offers its users (and uses for its own goldens)."""

import numpy as np
import pytest
from PIL import Image

from renderer.testing import REGENERATE_ENV, ImageMismatch, assert_image_matches


def _image(h=32, w=40):
    y, x = np.mgrid[0:h, 0:w]
    rgb = np.stack([x * 6 % 256, y * 8 % 256, ((x - 20) ** 2 + (y - 16) ** 2 < 90) * 200], axis=-1)
    return rgb.astype(np.uint8)


def test_a_matching_image_passes_and_writes_nothing(tmp_path):
    img = _image()
    Image.fromarray(img).save(tmp_path / "g.png")
    assert assert_image_matches(img, tmp_path / "g.png", max_level_diff=0, output_dir=tmp_path / "out") == 0.0
    assert not (tmp_path / "out").exists()


def test_a_visible_change_fails_with_its_artefacts(tmp_path):
    img = _image()
    Image.fromarray(img).save(tmp_path / "g.png")
    moved = np.roll(img, 2, axis=1)
    with pytest.raises(ImageMismatch, match=r"g.png: mean FLIP 0\.\d+ > 0.01; see .*g_actual.png"):
        assert_image_matches(moved, tmp_path / "g.png", output_dir=tmp_path / "out")
    actual = np.asarray(Image.open(tmp_path / "out" / "g_actual.png"))
    assert (actual == moved).all()
    diff = np.asarray(Image.open(tmp_path / "out" / "g_diff.png"))
    assert (diff == np.clip(np.abs(moved.astype(int) - img) * 16, 0, 255)).all()
    flip_map = np.asarray(Image.open(tmp_path / "out" / "g_flip.png"))
    assert flip_map.shape == img.shape and flip_map.std() > 0


def test_the_level_gate_and_the_pixel_gate(tmp_path):
    img = _image()
    Image.fromarray(img).save(tmp_path / "g.png")
    off = img.copy()
    off[3, 4] = np.clip(off[3, 4].astype(int) + 2, 0, 255)
    assert assert_image_matches(off, tmp_path / "g.png", max_level_diff=2, output_dir=tmp_path) < 0.01
    with pytest.raises(ImageMismatch, match="1 pixels differ by more than 1 levels"):
        assert_image_matches(off, tmp_path / "g.png", max_level_diff=1, output_dir=tmp_path)
    with pytest.raises(ImageMismatch, match="max FLIP"):
        assert_image_matches(off, tmp_path / "g.png", max_pixel_flip=1e-6, output_dir=tmp_path)


def test_regenerate_writes_the_golden(tmp_path, monkeypatch):
    img = _image()
    with pytest.raises(ImageMismatch, match=f"missing golden .*g.png; regenerate it with {REGENERATE_ENV}=1"):
        assert_image_matches(img, tmp_path / "g.png")
    assert_image_matches(img, tmp_path / "sub" / "g.png", regenerate=True)
    assert (np.asarray(Image.open(tmp_path / "sub" / "g.png")) == img).all()
    monkeypatch.setenv(REGENERATE_ENV, "1")
    assert_image_matches(np.roll(img, 3, axis=0), tmp_path / "sub" / "g.png")
    monkeypatch.delenv(REGENERATE_ENV)
    assert assert_image_matches(np.roll(img, 3, axis=0), tmp_path / "sub" / "g.png") == 0.0


def test_float_images_and_size_mismatch(tmp_path):
    img = _image()
    Image.fromarray(img).save(tmp_path / "g.png")
    assert assert_image_matches(img / 255.0, tmp_path / "g.png", max_level_diff=0) == 0.0
    linear = np.where(img / 255 <= 0.04045, img / 255 / 12.92, ((img / 255 + 0.055) / 1.055) ** 2.4)
    assert assert_image_matches(linear, tmp_path / "g.png", linear=True, max_level_diff=0) == 0.0
    with pytest.raises(ImageMismatch, match="image is 40x31, golden 40x32"):
        assert_image_matches(img[:31], tmp_path / "g.png", output_dir=tmp_path / "out")
