"""The pinhole camera: where it is, where it looks, and its perspective projection (float64)."""

from dataclasses import dataclass

import numpy as np

from renderer.scene import transforms


@dataclass
class Camera:
    eye: tuple[float, float, float] = (0.0, 0.0, 4.0)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov_y: float = 40.0  # vertical field of view, degrees
    near: float = 0.1
    far: float = 100.0

    def view_from_world(self) -> np.ndarray:
        return transforms.look_at(self.eye, self.target, self.up)

    def clip_from_view(self, aspect: float, reversed_z: bool = True) -> np.ndarray:
        project = transforms.perspective_reversed_z if reversed_z else transforms.perspective_standard_z
        return project(self.fov_y, aspect, self.near, self.far)

    def clip_from_world(self, aspect: float, reversed_z: bool = True) -> np.ndarray:
        return self.clip_from_view(aspect, reversed_z) @ self.view_from_world()

    def clip_from_rel(self, aspect: float, reversed_z: bool = True) -> np.ndarray:
        """Projection of *eye-relative* world space (world minus eye): the rotation part of the view only.

        The GPU works in this space: positions arrive relative to the eye (wgsl/bindings.wgsl forms the
        difference from float32 high + low parts), so a scene far from the origin keeps full float32
        precision near the camera.
        """
        view_from_rel = self.view_from_world() @ transforms.translate(self.eye)
        return self.clip_from_view(aspect, reversed_z) @ view_from_rel
