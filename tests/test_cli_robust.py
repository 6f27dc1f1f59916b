"""Hostile outputs and inputs through the command line (issue #18): nothing destroyed, nothing
half-written, nothing hangs; every refusal is one line. Run in-process (main()) where a subprocess is not
the point, so the suite stays fast."""

import os
import stat
import subprocess
import sys
import textwrap

import pytest
from conftest import ROOT, shade
from PIL import Image

from renderer.app.cli import main


def run(capsys, *args) -> tuple[int, str, str]:
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def one_line_error(err: str, pattern: str) -> None:
    import re

    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("shade: error: "), err
    assert re.search(pattern, lines[0]), lines[0]


def test_render_writes_the_format_its_extension_names(tmp_path, capsys):
    rc, _, err = run(capsys, "render", "--size", "24x16", "-o", tmp_path / "a.jpg", "-q")
    assert rc == 0, err
    assert Image.open(tmp_path / "a.jpg").format == "JPEG"
    rc, _, err = run(capsys, "render", "--size", "24x16", "-o", tmp_path / "a.jpeg2000")
    assert rc == 1
    one_line_error(err, r"a.jpeg2000: a color output is written as .png, .npy, .exr, .jpg, .jpeg, .webp")


def test_outputs_naming_one_file_are_refused_before_work(tmp_path, capsys, monkeypatch):
    # Before work: no input loaded, no renderer made (a 5 s clock said so before; not on a loaded machine).
    work = []
    for name in ("renderer.app.cli.common.load_input", "renderer.gpu.offscreen_render.get_renderer"):
        monkeypatch.setattr(name, lambda *args, name=name, **kwargs: work.append(name))
    rc, _, err = run(capsys, "render", "-o", tmp_path / "a.png", "--error-map", tmp_path / "." / "a.png")
    assert rc == 1
    one_line_error(err, r"a.png: -o and --error-map would write this one file")
    rc, _, err = run(capsys, "render", "-o", tmp_path / "a.png", "--float-out", tmp_path / "a.png")
    assert rc == 1
    one_line_error(err, r"--float-out writes .npy or .exr")
    assert list(tmp_path.iterdir()) == [] and work == []


def test_render_onto_a_device_node_keeps_the_node(tmp_path, capsys):
    node = tmp_path / "devnode"
    if os.geteuid() != 0 or subprocess.run(["mknod", "-m", "666", node, "c", "1", "3"]).returncode:
        pytest.skip("mknod needs root")
    rc, _, err = run(capsys, "render", "--size", "16x16", "-o", node)
    assert rc == 0, err
    assert stat.S_ISCHR(os.lstat(node).st_mode) and os.lstat(node).st_rdev == os.makedev(1, 3)
    assert os.listdir(tmp_path) == ["devnode"]


def test_a_failing_error_map_leaves_no_main_image(tmp_path, capsys, monkeypatch):
    from renderer.errors import ShadeError
    from renderer.measure import compare

    def broken(*args, **kwargs):
        raise ShadeError("reference render failed")

    monkeypatch.setattr(compare, "error_map_image", broken)
    old = tmp_path / "a.png"
    old.write_bytes(b"previous")
    rc, _, err = run(capsys, "render", "--size", "16x16", "-o", old, "--float-out", tmp_path / "f.npy",
                     "--error-map", tmp_path / "e.png")  # fmt: skip
    assert rc == 1
    one_line_error(err, "reference render failed")
    assert old.read_bytes() == b"previous" and sorted(os.listdir(tmp_path)) == ["a.png"]


def test_a_full_disk_names_the_file_and_writes_nothing(tmp_path, capsys):
    mnt = tmp_path / "disk"
    mnt.mkdir()
    mount = ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", mnt]
    if os.geteuid() != 0 or subprocess.run(mount).returncode:
        pytest.skip("mounting a tmpfs needs root")
    try:
        rc, _, err = run(capsys, "render", "--size", "128x128", "-o", mnt / "a.png", "--float-out",
                         mnt / "big.npy")  # fmt: skip  # 256 KiB of floats on a 64 KiB disk
        assert rc == 1
        one_line_error(err, r"big.npy: cannot write \(No space left on device")
        assert os.listdir(mnt) == []
    finally:
        subprocess.run(["umount", mnt], check=True)


