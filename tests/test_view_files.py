"""``shade.render(..., views=, out=)`` (renderer/gpu/view_files.py): each file the one ``shade render`` writes
for that camera, byte for byte; names checked before any work (nothing written on a refusal); an existing
file replaced whole; an error or a signal midway leaves only whole files and no temporaries."""

import dataclasses
import glob
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import shade as shade_cli  # shade is the package here

import renderer as shade
from renderer.gpu.offscreen_render import render_display
from renderer.io.image_io import encode_png
from renderer.scene.orbit import orbit

SIZE = (48, 32)


@pytest.fixture(scope="module")
def scene():
    return shade.load()


def _cameras(scene, n: int):
    return [orbit(scene.camera, 360.0 * i / n, 10.0 * (i % 3 - 1)) for i in range(n)]


def _png(scene, camera, msaa: int = 1) -> bytes:
    return encode_png(render_display(dataclasses.replace(scene, camera=camera), SIZE, msaa=msaa)[..., :3])


def _left(folder) -> list[str]:
    return sorted(os.listdir(folder))


def test_each_file_is_the_png_shade_render_writes(scene, tmp_path):
    # 19 views: two batches of the multi-view path, the second short. View 0 is the scene's own camera,
    # so its file is also compared with a real `shade render` process's.
    cameras = [scene.camera, *_cameras(scene, 18)]
    paths = shade.render(scene, SIZE, views=cameras, out=str(tmp_path / "f{i:03d}.png"))
    assert paths == [tmp_path / f"f{i:03d}.png" for i in range(19)]
    for path, camera in zip(paths, cameras, strict=True):
        assert path.read_bytes() == _png(scene, camera), path.name
    assert len({p.read_bytes() for p in paths[1:]}) == 18  # each view its own camera
    one = tmp_path / "one.png"
    r = shade_cli("render", "--size", "48x32", "-q", "-o", one)
    assert r.returncode == 0 and one.read_bytes() == paths[0].read_bytes(), r.stderr


def test_a_list_of_paths_an_iterator_and_msaa(scene, tmp_path):
    from PIL import Image

    cameras = _cameras(scene, 3)
    (tmp_path / "sub").mkdir()
    out = [tmp_path / "a.png", str(tmp_path / "sub" / "b.bmp"), tmp_path / "c.png"]
    assert shade.render(scene, SIZE, views=iter(cameras), out=out) == [Path(p) for p in out]
    assert (tmp_path / "a.png").read_bytes() == _png(scene, cameras[0])
    bmp = np.asarray(Image.open(tmp_path / "sub" / "b.bmp"))
    assert (
        bmp.tobytes()
        == render_display(dataclasses.replace(scene, camera=cameras[1]), SIZE)[..., :3].tobytes()
    )
    # MSAA goes view by view through the one-view display path: shade render --msaa 4's bytes.
    paths = shade.render(scene, SIZE, views=cameras[:2], out=str(tmp_path / "m{i}.png"), msaa=4)
    assert [p.read_bytes() for p in paths] == [_png(scene, c, msaa=4) for c in cameras[:2]]


def test_an_existing_file_is_replaced_whole_keeping_its_mode(scene, tmp_path):
    old = tmp_path / "v0.png"
    old.write_bytes(b"old")
    old.chmod(0o640)
    shade.render(scene, SIZE, views=_cameras(scene, 2), out=str(tmp_path / "v{i}.png"))
    assert old.read_bytes() == _png(scene, _cameras(scene, 2)[0])
    assert old.stat().st_mode & 0o777 == 0o640
    assert _left(tmp_path) == ["v0.png", "v1.png"]  # no temporaries


@pytest.mark.parametrize(
    "out, message",
    [
        ("x.png", "has no {i}"),
        ("x{j}.png", "the only field is {i}"),
        ("x{0}.png", "the only field is {i}"),
        ("x{i:q}.png", "not a pattern for {i}"),
        ("x{i", "not a pattern for {i}"),
        (3, "expected a pattern"),
        (["a.png", "b.png"], r"2 path\(s\) for 3 views"),
        (["a.png", "b.png", "./a.png"], "views 0 and 2 both write"),
        (["a.png", "b.png", 7], r"out\[2\]: expected a str"),
        ("nowhere/{i}.png", "nowhere does not exist"),
        ("{i}.npy", "written as an 8-bit image"),
        ("a\0{i}.png", "NUL byte"),
        ("d{i}", "written as an 8-bit image"),
        ("folder{i}.png", "is a folder"),
        ("x" * 300 + "{i}.png", "File name too long"),
    ],
)
def test_bad_names_are_refused_before_any_work(scene, tmp_path, monkeypatch, out, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "folder1.png").mkdir()
    with pytest.raises(shade.ShadeError, match=message) as info:
        shade.render(scene, SIZE, views=_cameras(scene, 3), out=out)
    assert "\n" not in str(info.value)
    assert _left(tmp_path) == ["folder1.png"]  # nothing written, not even view 0


