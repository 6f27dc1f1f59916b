"""``shade diff``: FLIP of any two image files (PNG 8/16-bit, EXR, .npy), the maps it writes, the exit code
of its threshold, and one-line errors for hostile input."""

import numpy as np
import pytest
from conftest import shade
from PIL import Image

from renderer.app.cli import main
from renderer.io.image_io import _png16_bytes, save_exr

fe = pytest.importorskip("flip_evaluator")


def run(capsys, *args):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def _pair(seed=0, h=24, w=30):
    rng = np.random.default_rng(seed)
    a = (rng.random((h, w, 3)) * 255).astype(np.uint8)
    b = np.clip(a.astype(int) + rng.integers(-12, 12, a.shape), 0, 255).astype(np.uint8)
    return a, b


def _mean_of(out: str) -> float:
    return float(out.split("FLIP mean ")[1].split()[0])


@pytest.fixture
def pngs(tmp_path):
    a, b = _pair()
    Image.fromarray(a).save(tmp_path / "a.png")
    Image.fromarray(b).save(tmp_path / "b.png")
    return tmp_path / "a.png", tmp_path / "b.png", a, b


def test_png_pair_prints_the_references_mean_and_writes_its_maps(capsys, pngs, tmp_path):
    ra, rb, a, b = pngs
    rc, out, _ = run(capsys, "diff", ra, rb, "-o", tmp_path / "m.png", "--values-out", tmp_path / "v.npy")
    assert rc == 0
    magma, mean, _ = fe.evaluate(str(ra), str(rb), "LDR")
    assert _mean_of(out) == pytest.approx(mean, abs=1e-5)
    values = np.load(tmp_path / "v.npy")
    grey, _, _ = fe.evaluate(str(ra), str(rb), "LDR", applyMagma=False)
    assert np.percentile(np.abs(values - grey[..., 0]), 99.9) < 1e-4
    ours = np.asarray(Image.open(tmp_path / "m.png"))
    assert (ours != np.round(magma * 255).astype(np.uint8)).any(axis=2).mean() < 0.01
    lin = lambda v: np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)  # noqa: E731
    rmse = np.sqrt(np.mean((lin(b / 255.0) - lin(a / 255.0)) ** 2))
    assert float(out.split("RMSE ")[1].split()[0]) == pytest.approx(rmse, abs=1e-6)


def test_fail_above_exits_one_and_says_why(capsys, pngs):
    ra, rb, _, _ = pngs
    rc, _out, err = run(capsys, "diff", ra, rb, "--fail-above", "0.001")
    assert rc == 1 and "FAIL: mean FLIP" in err
    assert run(capsys, "diff", ra, rb, "--fail-above", "0.9")[0] == 0
    assert run(capsys, "diff", ra, ra, "--fail-above", "0")[0] == 0  # identical: FLIP 0
    assert run(capsys, "diff", ra, rb, "--fail-max", "0.01")[0] == 1


def test_ppd_and_screen_change_the_viewing_distance(capsys, pngs):
    ra, rb, _, _ = pngs
    near = _mean_of(run(capsys, "diff", ra, rb, "--ppd", "10")[1])
    far = _mean_of(run(capsys, "diff", ra, rb, "--screen", "2.0,1920,0.6")[1])
    _, ref_near, _ = fe.evaluate(str(ra), str(rb), "LDR", parameters={"ppd": 10.0})
    _, ref_far, _ = fe.evaluate(str(ra), str(rb), "LDR", parameters={"vc": [2.0, 1920.0, 0.6]})
    assert near == pytest.approx(ref_near, abs=1e-5) and far == pytest.approx(ref_far, abs=1e-5)
    assert near > far  # seen from farther away, pixel noise is harder to see


def test_16_bit_png_is_read_at_16_bits(capsys, tmp_path):
    rng = np.random.default_rng(3)
    a = rng.integers(0, 65536, (16, 20, 3)).astype(np.uint16)
    b = np.clip(a.astype(int) + 3000, 0, 65535).astype(np.uint16)
    (tmp_path / "a.png").write_bytes(_png16_bytes(a))
    (tmp_path / "b.png").write_bytes(_png16_bytes(b))
    _, out, _ = run(capsys, "diff", tmp_path / "a.png", tmp_path / "b.png")
    _, mean, _ = fe.evaluate((a / 65535).astype(np.float32), (b / 65535).astype(np.float32), "LDR")
    assert _mean_of(out) == pytest.approx(mean, abs=1e-5)


def test_exr_and_npy_are_hdr_linear(capsys, tmp_path):
    rng = np.random.default_rng(4)
    a = (rng.random((20, 24, 3)) * 5).astype(np.float32)
    b = (a * 1.2).astype(np.float32)
    save_exr(tmp_path / "a.exr", {"RGB": a})
    np.save(tmp_path / "b.npy", np.concatenate([b, np.ones((20, 24, 1), np.float32)], axis=2))
    rc, out, _ = run(
        capsys, "diff", tmp_path / "a.exr", tmp_path / "b.npy", "--values-out", tmp_path / "v.exr"
    )
    assert rc == 0 and "HDR" in out
    _, mean, _ = fe.evaluate(a, b, "HDR")
    assert _mean_of(out) == pytest.approx(mean, abs=1e-5)
    rc, out, _ = run(capsys, "diff", tmp_path / "a.exr", tmp_path / "b.npy", "--range", "ldr")
    _, mean, _ = fe.evaluate(a, b, "LDR", inputsRGB=False)
    assert "LDR" in out and _mean_of(out) == pytest.approx(mean, abs=1e-5)


