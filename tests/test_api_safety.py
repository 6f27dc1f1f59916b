"""The Python API from several threads at once, and the objects ``load`` returns owned by the caller:
editing one never changes a later load, and an edit always reaches the next image."""

import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import MESHES, ROOT

import renderer as shade

# Run in a child process: before the device was serialised two threads aborted the whole interpreter
# (a Rust panic in wgpu-native), which would take the test run with it instead of failing one test.
THREADS_SCRIPT = textwrap.dedent(
    """
    import threading
    import numpy as np
    import trimesh
    import renderer as shade

    def jobs():
        ball = shade.load(trimesh.creation.icosphere(subdivisions=2))
        return [
            lambda: (shade.render(shade.load(None), (40, 30)),),
            lambda: shade.render(shade.load("meshes/spot.obj"), (48, 40), outputs=("color", "depth", "id")),
            lambda: (shade.render(ball, (36, 36), model="flat", msaa=4),),
            lambda: shade.render(shade.load("meshes/spot.obj", view=(180, 10)), (30, 50), outputs=["normal"]),
        ]

    reference = [job() for job in jobs()]  # one thread
    results, errors = {}, []
    barrier = threading.Barrier(8)

    def work(i, job):
        try:
            barrier.wait()
            for round in range(3):
                results[i, round] = job()
        except BaseException as exc:
            errors.append(repr(exc))

    threads = [threading.Thread(target=work, args=(i, job)) for i, job in enumerate(jobs() + jobs())]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for (i, round), arrays in results.items():
        for a, b in zip(arrays, reference[i % 4], strict=True):
            assert a.dtype == b.dtype and np.array_equal(a, b), (i, round)
    print("threads", len(threads), "renders", len(results) * 1)
    """
)


def test_several_threads_render_at_once_each_as_alone():
    run = subprocess.run(
        [sys.executable, "-c", THREADS_SCRIPT], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert "threads 8 renders 24" in run.stdout


def test_load_returns_objects_the_caller_owns(tmp_path):
    for name in ("spot.obj", "spot.mtl", "spot_texture.png"):  # its own copy: a cache entry of its own
        shutil.copy(MESHES / name, tmp_path / name)
    path = tmp_path / "spot.obj"
    first = shade.load(path)
    reference = shade.render(first, (48, 40))
    node = first.drawables()[0][0]
    mesh, texture = node.mesh, node.material.texture
    assert texture is not None  # spot is textured: its texture is edited too
    with pytest.raises(ValueError, match="read-only"):
        mesh.positions[0, 0] = 5.0  # arrays cannot change behind the renderer's back
    with pytest.raises(ValueError, match="read-only"):
        texture.texels[0, 0] = 0
    mesh.positions = mesh.positions * 1.5
    mesh.normals = -mesh.normals
    node.material.diffuse = (1.0, 0.0, 0.0)
    node.material.shininess = 2.0
    texture.texels = np.zeros_like(texture.texels)
    texture.wrap = ("clamp-to-edge", "clamp-to-edge")
    node.translate = (0.2, 0.0, 0.0)
    first.lights[0].color = (0.0, 0.0, 1.0)
    first.background = (0.0, 1.0, 0.0)
    assert not np.array_equal(shade.render(first, (48, 40)), reference)

    second = shade.load(path)
    np.testing.assert_array_equal(shade.render(second, (48, 40)), reference)
    twin = second.drawables()[0][0]
    assert (
        twin.mesh is not mesh and twin.material is not node.material and twin.material.texture is not texture
    )
    assert np.shares_memory(twin.mesh.faces, mesh.faces)  # cheap: unchanged arrays are shared, not copied
    assert twin.material.diffuse != (1.0, 0.0, 0.0) and twin.material.texture.wrap == ("repeat", "repeat")


def test_an_assigned_array_reaches_the_next_image():
    # The GPU keeps one upload per set of arrays: assigning a new one (never editing in place) uploads
    # again, and the culling bounds follow it, so an edit is never a stale or vanished image.
    scene = shade.load(None)
    node = scene.drawables()[0][0]
    before = shade.render(scene, (40, 30))
    node.mesh.positions = node.mesh.positions * 0.5
    smaller = shade.render(scene, (40, 30))
    assert smaller[..., 3].sum() < before[..., 3].sum()
    node.mesh.positions = node.mesh.positions * 2.0
    np.testing.assert_array_equal(shade.render(scene, (40, 30)), before)