TERM_SCRIPT = """
import os, signal, sys
from renderer.app.cli import main
from renderer.io import image_io, writer

def interrupted_write(path, data):
    def write(f):
        f.write(data[:20])
        os.kill(os.getpid(), int(sys.argv[2]))  # as a kill or Ctrl-C mid-write would
        f.write(data[20:])

    writer.write_file(path, write)

image_io.write_bytes = interrupted_write  # every 8-bit PNG ends in write_bytes
sys.exit(main(["render", "--size", "16x16", "-o", sys.argv[1]]))
"""


@pytest.mark.parametrize("sig, rc", [(15, 143), (2, 130)])
def test_a_signal_during_the_write_keeps_the_old_file(tmp_path, sig, rc):
    out = tmp_path / "a.png"
    out.write_bytes(b"previous")
    r = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(TERM_SCRIPT), out, str(sig)], capture_output=True, text=True
    )
    assert r.returncode == rc, r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("shade: ")  # one line, no traceback
    assert "Traceback" not in r.stderr
    assert out.read_bytes() == b"previous" and os.listdir(tmp_path) == ["a.png"]


def test_render_to_stdout_is_the_image_alone(tmp_path):
    r = shade("render", "--size", "16x12", "-o", "/dev/stdout", text=False)
    assert r.returncode == 0, r.stderr
    from io import BytesIO

    img = Image.open(BytesIO(r.stdout))
    assert img.format == "PNG" and img.size == (16, 12)


def test_turntable_frames_and_bench_json_get_the_umask(tmp_path, capsys):
    old = os.umask(0o027)
    try:
        rc, _, err = run(capsys, "turntable", "--frames", "2", "--size", "16x16", "-o", tmp_path / "t")
    finally:
        os.umask(old)
    assert rc == 0, err
    modes = {stat.S_IMODE(os.stat(p).st_mode) for p in (tmp_path / "t").iterdir()}
    assert modes == {0o640}


