"""``shade turntable``: N frames of a scene with the camera orbiting its target, written as PNGs.

The frames go through the multi-view path (renderer/gpu/views.py): many views drawn per submit into the
8-bit sRGB display target (the GPU clamps and encodes; 4 bytes a pixel come back instead of 16), the next
batch submitted before this one is read back, and the PNG encoding and writing (zlib releases the GIL)
done by a small pool of threads while later frames render. Each frame is byte-identical to ``shade
render`` of its camera, and each is written atomically: an interrupted run leaves only whole frames.
Memory stays flat however many frames: a bounded number of batches and PNGs are in flight.
"""

import time
from dataclasses import replace
from pathlib import Path

from renderer.errors import ShadeError
from renderer.io.image_io import PNG_WORKERS, PngWriter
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
    batch: int | None = None,
    workers: int = PNG_WORKERS,
    png_nice: int = 0,
) -> float:
    """Render and write the frames; returns frames per second (wall clock, writing included). ``batch``:
    views per submit (default: the multi-view path's); ``workers``: PNG threads; ``png_nice``: how much
    lower their priority is (``PngWriter``'s ``nice``)."""
    from renderer.gpu.offscreen import non_finite_pixels
    from renderer.gpu.views import DEFAULT_BATCH, render_views

    out_dir.mkdir(parents=True, exist_ok=True)
    start = scene.camera
    scenes = (replace(scene, camera=orbit(start, 360.0 * i / frames, 0.0)) for i in range(frames))
    t0 = time.perf_counter()
    with PngWriter(overlap, workers, png_nice) as writer:
        images = render_views(scenes, size, model, display=True, batch=min(batch or DEFAULT_BATCH, frames))
        for i, image in enumerate(images):
            if bad := non_finite_pixels(image):
                raise ShadeError(f"frame {i}: the rendered image has {bad} non-finite pixels; not written")
            writer.write(out_dir / f"frame_{i:04d}.png", image)
            progress(f"frame {i + 1}/{frames}")
    return frames / (time.perf_counter() - t0)