@pytest.mark.parametrize(
    "options, message",
    [
        ({}, "one file per camera of views="),
        ({"outputs": "depth"}, "writes the colour image"),
        ({"dtype": "uint8"}, "dtype is for returned arrays"),
        ({"size": (100000, 10)}, "size"),
    ],
)
def test_bad_combinations_are_refused(scene, tmp_path, options, message):
    views = {} if not options else {"views": _cameras(scene, 40)}
    size = options.pop("size", SIZE)
    with pytest.raises(shade.ShadeError, match=message):
        shade.render(scene, size, out=str(tmp_path / "{i}.png"), **views, **options)
    assert _left(tmp_path) == []


def test_an_iterator_refused_midway_leaves_only_whole_files(scene, tmp_path):
    # A bad camera and a path list running out are found as the iterator is read: what came before is
    # written (or not) whole, with no temporaries left.
    cameras = _cameras(scene, 20)
    bad = dataclasses.replace(cameras[0])
    object.__setattr__(bad, "eye", (float("nan"), 0.0, 3.0))
    with pytest.raises(shade.ShadeError, match=r"views\[18\]: camera.eye"):
        shade.render(
            scene, SIZE, views=iter([*cameras[:18], bad, cameras[19]]), out=str(tmp_path / "{i}.png")
        )
    with pytest.raises(shade.ShadeError, match=r"2 path\(s\), but views has more"):
        shade.render(scene, SIZE, views=iter(cameras[:3]), out=[tmp_path / "p.png", tmp_path / "q.png"])
    for name in _left(tmp_path):
        assert not name.startswith("."), name
        i = int(name.split(".")[0]) if name[0].isdigit() else "pq".index(name[0])
        assert (tmp_path / name).read_bytes() == _png(scene, cameras[i]), name


CHILD = """
import signal, sys
import renderer as shade
from renderer.io.writer import Terminated
from renderer.scene.orbit import orbit
scene = shade.load()
cameras = (orbit(scene.camera, 0.5 * i, 0.0) for i in range(100000))  # a generator: taken as drawn
try:
    shade.render(scene, (64, 64), views=cameras, out=sys.argv[1] + "/{i:06d}.png")
except KeyboardInterrupt:
    sys.exit(130)
except Terminated:
    sys.exit(143)
"""


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["INT", "TERM"])
def test_a_signal_midway_leaves_only_whole_files(scene, tmp_path, signum, status):
    p = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(CHILD), str(tmp_path)], stderr=subprocess.PIPE
    )
    deadline = time.monotonic() + 120
    while len(glob.glob(str(tmp_path / "*.png"))) < 20 and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.05)
    p.send_signal(signum)
    _, err = p.communicate(timeout=60)
    assert p.returncode == status, err.decode()[-2000:]
    from PIL import Image

    names = _left(tmp_path)
    assert not [n for n in names if n.startswith(".")]  # no temporary left
    assert len(names) >= 20 and all(n.endswith(".png") for n in names), names
    for name in names:  # each whole (a frame being written when the signal came is there whole or not)
        with Image.open(tmp_path / name) as image:
            image.load()
    last = int(names[-1].split(".")[0])
    camera = orbit(scene.camera, 0.5 * last, 0.0)
    reference = encode_png(render_display(dataclasses.replace(scene, camera=camera), (64, 64))[..., :3])
    assert (tmp_path / names[-1]).read_bytes() == reference


def test_the_png_pool_leaves_on_the_callers_error_not_a_frames():
    from renderer.io.image_io import PngWriter

    def fails(_):
        time.sleep(0.05)
        raise shade.ShadeError("a frame failed")

    with pytest.raises(KeyboardInterrupt), PngWriter(workers=1) as pool:
        pool.submit(fails, 0)
        raise KeyboardInterrupt