def test_grey_and_alpha_pngs(capsys, tmp_path):
    a, b = _pair(5)
    Image.fromarray(a[..., 0]).save(tmp_path / "g.png")
    Image.fromarray(b[..., 0]).save(tmp_path / "h.png")
    _, out, _ = run(capsys, "diff", tmp_path / "g.png", tmp_path / "h.png")
    grey = lambda x: np.repeat((x[..., :1] / 255).astype(np.float32), 3, axis=2)  # noqa: E731
    _, mean, _ = fe.evaluate(grey(a), grey(b), "LDR")
    assert _mean_of(out) == pytest.approx(mean, abs=1e-5)
    rgba = np.concatenate([b, np.full((*b.shape[:2], 1), 128, np.uint8)], axis=2)
    Image.fromarray(a).save(tmp_path / "a.png")
    Image.fromarray(rgba).save(tmp_path / "b.png")
    rc, out, err = run(capsys, "diff", tmp_path / "a.png", tmp_path / "b.png")
    assert rc == 0 and "b.png: alpha is not compared" in err


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: Image.new("RGB", (5, 4)).save(d / "t.png"), "differ in size: r.png is 4x4, t.png is 5x4"),
        (lambda d: np.save(d / "t.npy", np.full((4, 4, 3), np.nan, np.float32)), r"16 pixel\(s\) hold NaN"),
        (lambda d: np.save(d / "t.npy", np.zeros((4, 4, 7), np.float32)), "expected an"),
        (lambda d: (d / "t.png").write_bytes(b"\x89PNG\r\n\x1a\nbroken"), "t.png: cannot read image"),
        (lambda d: (d / "t.png").write_bytes(b""), "t.png: image file is empty"),
        (lambda d: None, "t.png: no such image file"),
    ],
)
def test_hostile_files_are_one_line_errors(capsys, tmp_path, make, message):
    Image.new("RGB", (4, 4)).save(tmp_path / "r.png")
    make(tmp_path)
    test = next((p for p in tmp_path.glob("t.*")), tmp_path / "t.png")
    rc, _, err = run(capsys, "diff", tmp_path / "r.png", test)
    assert rc == 1 and err.count("\n") == 1
    assert pytest.importorskip("re").search(message, err), err


def test_a_pair_too_large_is_refused_from_the_headers(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SHADE_MEMORY_LIMIT", str(64 * 2**20))
    for name in ("a.npy", "b.npy"):
        np.lib.format.open_memmap(tmp_path / name, mode="w+", dtype=np.float32, shape=(2048, 2048, 3))
    rc, _, err = run(capsys, "diff", tmp_path / "a.npy", tmp_path / "b.npy")
    assert rc == 1 and "FLIP of a 2048x2048 pair needs about" in err


def test_bad_options_exit_two_without_a_traceback(tmp_path):
    r = shade("diff", "a.png", "b.png", "--fail-above", "2", cwd=tmp_path)
    assert r.returncode == 2 and "expected a FLIP value in [0, 1]" in r.stderr
    assert "Traceback" not in r.stderr


def test_a_huge_png_is_refused_from_its_header(capsys, tmp_path):
    import struct
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", 60000, 60000, 8, 2, 0, 0, 0)  # 3.6 billion pixels, no data behind
    png = (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(b""))
        + chunk(b"IEND", b"")
    )
    (tmp_path / "huge.png").write_bytes(png)
    rc, _, err = run(capsys, "diff", tmp_path / "huge.png", tmp_path / "huge.png")
    assert rc == 1 and "60000x60000 is too large for FLIP" in err and err.count("\n") == 1


@pytest.mark.parametrize(
    ("make", "kind"),
    [
        (lambda d: __import__("os").mkfifo(d / "t.png"), "a FIFO"),
        (lambda d: (d / "t.png").symlink_to("/dev/zero"), "a character device"),
        (lambda d: (d / "t.png").mkdir(), "a folder"),
    ],
)
def test_a_fifo_device_or_folder_is_named_and_never_opened(tmp_path, make, kind):
    """A FIFO without a writer would block any reader and /dev/zero never ends: both are judged from their
    stat and refused in one line, in a child process with a timeout so a hang fails instead of blocking."""
    Image.new("RGB", (4, 4)).save(tmp_path / "r.png")
    make(tmp_path)
    for pair in (("r.png", "t.png"), ("t.png", "r.png")):
        r = shade("diff", *pair, cwd=tmp_path)
        assert r.returncode == 1 and r.stderr.count("\n") == 1, r.stderr
        assert f"t.png: is {kind}" in r.stderr and "Traceback" not in r.stderr
