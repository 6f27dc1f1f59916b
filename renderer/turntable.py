"""``shade turntable``: N frames of a scene with the camera orbiting its target, written as PNGs.

Encoding and writing frame i (Pillow's zlib releases the GIL) runs on a worker thread while frame i+1
renders, so the CPU cores llvmpipe does not use are not idle. Frames are numbered, and each is written
atomically: an interrupted run leaves only whole frames.
"""

import math
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from renderer import image_io
from renderer.camera import Camera
from renderer.scene import Scene


def orbit(camera: Camera, angle_degrees: float) -> Camera:
    """The camera turned about the target's vertical axis (world +Y) by the angle."""
    eye, target = np.asarray(camera.eye, float), np.asarray(camera.target, float)
    a = math.radians(angle_degrees)
    d = eye - target
    rotated = np.array(
        [d[0] * math.cos(a) + d[2] * math.sin(a), d[1], -d[0] * math.sin(a) + d[2] * math.cos(a)]
    )
    return Camera(tuple(target + rotated), camera.target, camera.up, camera.fov_y, camera.near, camera.far)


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
    from renderer.offscreen_render import render_array

    out_dir.mkdir(parents=True, exist_ok=True)
    start_camera = scene.camera
    pending = []
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=1) as pool:
        for i in range(frames):
            scene.camera = orbit(start_camera, 360.0 * i / frames)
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
