"""Memory estimates before allocation (issue #18): what cannot fit is refused with the numbers, before
anything large is made; an allocation failure that still happens is one line."""

from typing import ClassVar

import pytest

from renderer.app.cli import main
from renderer.errors import ShadeError
from renderer.gpu.offscreen_render import render_array, target_memory
from renderer.io.scene_file import load_default_scene
from renderer.scene import memory
from renderer.scene.materials import ShadingModel
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene


def test_a_render_that_cannot_fit_is_refused_with_numbers(monkeypatch):
    monkeypatch.setenv("SHADE_MEMORY_LIMIT", str(200 * 2**20))
    # Refused, not attempted: no render target is made. (A 5 s clock said so before; a cold device start
    # alone took 3.3 s of it at a load of 11.)
    made = []
    monkeypatch.setattr("renderer.gpu.offscreen.Offscreen", lambda *args, **kwargs: made.append(args))
    with pytest.raises(
        ShadeError,
        match=r"a 4096x4096 render needs about 1\.\d GiB \(readback buffer 256 MiB, "
        r"image arrays 1\.2 GiB.*\) but only 200 MiB of memory is available; use a smaller",
    ):
        render_array(load_default_scene(), (4096, 4096))
    assert made == []


def test_the_estimate_follows_the_formats():
    class Adapter:
        info: ClassVar[dict] = {"adapter_type": "CPU"}

    class Device:
        adapter = Adapter()

    one, four = target_memory(Device(), (1000, 500), 1), target_memory(Device(), (1000, 500), 4)
    assert one["render target"] == (16 + 4) * 500_000  # rgba32float + depth32float
    assert four["render target"] == (8 * 4 + 8 + 4 * 4) * 500_000  # 4× rgba16float, resolve, 4× depth
    assert one["readback buffer"] == 16_128 * 500  # rows padded to 256 bytes


def test_a_huge_shape_is_refused_before_it_is_built(monkeypatch):
    monkeypatch.setenv("SHADE_MEMORY_LIMIT", str(2**30))
    with pytest.raises(
        ShadeError,
        match=r"shape uv_sphere \(19,990,000 triangles\) needs about 2\.6 GiB "
        r"\(vertices, faces and normals 2\.6 GiB\) but only 1\.0 GiB",
    ):
        build_shape("uv_sphere", {"segments": 5000, "rings": 2000})


def test_vertex_buffers_are_checked_before_upload(monkeypatch):
    mesh = build_shape("uv_sphere", {"segments": 400, "rings": 250})
    scene = Scene(roots=[Node("big", mesh)])
    scene.camera.eye = (0.0, 0.0, 4.0)
    monkeypatch.setenv("SHADE_MEMORY_LIMIT", str(60 * 2**20))  # enough for a 32² target, not the buffers
    with pytest.raises(ShadeError, match=r"big: uploading 199,200 triangles needs about \d+ MiB"):
        render_array(scene, (32, 32), model=ShadingModel.FLAT)  # flat buffers: ~440 bytes a triangle


def test_an_allocation_failure_is_one_line(monkeypatch, capsys):
    from renderer.app.cli import common

    def exhausted(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(common, "load_input", exhausted)
    assert main(["render", "-o", "/dev/null"]) == 1
    assert capsys.readouterr().err == "shade: error: out of memory (try a smaller --size or a coarser mesh)\n"


def test_available_memory_is_read(monkeypatch):
    have = memory.available_bytes()
    assert have is None or have > 0
    monkeypatch.setenv("SHADE_MEMORY_LIMIT", "12345")
    assert memory.available_bytes() == 12345
    monkeypatch.setenv("SHADE_MEMORY_LIMIT", "lots")
    with pytest.raises(ShadeError, match="SHADE_MEMORY_LIMIT must be a number"):
        memory.available_bytes()
