"""``shade turntable``: N frames of a scene with the camera orbiting its target, written as PNGs.

Each frame is drawn into the 8-bit sRGB display target (the GPU clamps and encodes; 4 bytes a pixel come
back instead of 16), and encoding and writing frame i (Pillow's zlib releases the GIL) runs on a worker
thread while frame i+1 renders, so the CPU cores llvmpipe does not use are not idle. Frames are numbered,
and each is written atomically: an interrupted run leaves only whole frames.
"""

import time
from pathlib import Path

from renderer.io.image_io import PngWriter
from renderer.scene.orbit import orbit
from renderer.scene.scene import Scene


def turntable(
    scene: Scene,
    out_dir: Path,
    frames: int,
    size,
    model=None,
    overlap: bool = True,
    progress=lambda msg: None,
) -> float:
    """Render and write the frames; returns frames per second (wall clock, writing included)."""
    from renderer.gpu.offscreen_render import render_display

    out_dir.mkdir(parents=True, exist_ok=True)
    start_camera = scene.camera
    t0 = time.perf_counter()
    try:
        with PngWriter(overlap) as writer:
            for i in range(frames):
                scene.camera = orbit(start_camera, 360.0 * i / frames, 0.0)
                writer.write(out_dir / f"frame_{i:04d}.png", render_display(scene, size, model=model))
                progress(f"frame {i + 1}/{frames}")
    finally:
        scene.camera = start_camera
    return frames / (time.perf_counter() - t0)