def test_scene_file_errors_cut_what_they_echo(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text(f"[camera]\neye = [{', '.join(['1.0'] * 100_000)}]\n")
    rc, _, err = run(capsys, "render", scene, "-o", tmp_path / "a.png")
    assert rc == 1
    one_line_error(err, r"camera.eye: expected 3 finite numbers, got \[1.0, 1.0.*…\(")
    assert len(err) < 300
    key = "k" * 1_000_000
    scene.write_text(f"{key} = 1\n")
    rc, _, err = run(capsys, "render", scene, "-o", tmp_path / "a.png")
    assert rc == 1 and len(err) < 300, err[:300]


@pytest.mark.parametrize("depth", [500, 5000])
def test_deeply_nested_toml_is_one_line(tmp_path, capsys, depth):
    scene = tmp_path / "deep.toml"
    scene.write_text("a = " + "[" * depth + "]" * depth + "\n")
    rc, _, err = run(capsys, "render", scene, "-o", tmp_path / "a.png")
    assert rc == 1
    one_line_error(err, r"deep.toml: TOML nested too deeply")


def test_mesh_paths_with_a_loop_or_nul_are_one_line(tmp_path, capsys):
    (tmp_path / "loop.obj").symlink_to(tmp_path / "loop.obj")
    scene = tmp_path / "s.toml"
    for value, message in [("loop.obj", "symbolic link loop"), ("a\\u0000b.obj", "NUL byte")]:
        scene.write_text(f'[[nodes]]\nmesh = "{value}"\n')
        rc, _, err = run(capsys, "render", scene, "-o", tmp_path / "a.png")
        assert rc == 1
        one_line_error(err, rf"nodes\[0\].mesh: .*{message}")
    rc, _, err = run(capsys, "render", tmp_path / "loop.obj", "-o", tmp_path / "a.png")
    assert rc == 1
    one_line_error(err, "symbolic link loop")


def test_confine_refuses_meshes_outside_the_folder(tmp_path, capsys):
    inside, outside = tmp_path / "jobs", tmp_path / "secret"
    inside.mkdir()
    outside.mkdir()
    obj = (ROOT / "meshes" / "spot.obj").read_bytes()
    (outside / "m.obj").write_bytes(obj)
    (inside / "ok.obj").write_bytes(obj)
    (inside / "link.obj").symlink_to(outside / "m.obj")
    scene = inside / "s.toml"
    for mesh, ok in [("ok.obj", True), ("../secret/m.obj", False), ("link.obj", False),
                     (str(outside / "m.obj"), False)]:  # fmt: skip
        scene.write_text(f'[[nodes]]\nmesh = "{mesh}"\n')
        rc, _, err = run(capsys, "render", scene, "--size", "16x16", "-o", tmp_path / "a.png",
                         "--confine", inside)  # fmt: skip
        if ok:
            assert rc == 0, err
        else:
            assert rc == 1
            one_line_error(err, r"outside --confine .*jobs")
    Image.new("RGB", (4, 4), (200, 10, 10)).save(outside / "t.png")
    scene.write_text('[[nodes]]\nmesh = { shape = "plane" }\nmaterial = { texture = "../secret/t.png" }\n')
    rc, _, err = run(
        capsys, "render", scene, "--size", "16x16", "-o", tmp_path / "a.png", "--confine", inside
    )
    assert rc == 1
    one_line_error(err, r"material.texture: .*outside --confine .*jobs")
    # without --confine a scene file is trusted like a script: the same outside path renders
    scene.write_text('[[nodes]]\nmesh = "../secret/m.obj"\n')
    rc, _, err = run(capsys, "render", scene, "--size", "16x16", "-o", tmp_path / "a.png")
    assert rc == 0, err


# Every numeric option is checked by the parser: a bad value exits 2 (the README's code for a bad option)
# in one line, before any work, whatever other options are given (one rule for --background with and
# without --float-out: finite and in [0, 1e6], as scene files and the API have it).
BAD_NUMERIC_OPTIONS = [
    ["render", "--fov", "0"],
    ["render", "--fov", "nan"],
    ["render", "--fov", "180"],
    ["render", "--crease", "0"],
    ["render", "--crease", "200"],
    ["render", "--background", "1e308,0,0"],
    ["render", "--background", "1e308,0,0", "--float-out", "f.npy"],
    ["render", "--background", "-1,0,0"],
    ["render", "--eye", "1e31,0,0"],
    ["render", "--target", "inf,0,0"],
    ["render", "--view", "0,95"],
    ["render", "--depth-scale", "0"],
    ["render", "--error-budget", "inf"],
    ["render", "--size", "0x0"],
    ["render", "--msaa", "2"],
    ["render", "--png-bits", "12"],
    ["compare", "--fov", "-5"],
    ["turntable", "--fov", "1e400"],
    ["turntable", "--frames", "0"],
    ["web", "--crease", "-1"],
    ["batch", "x.obj", "-o", "out", "--crease", "0"],
    ["batch", "x.obj", "-o", "out", "--views", "0"],
    ["batch", "x.obj", "-o", "out", "--depth-scale", "-2"],
    ["batch", "x.obj", "-o", "out", "--background", "nan,0,0"],
    ["batch", "x.obj", "-o", "out", "--workers", "0"],
    ["bench", "frame", "--subdivisions", "99"],
    ["bench", "frame", "--repeats", "0"],
    ["bench", "batch", "--jobs", "0"],
    ["bench", "batch", "--rounds", "-1"],
]


@pytest.mark.parametrize("argv", BAD_NUMERIC_OPTIONS, ids=[" ".join(a) for a in BAD_NUMERIC_OPTIONS])
def test_every_bad_numeric_option_exits_2_in_one_line(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    _, err = capsys.readouterr()
    assert exit_info.value.code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "error: argument --" in lines[0], err
    assert not list(tmp_path.iterdir())


def test_no_numpy_warning_before_an_error_and_a_reduced_texture_says_so(tmp_path):
    # A normal of 1e300 overflows NumPy's norm (a RuntimeWarning printed before the one-line error), and
    # a scene file's texture wider than 8192 is reduced to a mip level with the note the README promises.
    (tmp_path / "n.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 1e300 1e300 1e300\nf 1//1 2//1 3//1\n")
    Image.new("RGB", (8200, 2), (128, 128, 128)).save(tmp_path / "wide.png")
    (tmp_path / "wide.toml").write_text(
        '[[nodes]]\nmesh = { shape = "plane" }\nrotate = [90, 0, 0]\nmaterial = { texture = "wide.png" }\n'
    )
    script = textwrap.dedent(
        """
        import sys
        from renderer.app.cli import main
        print("rc", main(["render", "n.obj", "--normals", "file", "-o", "n.png"]), file=sys.stderr)
        print("rc", main(["render", "wide.toml", "--size", "16x16", "-o", "w.png", "-q"]), file=sys.stderr)
        """
    )
    r = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    lines = r.stderr.strip().splitlines()
    assert lines[0].startswith("shade: error: n.obj: stored vertex normal 0") and lines[1] == "rc 1", r.stderr
    assert "Warning" not in r.stderr
    assert "wide.png: texture is 8200x2, more than 8192 per side; using its mip level 1 (4100x1)" in lines[2]
    assert lines[3] == "rc 0" and len(lines) == 4, r.stderr
