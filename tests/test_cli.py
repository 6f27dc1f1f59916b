"""The command line as a user meets it: outputs, options, and one-line errors with no traceback."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import MESHES, ROOT, shade
from PIL import Image

from renderer.io.image_io import to_8bit


def test_render_without_arguments_writes_the_default_scene(tmp_path):
    r = shade("render", "--float-out", "f.npy", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "render.png: 768x384, flat/gouraud/phong, 4 nodes" in r.stdout
    png = np.asarray(Image.open(tmp_path / "render.png"))
    assert png.shape == (384, 768, 3)
    f = np.load(tmp_path / "f.npy")
    assert f.dtype == np.float32 and f.shape == (384, 768, 4)
    assert set(np.unique(f[..., 3])) == {0.0, 1.0}  # coverage of the pixel centre, no MSAA
    # The PNG is the float image clamped and sRGB-encoded — by the GPU's display path, which rounds its own
    # way: within one level of the CPU's exact encoding, and most pixels equal.
    diff = np.abs(png.astype(int) - to_8bit(f).astype(int))
    assert diff.max() <= 1 and (diff == 0).mean() > 0.9
    assert len(np.unique(png.reshape(-1, 3), axis=0)) > 500


def test_mesh_file_is_framed_with_options(tmp_path):
    out = tmp_path / "spot.png"
    r = shade(
        "render",
        ROOT / "meshes" / "spot.obj",
        "-o",
        out,
        "--size",
        "160x120",
        "--model",
        "gouraud",
        "--background",
        "0,0,1",
        "--float-out",
        tmp_path / "spot.npy",
        "--msaa",
        "4",
    )
    assert r.returncode == 0, r.stderr
    f = np.load(tmp_path / "spot.npy")
    assert f.shape == (120, 160, 4)
    covered = f[..., 3] > 0
    assert 0.15 < covered.mean() < 0.9, "the default camera frames the mesh"
    assert not covered[0].any() and not covered[-1].any() and not covered[:, 0].any()
    assert ((f[..., 3] > 0) & (f[..., 3] < 1)).any(), "4× MSAA gives fractional coverage on edges"
    np.testing.assert_allclose(f[~covered][:, :3], [[0, 0, 1]] * (~covered).sum())


def test_linear_png_is_not_srgb(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert shade("render", "--size", "96x48", "-o", a).returncode == 0
    assert shade("render", "--size", "96x48", "-o", b, "--linear-png").returncode == 0
    pa, pb = np.asarray(Image.open(a)).astype(int), np.asarray(Image.open(b)).astype(int)
    assert (pa >= pb).all() and (pa > pb).any()  # sRGB brightens mid-tones


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["render", "nope.obj"], "nope.obj: no such file"),
        (["render", "nope.toml"], "nope.toml: no such file"),
        (["render", "--model", "toon"], "argument --model: must be one of flat, gouraud, phong; got 'toon'"),
        (["render", "--size", "0x0"], "size 0x0 is out of range"),
        (["render", "--size", "100000x100000"], "each side must be 1..16384"),
        (["render", "--size", "big"], "size must look like 512x512"),
        (["render", "--msaa", "8"], "must be 1 or 4"),
        (["render", "--background", "1,2"], "expected R,G,B"),
        (["render", "--frobnicate"], "unrecognized arguments: --frobnicate"),
        (["render", "-o", "/nonexistent-dir/x.png"], "does not exist"),
        (["render", "README.md"], "not a scene (.toml) or mesh file"),
        (["paint"], "argument COMMAND: must be one of render, compare, diff, demo, turntable, web, batch, "),
        (["render", "--error-budget", "-1"], "--error-budget: expected a finite number > 0, got '-1'"),
        (["bench", "frame", "--repeats", "0"], "--repeats: must be at least 1, got 0"),
        (["bench", "speed", "--cold-runs", "x"], "--cold-runs: expected an integer, got 'x'"),
        (["bench", "accuracy", "--repeats", "0"], "--repeats: must be at least 1, got 0"),
        (["bench", "nodes", "--counts", "10,0"], "--counts: each count must be 1..100000, got '10,0'"),
        (["bench", "nodes", "--counts", "1e9"], "--counts: expected comma-separated integers, got '1e9'"),
        (["bench", "nodes", "--peers", "vulkan"], "--peers: expected moderngl and/or pygfx, comma-separated"),
        (["turntable", "--frames", "0"], "--frames: must be 1..100000, got 0"),
        (["turntable", "-o", "README.md"], "README.md: exists and is not a folder"),
        (["bench", "accuracy", "-o", "README.md"], "README.md: exists and is not a folder"),
    ],
)
def test_errors_are_one_line(tmp_path, args, message):
    (tmp_path / "README.md").write_text("hello")
    r = shade(*args, cwd=tmp_path)
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert message in lines[0]
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "render.png").exists()


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("empty.obj", b"", "file is empty"),
        ("text.stl", b"this is not a mesh at all\n" * 4, "no triangles found"),
        ("short.stl", b"\0" * 80 + b"\xff\x00\x00\x00" + b"\0" * 60, "binary STL header says 255 triangles"),
        (
            "points.ply",
            b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
            b"property float z\nend_header\n0 0 0\n1 1 1\n",
            "no triangles",
        ),
        ("nan.obj", b"v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "vertex position 2 is not finite"),
        ("bad.toml", b"[camera]\nfov = 3\n", "camera.fov: unknown key"),
    ],
)
def test_bad_files_are_one_line_errors(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    r = shade("render", path, "-o", tmp_path / "out.png")
    assert r.returncode == 1
    assert len(r.stderr.strip().splitlines()) == 1 and message in r.stderr, r.stderr
    assert not (tmp_path / "out.png").exists()


def test_help_explains_the_outputs():
    r = shade("render", "--help")
    assert r.returncode == 0
    assert "sRGB" in r.stdout and "coverage" in r.stdout and "--float-out" in r.stdout


def test_readme_commands_work(tmp_path):
    readme = (ROOT / "README.md").read_text()
    assert "./bootstrap.sh render" in readme and "./bootstrap.sh test" in readme
    ci = (ROOT / ".ci" / "run").read_text()
    assert "./bootstrap.sh test" in ci  # CI runs exactly the README's test command
    out = tmp_path / "readme.png"
    r = subprocess.run(
        [str(ROOT / "bootstrap.sh"), "render", "-o", str(out), "--size", "64x32"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert Image.open(out).size == (64, 32)


def test_bootstrap_without_a_verb_explains_itself():
    r = subprocess.run([str(ROOT / "bootstrap.sh")], capture_output=True, text=True)
    assert r.returncode == 2 and "render" in r.stdout and "test" in r.stdout


def test_python_dash_m_and_the_script_agree(tmp_path):
    """The installed ``shade`` script and ``python -m renderer`` are one program: same output bytes, same
    messages, same one-line errors."""
    script = Path(sys.executable).parent / "shade"
    assert script.exists()
    runs = {}
    for name, prefix in (("m", [sys.executable, "-m", "renderer"]), ("script", [str(script)])):
        out = tmp_path / name
        out.mkdir()
        args = ["render", "--size", "64x32", "-o", "a.png", "--float-out", "a.npy"]
        ok = subprocess.run([*prefix, *args], cwd=out, capture_output=True, text=True, timeout=120)
        bad = subprocess.run([*prefix, "render", "--msaa", "8"], cwd=out, capture_output=True, text=True)
        runs[name] = (ok, bad, (out / "a.png").read_bytes(), (out / "a.npy").read_bytes())
    (ok_m, bad_m, png_m, npy_m), (ok_s, bad_s, png_s, npy_s) = runs["m"], runs["script"]
    assert ok_m.returncode == ok_s.returncode == 0, (ok_m.stderr, ok_s.stderr)
    assert png_m == png_s and npy_m == npy_s
    strip_time = [line.rsplit(",", 1)[0] for line in ok_m.stdout.splitlines()]  # the last field is seconds
    assert strip_time == [line.rsplit(",", 1)[0] for line in ok_s.stdout.splitlines()]
    assert bad_m.returncode == bad_s.returncode == 2 and bad_m.stderr == bad_s.stderr


def test_stress_prints_its_table():
    r = shade("stress", "--case", "bright", "--case", "depth")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0].split()[:3] == ["case", "worst", "error"]
    assert [ln.split()[0] for ln in lines[1:3]] == ["depth", "bright"]
    assert lines[-1] == "2 passed, 0 failed"


def test_stress_unknown_case_is_one_line():
    r = shade("stress", "--case", "nope")
    assert r.returncode == 1 and "unknown stress case 'nope'" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_bench_frame_prints_a_median(tmp_path):
    r = shade("bench", "frame", "--subdivisions", "2", "--size", "64x64", "--repeats", "3")
    assert r.returncode == 0, r.stderr
    assert "phong 320 triangles 64x64: median" in r.stdout


def test_bench_nodes_prints_the_table_and_the_profile():
    r = shade("bench", "nodes", "--counts", "4,9", "--size", "32x32", "--rounds", "1", "--frames", "1",
              "--profile-nodes", "9", "--no-peers")  # fmt: skip
    assert r.returncode == 0, r.stderr
    rows = {ln.split()[0]: ln.split() for ln in r.stdout.splitlines() if "visible" in ln}
    # draws, calls, culled, writes: each grid is one instanced draw
    assert rows["4"][-4:] == ["4", "1", "0", "0"] and rows["9"][-4:] == ["9", "1", "0", "0"]
    assert "static frame, 9 nodes, cProfile of 10 frames (0 uniform writes in the last)" in r.stdout
    # A node moved before each frame: one block written per frame (change detection leaves only that).
    moved = next(ln for ln in r.stdout.splitlines() if ln.startswith("one node moved"))
    assert re.search(r"uniform \(writes, bytes\) per frame: \(1, \d+\)$", moved), moved
    assert "peers: not run (--no-peers)" in r.stdout


def test_bench_nodes_times_the_peers_loop_and_instanced_draw_beside_shade():
    import importlib.util

    pytest.importorskip("moderngl")
    r = shade("bench", "nodes", "--counts", "4", "--size", "32x32", "--rounds", "1", "--frames", "1",
              "--profile-nodes", "0")  # fmt: skip
    assert r.returncode == 0, r.stderr
    (row,) = [ln.split() for ln in r.stdout.splitlines() if "visible" in ln]
    sides = [name for name in ("moderngl", "pygfx") if importlib.util.find_spec(name)]
    # Per side: its loop's and its instanced draw's frame, each with shade's ratio to it.
    assert len(row) == 9 + 4 * len(sides) and all(float(x) > 0 for x in row[9:])
    assert "moderngl side: moderngl 5." in r.stdout
    # Beside the wall medians: each side's process CPU time and the paired per-round ratios, and the load.
    (cpu,) = [ln for ln in r.stdout.splitlines() if ln.lstrip().startswith("4 in view  shade cpu ")]
    figures = re.findall(r"(?:cpu|wall) (\d+\.\d+)", cpu)
    assert len(figures) == 1 + 3 * 2 * len(sides) and all(float(x) > 0 for x in figures)
    assert re.search(r"^load average \(1, 5, 15 min\) before: [\d.]+ [\d.]+ [\d.]+; after: ", r.stdout, re.M)
    # moderngl draws the same grid, light and Phong: the same pixels covered, within a level on average.
    for mode in ("loop", "instanced"):
        line = next(ln for ln in r.stdout.splitlines() if ln.startswith(f"moderngl {mode}: pixels"))
        assert "covered the same as shade's" in line and float(line.split("at most ")[1].split()[0]) < 1.0


def test_bench_frame_profile_names_where_a_frame_goes():
    r = shade("bench", "frame", "--subdivisions", "1", "--size", "32x32", "--repeats", "5", "--profile")
    assert r.returncode == 0, r.stderr
    assert "cProfile of 5 warm frames" in r.stdout
    # The renderer's own stages and the readback are in the report, counted once per frame (collecting
    # a static frame is one look at the scene's clock: too cheap to be among the costliest).
    for name in ("frame.py", "(render)", "(_encode)", "readback.py"):
        assert name in r.stdout, name
    assert " 5 " in next(ln for ln in r.stdout.splitlines() if "(render)" in ln)


def test_bench_speed_quick_prints_medians_and_cold_start():
    r = shade("bench", "speed", "--quick", "--models", "phong", "--readback", "display", "--frames", "1")
    assert r.returncode == 0, r.stderr
    rows = [ln for ln in r.stdout.splitlines() if ln.startswith("phong")]
    labels = [ln[:40].strip() for ln in rows]
    assert labels == [
        "phong 1 triangle 64x64 display",
        "phong 1,280 tris 512x512 display",
        "phong 20,480 tris 512x512 display",
    ]
    assert all(float(ln[40:50]) > 0 for ln in rows)
    cold = {ln.split("  ")[0].strip(): ln.split() for ln in r.stdout.splitlines() if ln.startswith("shade ")}
    assert set(cold) == {"shade default scene", "shade icosphere 20,480"}  # --quick: no in-line FFI run
    assert all(float(row[-1]) > 50 for row in cold.values())  # peak RSS, MiB
    assert "(median ms): Python start-up" in r.stdout and "wgpu FFI: precompiled" in r.stdout


def test_turntable_writes_numbered_frames_that_differ(tmp_path):
    r = shade("turntable", "--frames", "4", "--size", "64x32", "-o", tmp_path / "tt")
    assert r.returncode == 0, r.stderr
    frames = sorted((tmp_path / "tt").glob("frame_*.png"))
    assert [f.name for f in frames] == [f"frame_{i:04d}.png" for i in range(4)]
    a, b = (np.asarray(Image.open(f)) for f in frames[:2])
    assert (a != b).any()


def test_render_timings_name_the_stages(tmp_path):
    r = shade("render", "--size", "32x16", "--timings", "-q", "-o", tmp_path / "t.png")
    assert r.returncode == 0 and "adapter + device" in r.stderr and "first frame" in r.stderr


def test_compare_writes_a_sheet_and_prints_the_figures(tmp_path):
    out = tmp_path / "sheet.png"
    r = shade("compare", "--size", "160x80", "--zoom", "40,20,30,20", "-o", out)
    assert r.returncode == 0, r.stderr
    lines = {
        ln.split()[0]: ln for ln in r.stdout.splitlines() if ln.split() and ln.split()[0] in ("flat", "phong")
    }
    assert "RMSE" in lines["flat"] and "gradient jump" in lines["phong"]
    # The perceived difference from the exact reference: flat's facets are seen, Phong is closest.
    flip = {m: float(ln.split("FLIP ")[1].split()[0]) for m, ln in lines.items()}
    assert flip["flat"] > flip["phong"] >= 0.0
    w, h = Image.open(out).size
    assert w > 3 * 160 and h > 4 * 80  # three panels across, images + error maps + FLIP maps + zoom down


def test_error_map_option(tmp_path):
    r = shade(
        "render",
        "--size",
        "96x48",
        "--model",
        "flat",
        "-o",
        tmp_path / "r.png",
        "--error-map",
        tmp_path / "e.png",
    )
    assert r.returncode == 0, r.stderr
    assert "RMSE" in r.stdout and Image.open(tmp_path / "e.png").size == (96, 48 + 34)


def test_compare_zoom_outside_the_panel_is_an_error():
    r = shade("compare", "--size", "64x32", "--zoom", "60,20,30,20")
    assert r.returncode == 1 and "lies outside the 64x32 panel" in r.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["turntable", "--frames", "2", "-o", "/proc/shade-test/out"], "shade: error: /proc/shade-test"),
        (["bench", "speed", "--json", "/nonexistent-dir/x.json"], "does not exist"),
    ],
)
def test_unwritable_outputs_fail_up_front_in_one_line(args, message):
    r = shade(*args)
    assert r.returncode == 1 and r.stderr.startswith("shade: error: ") and message in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_cold_report_ratios_are_shade_over_the_lean_script():
    from renderer.measure import bench_cold

    def config(wall, cpu):
        return {"wall_median_s": wall, "cpu_median_s": cpu, "peak_rss_mib": 100.0, "stages_median_ms": {}}

    result = {
        "runs": 3,
        "load_average": (1.0, 1.0, 1.0),
        "configs": {
            "shade default scene": {**config(0.2, 0.3), "ffi": None},
            "moderngl lean 20,480": {**config(0.4, 0.2), "ffi": None},
        },
    }
    rows = {ln[:28].strip(): ln[28:].split() for ln in bench_cold.report(result)[2:4]}
    assert rows["shade default scene"] == ["0.200", "0.300", "0.50", "1.50", "100"]
    assert rows["moderngl lean 20,480"] == ["0.400", "0.200", "100"]


def test_several_inputs_with_folder_and_stem_patterns(tmp_path):
    import renderer as api

    spot, groups = ROOT / "meshes" / "spot.obj", ROOT / "meshes" / "groups.obj"
    out = tmp_path / "out"
    r = shade(
        "render", spot, groups, "-o", f"{out}/", "--depth-out", f"{tmp_path}/{{stem}}_d.npy",
        "--normal-out", f"{out}/", "--id-out", f"{tmp_path}/{{stem}}_id.png", "--size", "48x40",
        "--view", "200,20", "--transparent",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    for stem, path in (("spot", spot), ("groups", groups)):
        png = Image.open(out / f"{stem}.png")
        assert png.size == (48, 40) and png.mode == "RGBA"  # --transparent: alpha = coverage
        depth = np.load(tmp_path / f"{stem}_d.npy")
        normal = np.load(out / f"{stem}_normal.npy")
        ids = np.asarray(Image.open(tmp_path / f"{stem}_id.png")).astype(np.int64) - 1
        # The command line and the API agree on the same frame.
        scene = api.load(path, view=(200, 20))
        d_api, n_api, i_api = api.render(scene, (48, 40), outputs=("depth", "normal", "id"))
        np.testing.assert_array_equal(depth, d_api)
        np.testing.assert_array_equal(normal, n_api)
        np.testing.assert_array_equal(ids, i_api)
        assert (depth > 0).mean() > 0.1
        np.testing.assert_array_equal(np.asarray(png)[..., 3] == 255, depth > 0)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["render", "a.obj", "b.obj", "-o", "x.png"], "with several INPUTs, name a folder or a pattern"),
        (["render", "a.obj", "sub/a.obj", "-o", "out/"], "two INPUTs have the file name 'a'"),
        (["render", "--depth-out", "d.txt"], "a depth output is written as .npy, .exr, .png"),
        (["render", "--id-out", "i.exr"], "an id output is written as .npy, .png"),
        (["render", "--msaa", "4", "--depth-out", "d.npy"], "use --msaa 1"),
        (["render", "--normal-out", "/nonexistent-dir/n.npy"], "does not exist"),
        (["render", "-o", "y.png", "--float-out", "x.png"], "--float-out writes .npy or .exr"),
        (["render", "-o", "x.png", "--error-map", "x.png"], "-o and --error-map would write this one file"),
        (["render", "--view", "10"], "expected AZIMUTH,ELEVATION"),
        (["render", "--view", "10,95"], "elevation must be in [-90, 90]"),
        (["render", "--fov", "200"], "argument --fov: expected a number in [0.01, 179] degrees"),
        (["render", "--eye", "0,0,0", "--target", "0,0,0"], "eye and target are the same point"),
        (["render", "--up", "0,0,1", "--eye", "0,0,5"], "up is parallel"),
        (["compare", "--view", "x,y"], "expected AZIMUTH,ELEVATION"),
        (["turntable", "--fov", "0", "--frames", "2"], "argument --fov: expected a number in"),
    ],
)
def test_output_and_camera_option_errors_are_one_line(tmp_path, args, message):
    for name in ("a.obj", "sub/a.obj", "b.obj"):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_bytes((ROOT / "meshes" / "groups.obj").read_bytes())
    r = shade(*args, cwd=tmp_path)
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
    assert not list(tmp_path.glob("*.png")) and not (tmp_path / "out").exists()


ENTRY_PROBE = """
import atexit, os, sys
seen = {}
class Watch:  # notes OPENBLAS_NUM_THREADS at the moment NumPy is first imported (when OpenBLAS reads it)
    def find_spec(self, name, path=None, target=None):
        if name == "numpy" and not seen:
            seen["numpy"] = os.environ.get("OPENBLAS_NUM_THREADS")
