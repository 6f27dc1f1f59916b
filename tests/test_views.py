"""Many views per submit (renderer/gpu/views.py): every frame byte-identical to the one-view path (float,
8-bit display, depth and ids, MSAA), across batch boundaries and the readback ring; views differing in
more than the camera kept apart; hostile ``views=`` arguments refused in one line."""

import dataclasses

import numpy as np
import pytest
from conftest import shade as shade_cli  # shade is the package here

import renderer as shade
from renderer.gpu import views as multi
from renderer.gpu.offscreen_render import render_array, render_display, render_outputs
from renderer.scene.lights import PointLight
from renderer.scene.orbit import orbit

SIZE = (48, 32)


@pytest.fixture(scope="module")
def scene():
    return shade.load()


def _cameras(scene, n: int):
    return [orbit(scene.camera, 360.0 * i / n, 15.0 * (i % 3 - 1)) for i in range(n)]


def _scenes(scene, n: int):
    return [dataclasses.replace(scene, camera=c) for c in _cameras(scene, n)]


def test_api_views_equal_one_render_per_camera(scene):
    cameras = _cameras(scene, 7)
    stack = shade.render(scene, SIZE, views=cameras)
    assert stack.shape == (7, SIZE[1], SIZE[0], 4) and stack.dtype == np.float32
    for frame, camera in zip(stack, cameras, strict=True):
        assert frame.tobytes() == shade.render(scene, SIZE, camera=camera).tobytes()
    assert len({frame.tobytes() for frame in stack}) == 7  # the views differ: each got its own camera


@pytest.mark.parametrize("display", [False, True], ids=["float", "8-bit"])
@pytest.mark.parametrize("ahead", [True, False], ids=["submit-ahead", "map-first"])
def test_batches_and_ring_wrap_give_each_view_its_own_frame(scene, display, ahead):
    # 8 views, 3 per submit, 2 submits in flight: three batches, the last one short, buffer 0 reused;
    # either schedule (the default submits batch i+1 before mapping i; map-first maps i, then submits).
    scenes = _scenes(scene, 8)
    frames = list(multi.render_views(scenes, SIZE, display=display, batch=3, ring=2, submit_ahead=ahead))
    for frame, s in zip(frames, scenes, strict=True):
        alone = render_display(s, SIZE, check=False) if display else render_array(s, SIZE)
        assert frame.dtype == alone.dtype and frame.tobytes() == alone.tobytes()
    # Copied out straight into a caller's stack (the API's), each batch into its own rows.
    stack = np.zeros((8, SIZE[1], SIZE[0], 4), frames[0].dtype)
    into = list(multi.render_views(scenes, SIZE, display=display, batch=3, ring=2, out=stack))
    assert all(np.shares_memory(f, stack) for f in into)
    assert stack.tobytes() == np.stack(frames).tobytes()


def test_views_that_differ_in_lights_and_model_stay_apart(scene):
    # Each view's light block is its own (a slot per view): a moved light must not leak into a neighbour.
    a, b = _scenes(scene, 2)
    b = dataclasses.replace(b, lights=[PointLight(position=(-4.0, 1.0, 3.0))])
    for model in ("flat", "gouraud"):
        frames = list(multi.render_views([a, b, a], SIZE, model=shade.ShadingModel(model), batch=3))
        for frame, s in zip(frames, [a, b, a], strict=True):
            assert frame.tobytes() == render_array(s, SIZE, model=shade.ShadingModel(model)).tobytes()


def test_separate_targets_layout_is_identical_too(scene):
    renderer = shade_renderer()
    scenes = _scenes(scene, 3)
    targets = multi.ViewTargets(renderer.device, SIZE, 2, display=True, layout="separate")
    try:
        frames = list(multi.stream(renderer, targets, scenes))
    finally:
        targets.destroy()
    for frame, s in zip(frames, scenes, strict=True):
        assert frame.tobytes() == render_display(s, SIZE, check=False).tobytes()


def shade_renderer():
    from renderer.gpu.offscreen_render import get_renderer

    return get_renderer()


