"""``shade turntable``: N frames of a scene with the camera orbiting its target, written as PNGs.

Encoding and writing frame i (Pillow's zlib releases the GIL) runs on a worker thread while frame i+1
renders, so the CPU cores llvmpipe does not use are not idle. Frames are numbered, and each is written
atomically: an interrupted run leaves only whole frames.
"""

import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from renderer.io import image_io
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
    from renderer.gpu.offscreen_render import render_array

    out_dir.mkdir(parents=True, exist_ok=True)
    start_camera = scene.camera
    pending = []
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=1) as pool:
        for i in range(frames):
            scene.camera = orbit(start_camera, 360.0 * i / frames, 0.0)
            image = render_array(scene, size, model=model)
            path = out_dir / f"frame_{i:04d}.png"
            if overlap:
                pending.append(pool.submit(image_io.save_png, path, image))
                if len(pending) > 2:  # bounded: at most two frames waiting, memory stays flat
                    pending.pop(0).result()
            else:
                image_io.save_png(path, image)
            progress(f"frame {i + 1}/{frames}")
        for f in pending:
            f.result()
    scene.camera = start_camera
    return frames / (time.perf_counter() - t0)
