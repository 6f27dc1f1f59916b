"""The cold-start comparison compares equal work: the lean moderngl script draws what shade draws."""

import importlib.util
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT
from PIL import Image

from renderer.gpu.offscreen_render import render_array
from renderer.io.image_io import to_8bit
from renderer.io.scene_file import load_scene_file
from renderer.measure import bench_cold


@pytest.mark.skipif(importlib.util.find_spec("moderngl") is None, reason="pip install -e '.[peers]'")
def test_the_lean_script_renders_shades_icosphere_scene(tmp_path):
    scene_path = tmp_path / "icosphere.toml"
    scene_path.write_text(bench_cold.ICOSPHERE_TOML)
    ours = to_8bit(render_array(load_scene_file(scene_path))).astype(int)
    out = tmp_path / "lean.png"
    cmd = [
        sys.executable,
        str(bench_cold.LEAN),
        str(out),
        str(bench_cold.SUBDIVISIONS),
        *map(str, bench_cold.SIZE),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if r.returncode != 0 and "egl" in r.stderr.lower():
        pytest.skip(f"no EGL for moderngl here: {r.stderr.strip().splitlines()[-1]}")
    assert r.returncode == 0, r.stderr
    lean = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert lean.shape == ours.shape == (bench_cold.SIZE[1], bench_cold.SIZE[0], 3)
    diff = np.abs(lean - ours).max(axis=2)
    covered = (ours > 0).any(axis=2)
    assert 0.5 < covered.mean() < 0.8  # the sphere fills most of the frame in both
    # Two rasterizers and two sRGB encodings (float32 in a shader, NumPy here): edge pixels and ±1 level.
    assert (diff > 3).mean() < 0.005 and np.percentile(diff[covered], 99) <= 1


def test_a_failing_child_is_the_commands_one_line(tmp_path):
    """A cold start whose child failed raised a RuntimeError (a traceback echoing the child's script)
    naming the shade child's exit report instead of its error; now a ShadeError with the child's line."""
    from renderer.errors import ShadeError

    shade = [sys.executable, "-c", bench_cold._SHADE_CHILD, "render", "--size", "8x8", "-o", str(tmp_path)]
    with pytest.raises(ShadeError) as failed:
        bench_cold._run([*shade, "--model", "none"], dict(os.environ, PYTHONPATH=str(ROOT)))
    message = str(failed.value)
    assert message.startswith("cold start: shade render ended 2: ") and "\n" not in message, message
    assert "cold-child" not in message and "--model" in message, message
    script = tmp_path / "fails.py"
    script.write_text("import sys\nprint('one', file=sys.stderr)\nsys.exit('the last line')\n")
    with pytest.raises(ShadeError, match=r"^cold start: fails.py ended 1: the last line$"):
        bench_cold._run([sys.executable, str(script)], dict(os.environ))