def test_outputs_and_msaa_through_views(scene):
    cameras = _cameras(scene, 2)
    color, depth, ids = shade.render(scene, SIZE, views=iter(cameras), outputs=("color", "depth", "id"))
    assert depth.shape == (2, SIZE[1], SIZE[0]) and ids.dtype == np.int32
    for i, s in enumerate(_scenes(scene, 2)):
        alone = render_outputs(s, SIZE)
        for name, array in (("color", color), ("depth", depth), ("id", ids)):
            assert array[i].tobytes() == alone[name].tobytes()
    smooth = shade.render(scene, SIZE, views=cameras, msaa=4)
    assert smooth[1].tobytes() == render_array(_scenes(scene, 2)[1], SIZE, msaa=4).tobytes()


@pytest.mark.parametrize(
    "views, message",
    [
        ([], "views is empty"),
        (iter([]), "views is empty"),
        ([1], r"views\[0\]: expected a shade.Camera, got int"),
        ("abc", "views must be a sequence or iterator of shade.Camera, got str"),
        ({"eye": (0, 0, 1)}, "got dict"),
        (5, "got int"),
        ("one camera", "for one camera use camera="),
        ("nan", r"views\[1\]: camera.eye: expected 3 finite numbers"),
        ("huge", "10000 views of 256x256 needs about 9.8 GiB"),
    ],
)
def test_hostile_views_are_one_line_errors(scene, views, message, monkeypatch):
    monkeypatch.setenv("SHADE_MEMORY_LIMIT", str(1 << 30))
    size = SIZE
    if views == "one camera":
        views = scene.camera
    elif views == "nan":
        views = [scene.camera, dataclasses.replace(scene.camera, eye=(np.nan, 0.0, 3.0))]
    elif views == "huge":
        views, size = [scene.camera] * 10_000, (256, 256)
    with pytest.raises(shade.ShadeError, match=message) as info:
        shade.render(scene, size, views=views)
    assert "\n" not in str(info.value)


def test_camera_and_views_together_are_refused(scene):
    with pytest.raises(shade.ShadeError, match="not both"):
        shade.render(scene, SIZE, camera=scene.camera, views=[scene.camera])


def test_turntable_frames_are_the_pngs_shade_render_writes(tmp_path):
    # Every frame byte for byte the PNG `shade render` writes for that camera: the same loading and
    # framing as the CLI (load_input), the one-view display path, the one PNG encoder; frame 0 also
    # against a real `shade render` process.
    from renderer.app.cli.common import load_input
    from renderer.io.image_io import encode_png

    size, frames = (48, 32), 5
    r = shade_cli("turntable", "--frames", frames, "--size", "48x32", "-o", tmp_path / "tt")
    assert r.returncode == 0, r.stderr
    scene = load_input(None, size=size)
    for i in range(frames):
        alone = dataclasses.replace(scene, camera=orbit(scene.camera, 360.0 * i / frames, 0.0))
        png = encode_png(render_display(alone, size)[..., :3])
        assert (tmp_path / "tt" / f"frame_{i:04d}.png").read_bytes() == png, i
    r = shade_cli("render", "--size", "48x32", "-q", "-o", tmp_path / "one.png")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "one.png").read_bytes() == (tmp_path / "tt" / "frame_0000.png").read_bytes()


def test_batch_groups_write_what_each_job_writes_alone(tmp_path):
    from renderer.app.jobs import Job
    from renderer.app.render_job import group_jobs, run_group, run_job

    (tmp_path / "tetra.obj").write_text(
        "v 0 0 1\nv 0.94 0 -0.33\nv -0.47 0.82 -0.33\nv -0.47 -0.82 -0.33\n"
        "f 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n"
    )
    specs = [{"model": "phong", "view": (30.0 * k, 10.0), "size": (40, 32)} for k in range(5)] + [
        {"input": str(tmp_path / "tetra.obj"), "view": (50.0 * k, 0.0), "size": (32, 32)} for k in range(3)
    ]
    specs.insert(2, {"model": "phong", "fov": 500.0, "size": (40, 32)})  # a bad job inside a group

    def jobs(folder):
        (tmp_path / folder).mkdir()
        return [
            Job(index=i, outputs={"color": str(tmp_path / folder / f"{i}.png")}, **s)
            for i, s in enumerate(specs)
        ]

    grouped = jobs("grouped")
    tasks = group_jobs(grouped)
    assert [len(t) for t in tasks] == [6, 3]  # the bad job is in the first group, drawn with it
    results = [r for task in tasks for r in run_group(task)]
    alone = [run_job(job) for job in jobs("alone")]
    for a, b in zip(results, alone, strict=True):
        assert (a.ok, a.error) == (b.ok, b.error)
        if a.ok:
            name = f"{a.index}.png"
            assert (tmp_path / "grouped" / name).read_bytes() == (tmp_path / "alone" / name).read_bytes()
    assert [r.ok for r in results].count(False) == 1 and "fov" in results[2].error
    assert not (tmp_path / "grouped" / "2.png").exists()
    gathered = run_group(jobs("gathered")[:2], write=False)
    assert gathered[1].data["color"] == (tmp_path / "alone" / "1.png").read_bytes()