sys.meta_path.insert(0, Watch())
sys.argv = ["shade", "render", "--size", "16x8", "-o", sys.argv[1]]
atexit.register(lambda: print("atexit ran, OPENBLAS_NUM_THREADS when NumPy came:", seen.get("numpy")))
from renderer.app.start import main
main()
"""


@pytest.mark.parametrize(("env", "threads"), [({}, "1"), ({"OPENBLAS_NUM_THREADS": "3"}, "3")])
def test_the_console_entry_flushes_runs_atexit_and_leaves_blas_threads_to_the_user(tmp_path, env, threads):
    """It ends with os._exit: what it prints, its atexit handlers and its PNG must all be complete; and it
    chose OpenBLAS's thread count before NumPy was imported, unless the user had."""
    out = tmp_path / "e.png"
    environment = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    r = subprocess.run(
        [sys.executable, "-c", ENTRY_PROBE, str(out)],
        capture_output=True,
        text=True,
        env={**environment, **env},
    )
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith(f"{out}: 16x8, ")
    assert lines[1] == f"atexit ran, OPENBLAS_NUM_THREADS when NumPy came: {threads}"
    assert np.asarray(Image.open(out)).shape == (8, 16, 3)


def test_an_eye_moved_far_away_still_sees_the_mesh(tmp_path):
    # --eye keeps the framing's target; the near/far planes chosen for the framing's own eye used to cut
    # the whole mesh away (rc 0, an empty image). They are widened to hold the bounds instead.
    from renderer.app.cli import main

    for eye in ("0,0,10", "0,0,25"):  # far and farther than the framing put it
        out = tmp_path / f"ids_{eye}.npy"
        rc = main(["render", str(MESHES / "spot.obj"), "--size", "32x32", "--eye", eye, "-o",
                   str(tmp_path / "x.png"), "--id-out", str(out), "-q"])  # fmt: skip
        assert rc == 0
        assert (np.load(out) >= 0).any(), eye


def test_the_png_is_the_same_whatever_else_is_asked_for(tmp_path):
    # A PNG-only render takes the GPU's 8-bit sRGB path; asking for --float-out or depth too must not
    # change the PNG (it used to come from the CPU conversion then: ~6 % of pixels one level off).
    from renderer.app.cli import main

    spot = str(MESHES / "spot.obj")
    assert main(["render", spot, "--size", "64x64", "-o", str(tmp_path / "a.png"), "-q"]) == 0
    assert main(["render", spot, "--size", "64x64", "-o", str(tmp_path / "b.png"), "--float-out",
                 str(tmp_path / "f.npy"), "--depth-out", str(tmp_path / "d.npy"), "-q"]) == 0  # fmt: skip
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    assert np.load(tmp_path / "f.npy").shape == (64, 64, 4)
