"""The camera: where it is, where it looks, and how it projects (float64). No GPU.

Three projections, one placement:

- ``perspective`` from ``fov_y`` (vertical field of view, degrees; aspect = width / height);
- ``perspective`` from OpenCV intrinsics ``fx, fy, cx, cy`` in pixels (``u = fx·X/Z + cx``, u = 0 at the
  centre of the leftmost pixel column) for an image of ``intrinsics_size`` pixels; rendering at another
  size scales them with the image, so the view stays the same;
- ``orthographic`` with ``ortho_height``, the full height of the view in world units.

The placement is ``eye``, ``target`` and ``up`` (``look_at``); a calibration's 4×4 ``camera_from_world``
pose (OpenCV axes: x right, y down, z forward) is turned into the same three by :meth:`Camera.from_pose`
(``view_from_world = diag(1, −1, −1, 1) @ camera_from_world``), so orbiting, framing and camera-relative
rendering work the same for every camera.
"""

import math
import weakref
from dataclasses import InitVar, dataclass

import numpy as np

from renderer.errors import ShadeError
from renderer.scene import checks, transforms
from renderer.scene.versions import Tracked, born

PROJECTIONS = ("perspective", "orthographic")


def _short(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def vector(value, what: str, n: int = 3) -> np.ndarray:
    """``value`` as n finite float64s, else a one-line ShadeError naming ``what``."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        array = None
    if array is None or array.shape != (n,) or not np.isfinite(array).all():
        raise ShadeError(f"{what}: expected {n} finite numbers, got {_short(value)}")
    return array


def _check_projection(projection: str) -> None:
    if projection not in PROJECTIONS:
        raise ShadeError(f"camera: unknown projection {projection!r}; choose {' or '.join(PROJECTIONS)}")


_DEFAULT_PLACEMENT = {"eye": (0.0, 0.0, 4.0), "target": (0.0, 0.0, 0.0), "up": (0.0, 1.0, 0.0)}
# Each camera's view_from_world by id, with its rev (renderer/scene/versions.py: any field set moves it;
# arrays are stored read-only) and a weak reference (an id is reused once its camera is gone). Bounded:
# a sweep of many cameras clears it now and then.
_VIEWS: dict[int, tuple] = {}
_VIEWS_KEPT = 1024


@dataclass
class Camera(Tracked):
    """A camera: ``eye``/``target``/``up`` place it (or :meth:`from_pose` from a calibration), and one of
    ``fov_y`` (degrees, vertical), the OpenCV intrinsics ``fx, fy, cx, cy`` (pixels of an image of
    ``intrinsics_size``; None: of whatever size is rendered) or ``projection="orthographic"`` with
    ``ortho_height`` (world units) projects it; ``near`` and ``far`` bound it. Call :meth:`validate` to
    check it (``shade.render`` does)."""

    eye: tuple[float, float, float] = _DEFAULT_PLACEMENT["eye"]
    target: tuple[float, float, float] = _DEFAULT_PLACEMENT["target"]
    up: tuple[float, float, float] = _DEFAULT_PLACEMENT["up"]
    fov_y: float = 40.0  # vertical field of view, degrees (perspective without intrinsics)
    near: float = 0.1
    far: float = 100.0
    projection: str = "perspective"  # or "orthographic"
    ortho_height: float = 2.0  # orthographic: the view's full height, world units
    # OpenCV intrinsics in pixels of an image ``intrinsics_size`` (W, H); None: use fov_y.
    fx: float | None = None
    fy: float | None = None
    cx: float | None = None
    cy: float | None = None
    intrinsics_size: tuple[int, int] | None = None
    # What a scene file's [camera] also accepts: a calibration's pose instead of eye/target/up
    # (``Camera(camera_from_world=M, fx=…)``, the same as ``Camera.from_pose(M, fx=…)``). Not a field:
    # the camera keeps the eye/target/up it becomes.
    camera_from_world: InitVar[object] = None

    def __post_init__(self, camera_from_world) -> None:
        if camera_from_world is not None:
            self._place(camera_from_world)
        born(self)

    def _place(self, camera_from_world) -> None:
        placed = [k for k in ("eye", "target", "up") if getattr(self, k) != _DEFAULT_PLACEMENT[k]]
        if placed:
            raise ShadeError(
                f"camera: give either eye/target/up or camera_from_world, not both ({placed[0]})"
            )
        pose = Camera.from_pose(camera_from_world)
        self.eye, self.target, self.up = pose.eye, pose.target, pose.up

    @classmethod
    def from_pose(cls, camera_from_world, **kwargs) -> "Camera":
        """A camera placed by an OpenCV ``camera_from_world`` (rigid 4×4: x right, y down, z forward).

        The eye is the camera centre ``−Rᵀt``, up is −y of the camera, and the target lies on the optical
        axis at the depth of the world origin (1 unit ahead when the origin is behind the camera): what
        orbiting turns about. ``view_from_world()`` then equals ``diag(1, −1, −1, 1) @ camera_from_world``
        to rounding (about 1e-16)."""
        m = transforms.check_pose(camera_from_world)
        r, t = m[:3, :3], m[:3, 3]
        eye = -r.T @ t
        forward, down = r[2], r[1]  # the camera's z and y axes in world coordinates
        ahead = float(np.dot(-eye, forward))
        target = eye + forward * (ahead if ahead > 1e-9 * max(1.0, np.linalg.norm(eye)) else 1.0)
        return cls(eye=tuple(eye), target=tuple(target), up=tuple(-down), **kwargs)

    @property
    def has_intrinsics(self) -> bool:
        return any(v is not None for v in (self.fx, self.fy, self.cx, self.cy))

    def validate(self) -> None:
        """Fail now, naming the camera's problem, rather than at the first frame."""
        for name in ("eye", "target", "up"):
            checks.vector(getattr(self, name), f"camera.{name}")
        for name in ("fov_y", "near", "far", "ortho_height", "fx", "fy", "cx", "cy"):
            value = getattr(self, name, None)
            if value is not None or name in ("fov_y", "near", "far", "ortho_height"):
                checks.number(value, f"camera.{name}", -checks.COORD_MAX, checks.COORD_MAX)
        size = self.intrinsics_size
        if size is not None:
            checks.size(size, "camera.intrinsics_size")
        _check_projection(self.projection)
        if self.has_intrinsics:
            if any(v is None for v in (self.fx, self.fy, self.cx, self.cy)):
                raise ShadeError("camera: intrinsics need all four of fx, fy, cx, cy")
            if self.projection == "orthographic":
                raise ShadeError("camera: fx, fy, cx, cy describe a perspective camera, not orthographic")
        self._remember(transforms.look_at(self.eye, self.target, self.up))  # worked out anew: checked
        self.clip_from_view(1.0, size=self.intrinsics_size or (1, 1))

    def view_from_world(self) -> np.ndarray:
        """``look_at(eye, target, up)`` (a new array each call). Worked out once per camera and state:
        a frame asks for it three times (the check, the projection, the forward direction), at 0.1 ms
        each on a loaded machine, which was a tenth of a multi-view frame's Python."""
        entry = _VIEWS.get(id(self))
        if entry is not None and entry[0]() is self and entry[1] == self._rev:
            return entry[2].copy()
        return self._remember(transforms.look_at(self.eye, self.target, self.up)).copy()

    def _remember(self, view_from_world: np.ndarray) -> np.ndarray:
        if len(_VIEWS) >= _VIEWS_KEPT:
            _VIEWS.clear()
        _VIEWS[id(self)] = (weakref.ref(self), self._rev, view_from_world)
        return view_from_world

    def forward(self) -> np.ndarray:
        """The unit viewing direction in world space (view −Z)."""
        return -self.view_from_world()[2, :3]

    def _intrinsics_for(self, size: tuple[int, int]) -> tuple[float, float, float, float]:
        """fx, fy, cx, cy for an image of ``size``: scaled from ``intrinsics_size`` when it differs."""
        w, h = size
        w0, h0 = self.intrinsics_size or size
        sx, sy = w / w0, h / h0
        return self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5

    def clip_from_view(
        self, aspect: float, reversed_z: bool = True, size: tuple[int, int] | None = None
    ) -> np.ndarray:
        """The projection for a view of ``aspect`` = width / height; intrinsics also need the ``size`` in
        pixels (the renderer passes its viewport's)."""
        if self.has_intrinsics:
            if size is None:
                raise ShadeError("camera: a camera with intrinsics needs the image size in pixels")
            if self.fx is None or self.fy is None or self.cx is None or self.cy is None:
                raise ShadeError("camera: intrinsics need all four of fx, fy, cx, cy")
            m = transforms.intrinsics_reversed_z(*self._intrinsics_for(size), size, self.near, self.far)
            if not reversed_z:
                m[2, 2] = -self.far / (self.far - self.near)
                m[2, 3] = -self.near * self.far / (self.far - self.near)
            return m
        if self.projection == "orthographic":
            project = transforms.orthographic_reversed_z if reversed_z else transforms.orthographic_standard_z
            return project(self.ortho_height, aspect, self.near, self.far)
        _check_projection(self.projection)
        project = transforms.perspective_reversed_z if reversed_z else transforms.perspective_standard_z
        return project(self.fov_y, aspect, self.near, self.far)

    def clip_from_world(
        self, aspect: float, reversed_z: bool = True, size: tuple[int, int] | None = None
    ) -> np.ndarray:
        return self.clip_from_view(aspect, reversed_z, size) @ self.view_from_world()

    def clip_from_rel(
        self, aspect: float, reversed_z: bool = True, size: tuple[int, int] | None = None
    ) -> np.ndarray:
        """Projection of *eye-relative* world space (world minus eye): the rotation part of the view only.

        The GPU works in this space: positions arrive relative to the eye (wgsl/bindings.wgsl forms the
        difference from float32 high + low parts), so a scene far from the origin keeps full float32
        precision near the camera.
        """
        view_from_rel = self.view_from_world() @ transforms.translate(self.eye)
        return self.clip_from_view(aspect, reversed_z, size) @ view_from_rel

    def project(self, points, size: tuple[int, int]) -> np.ndarray:
        """World points (n, 3) → pixel coordinates (n, 2) with (0, 0) the centre of the top-left pixel
        (float64, through the same matrices the GPU gets)."""
        w, h = size
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        clip = np.concatenate([p, np.ones((len(p), 1))], axis=1) @ self.clip_from_world(w / h, size=size).T
        ndc = clip[:, :2] / clip[:, 3:4]
        return np.stack([(ndc[:, 0] + 1.0) / 2.0 * w - 0.5, (1.0 - ndc[:, 1]) / 2.0 * h - 0.5], axis=1)


def view_direction(azimuth_degrees: float, elevation_degrees: float) -> tuple[np.ndarray, np.ndarray]:
    """(unit direction from the target to the eye, the matching up) for ``--view AZ,EL``: azimuth about +Y
    from +Z toward +X, elevation up from the XZ plane. The up is the world +Y made perpendicular to the
    direction, written so it stays defined looking straight down or up (elevation ±90°)."""
    if not (math.isfinite(azimuth_degrees) and math.isfinite(elevation_degrees)):
        raise ShadeError("--view: azimuth and elevation must be finite")
    if not -90.0 <= elevation_degrees <= 90.0:
        raise ShadeError(f"--view: elevation must be in [-90, 90] degrees, got {elevation_degrees:g}")
    az, el = math.radians(azimuth_degrees), math.radians(elevation_degrees)
    direction = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
    up = np.array([-math.sin(az) * math.sin(el), math.cos(el), -math.cos(az) * math.sin(el)])
    return direction, up


def widened(camera: Camera, from_aspect: float, to_aspect: float) -> Camera:
    """The camera that shows in a narrower view (``to_aspect`` = width / height) at least the width
    ``camera`` shows at ``from_aspect``: a perspective camera moves back along its view (same field of
    view, so the same perspective), an orthographic one gets a taller ``ortho_height``. A camera with
    intrinsics, or a view that is not narrower, is returned as it is. Side by side panels use it, so a
    third of the window shows the whole scene instead of cutting it at the panel's borders."""
    from dataclasses import replace

    k = from_aspect / to_aspect
    if k <= 1.0 or camera.has_intrinsics:
        return camera
    if camera.projection == "orthographic":
        return replace(camera, ortho_height=camera.ortho_height * k)
    eye, target = np.asarray(camera.eye, dtype=np.float64), np.asarray(camera.target, dtype=np.float64)
    return replace(camera, eye=tuple(target + (eye - target) * k), far=camera.far * k)


def _extent_k(camera: "Camera", centres: np.ndarray, radii: np.ndarray, aspect: float, margin: float):
    """Per sphere (centre, radius; radius 0: a point), the smallest factor k by which the eye's distance
    to the target can be scaled (``widened``'s move along the view; an orthographic camera's height)
    with the sphere inside ``margin`` of a view of ``aspect``. k ≤ 1 (margin 1): whole in the view."""
    view = camera.view_from_world()
    eye = np.asarray(camera.eye, dtype=np.float64)
    rel = (np.asarray(centres, dtype=np.float64).reshape(-1, 3) - eye) @ view[:3, :3].T
    x, y, z = np.abs(rel[:, 0]), np.abs(rel[:, 1]), rel[:, 2]
    if camera.projection == "orthographic":
        h = camera.ortho_height / 2.0 * margin
        return np.maximum((x + radii) / (h * aspect), (y + radii) / h)
    t = math.tan(math.radians(camera.fov_y) / 2.0)
    tx, ty = t * aspect * margin, t * margin
    # Inside the side plane through the eye: t·depth − offset ≥ r·sqrt(1 + t²); depth(k) = −z + (k − 1)·d.
    needed = np.maximum((x + radii * math.sqrt(1 + tx * tx)) / tx, (y + radii * math.sqrt(1 + ty * ty)) / ty)
    return 1.0 + (needed + z) / float(np.linalg.norm(eye - np.asarray(camera.target, dtype=np.float64)))


def _volume_k(camera: "Camera", volumes, aspect: float, margin: float) -> np.ndarray:
    """Per node, k for the tighter of its two bounds (its sphere, its box's eight corners)."""
    centres = np.array([v[0] for v in volumes], dtype=np.float64).reshape(-1, 3)
    radii = np.array([v[1] for v in volumes], dtype=np.float64)
    corners = np.concatenate([np.asarray(v[2], dtype=np.float64) for v in volumes]).reshape(-1, 3)
    sphere = _extent_k(camera, centres, radii, aspect, margin)
    box = _extent_k(camera, corners, np.zeros(len(corners)), aspect, margin).reshape(-1, 8).max(axis=1)
    return np.minimum(sphere, box)


def fitted(camera: Camera, volumes, from_aspect: float, to_aspect: float, margin: float = 0.92) -> Camera:
    """A side-by-side panel's camera, tighter than :func:`widened`: moved along its view (or an
    orthographic height scaled) until the nodes whole in ``camera``'s own view at ``from_aspect`` fill
    ``margin`` of a panel of ``to_aspect`` — a mesh fills its panel instead of a third of the width the
    whole window showed. ``volumes``: each node's (world centre, radius, (8, 3) box corners), as
    ``Scene.bounding_volumes``; a node only partly in view (a floor under everything) does not count;
    with none whole, or intrinsics, ``widened``. Never farther back than ``widened``."""
    from dataclasses import replace

    wide = widened(camera, from_aspect, to_aspect)
    if camera.has_intrinsics or not volumes:
        return wide
    whole = _volume_k(camera, volumes, from_aspect, 1.0) <= 1.0
    if not whole.any():
        return wide
    k = float(_volume_k(camera, volumes, to_aspect, margin)[whole].max())
    eye, target = np.asarray(camera.eye, dtype=np.float64), np.asarray(camera.target, dtype=np.float64)
    if camera.projection == "orthographic":
        k_wide = wide.ortho_height / camera.ortho_height
        return replace(camera, ortho_height=camera.ortho_height * min(max(k, 0.25), k_wide))
    k = min(max(k, 0.25), float(np.linalg.norm(np.subtract(wide.eye, target)) / np.linalg.norm(eye - target)))
    moved = replace(camera, eye=tuple(target + (eye - target) * k), far=camera.far * max(k, 1.0))
    # Moved in, what the fit holds must stay beyond the near plane (the eye is outside each whole sphere).
    forward = moved.forward()
    nearest = min(
        float(np.dot(np.asarray(v[0], dtype=np.float64) - moved.eye, forward)) - v[1]
        for v, w in zip(volumes, whole, strict=True)
        if w
    )
    return replace(moved, near=min(camera.near, max(nearest * 0.5, camera.near * 1e-3)))