def test_png_pool_keeps_a_bounded_number_of_frames_waiting():
    import threading
    import time

    from renderer.io.image_io import PngWriter

    live, most, lock = [0], [0], threading.Lock()

    def slow(_):
        time.sleep(0.01)
        with lock:
            live[0] -= 1

    with PngWriter(workers=2) as pool:
        for i in range(40):
            with lock:
                live[0] += 1
                most[0] = max(most[0], live[0])
            pool.submit(slow, i)
    assert live[0] == 0 and most[0] <= 2 * 2 + 1  # the pool's bound, plus the one being handed over
    # Large frames wait fewer at a time: two of 40 MiB are over PENDING_BYTES, so one waits at most.
    most[0] = 0
    with PngWriter(workers=4) as pool:
        for i in range(12):
            with lock:
                live[0] += 1
                most[0] = max(most[0], live[0])
            pool.submit(slow, i, held=40 << 20)
    assert live[0] == 0 and most[0] <= 1 + 1


def test_large_views_go_fewer_per_submit(scene, monkeypatch):
    # A batch is capped in bytes (a 1080p float view alone is 32 MiB): here one view per submit.
    monkeypatch.setattr(multi, "BATCH_BYTES", 16 * SIZE[0] * SIZE[1])
    scenes = _scenes(scene, 3)
    frames = list(multi.render_views(scenes, SIZE, batch=16))
    assert [key[1] for key in multi._targets] == [1]  # the targets made hold one view
    for frame, s in zip(frames, scenes, strict=True):
        assert frame.tobytes() == render_array(s, SIZE).tobytes()


def test_each_views_draws_are_recorded_once_and_replayed(scene):
    # A bundle per frame slot is kept: a second pass over 12 views per submit records nothing new (with
    # eight kept, each view's bundle was gone before its slot came round again).
    from renderer.gpu.offscreen_render import get_renderer

    scenes = _scenes(scene, 24)
    bundles = get_renderer().bundles
    first = list(multi.render_views(scenes, SIZE, display=True, batch=12))
    recorded = bundles.recorded
    again = list(multi.render_views(scenes, SIZE, display=True, batch=12))
    assert bundles.recorded == recorded
    assert [f.tobytes() for f in again] == [f.tobytes() for f in first]


def test_an_iterators_views_equal_the_lists(scene):
    # 37 views from a generator (its length unknown: three batches, the last short); each view as the
    # list's and as one render() each.
    cameras = _cameras(scene, 37)
    stack = shade.render(scene, SIZE, views=(c for c in cameras))
    assert stack.shape == (37, SIZE[1], SIZE[0], 4) and stack.dtype == np.float32
    assert stack.tobytes() == shade.render(scene, SIZE, views=cameras).tobytes()
    for i in (0, 16, 31, 32, 36):
        assert stack[i].tobytes() == shade.render(scene, SIZE, camera=cameras[i]).tobytes()


def test_an_iterator_growing_past_memory_is_refused_as_it_grows(scene, monkeypatch):
    # 16 MiB, of which 85 % usable: the views taken so far and their final stack (twice 64 KiB a float
    # view of 64²) fit up to 112 views; at 113 the next batch is refused.
    monkeypatch.setenv("SHADE_MEMORY_LIMIT", str(16 << 20))
    views = (scene.camera for _ in range(10_000))
    with pytest.raises(shade.ShadeError, match=r"129 views of 64x64 needs about 15 MiB") as info:
        shade.render(scene, (64, 64), views=views)
    assert "\n" not in str(info.value)
