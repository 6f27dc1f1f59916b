"""One render request, checked once: what to render, with which camera, which overrides, into which
outputs. ``shade render`` (app/cli/render.py), a batch job (app/render_job.py) and ``shade.render``
(api.py) all build a ``Request`` and prepare their scene with it; every rule an option obeys is stated
here (or, for a value a scene itself holds, by its owner in ``scene/``, which this module names) and
nowhere else: each front door only says *where* a bad value came from (an option, a job file's key, a
parameter), so the three give the same rule in their own words.

It lives in ``io/`` (below the applications and the API, above ``scene/``): everything that builds a
request can import it, and it may name the file rules of the outputs (``renderer/io/outputs.py``).
"""

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from renderer.errors import ShadeError
from renderer.scene import checks
from renderer.scene.materials import Interpolation, ShadingModel, as_enum
from renderer.scene.normals import CREASE, METHODS
from renderer.scene.rasterizer import Rasterizer, ScanlineMode
from renderer.scene.transforms import FOV_Y

if TYPE_CHECKING:  # the command line builds its parsers from the rules above without loading these
    from renderer.scene.camera import Camera
    from renderer.scene.scene import Scene

# --- the rules, once ------------------------------------------------------------------------------------
MODELS = tuple(m.value for m in ShadingModel)
INTERPOLATIONS = tuple(i.value for i in Interpolation)
RASTERIZERS = tuple(r.value for r in Rasterizer)
SCANLINE_MODES = tuple(m.value for m in ScanlineMode)
# Vertex normals of a mesh file: its own if valid else computed (auto), its own or fail (file), computed.
NORMALS = ("auto", "file", *METHODS)
FOV = FOV_Y  # degrees, vertical (renderer.scene.transforms)
CREASE_DEGREES = CREASE  # (0, 180] (renderer.scene.normals)
MSAA = (1, 4)  # samples per pixel: WebGPU guarantees 1 and 4
PNG_BITS = (8, 16)
VIEWS = (1, 3600)  # a batch's evenly spaced views per input
ELEVATION = checks.Interval(-90.0, 90.0, unit="degrees")  # of --view AZ,EL


def one_of(allowed) -> str:
    """``1 or 4``, ``8 or 16``: how a message lists a short set of numbers."""
    return " or ".join(str(a) for a in allowed)


def check_msaa(value, what: str = "msaa") -> int:
    if isinstance(value, bool) or value not in MSAA:
        raise ShadeError(f"{what}: must be {one_of(MSAA)}, got {checks.short(value)}")
    return int(value)


def check_fov(value: float, what: str = "fov") -> float:
    if value not in FOV:
        raise ShadeError(f"{what}: must be in {FOV}, got {value:g}")
    return value


def check_crease(value: float, what: str = "crease") -> float:
    if value not in CREASE_DEGREES:
        raise ShadeError(f"{what}: must be in {CREASE_DEGREES}, got {value:g}")
    return value


def check_pixel_centres(kinds, msaa: int, what: str = "", msaa_option: str = "msaa 1") -> None:
    """Depth, normals and ids are values at pixel centres (and integer ids cannot be resolved): drawn
    without MSAA only. ``kinds`` are the outputs asked for, as the caller names them."""
    from renderer.io.outputs import pixel_centre_kinds

    extra = pixel_centre_kinds(kinds)
    if extra and msaa != 1:
        where = f"{what}: " if what else ""
        raise ShadeError(
            f"{where}{', '.join(extra)}: values at pixel centres, rendered with {msaa_option} only "
            f"(use {msaa_option})"
        )


# --- the request ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CameraOptions:
    """How a request changes the scene's camera, in this order: ``camera`` replaces it (the API's
    ``camera=``), ``fov`` makes it a perspective one of that vertical field of view, ``view`` (azimuth,
    elevation) frames the scene's bounds from that direction, ``eye``/``target``/``up`` move it (near and
    far widened to hold the scene). None: unchanged."""

    camera: "Camera | None" = None
    fov: float | None = None
    view: tuple[float, float] | None = None
    eye: tuple[float, float, float] | None = None
    target: tuple[float, float, float] | None = None
    up: tuple[float, float, float] | None = None

    def apply(self, scene: "Scene") -> None:
        """Change ``scene``'s camera (in place); the result is checked, in one line."""
        from renderer.scene.framing import fit_depth_range, frame

        if self.camera is not None:
            scene.camera = self.camera
        if self.fov is not None:
            cam = scene.camera
            scene.camera = replace(
                cam, fov_y=self.fov, projection="perspective", fx=None, fy=None, cx=None, cy=None
            )
        if self.view is not None:
            if not scene.drawables():
                raise ShadeError("--view frames the scene's meshes, and this scene has none")
            frame(scene, self.view)
        changes = {k: tuple(v) for k in ("eye", "target", "up") if (v := getattr(self, k)) is not None}
        if changes:
            scene.camera = replace(scene.camera, **changes)
            fit_depth_range(scene)  # the framing's near/far were chosen for its own eye
        if self.camera is None and (self.fov is not None or self.view is not None or changes):
            try:
                scene.camera.validate()
            except ShadeError as exc:
                raise ShadeError(f"camera options: {exc}") from None


@dataclass(frozen=True)
class Request:
    """What one render draws: the overrides of the scene's own choices (None keeps the scene's), the
    image size (None: the scene's), the camera options, and the outputs, as kinds (``color``, ``depth``,
    ``normal``, ``id``; renderer/io/outputs.py). Checked when made: a Request that exists is valid."""

    size: tuple[int, int] | None = None
    model: ShadingModel | None = None
    interpolation: Interpolation | None = None
    msaa: int = 1
    camera: CameraOptions = field(default_factory=CameraOptions)
    rasterizer: Rasterizer | None = None
    scanline_mode: ScanlineMode | None = None
    background: tuple[float, float, float] | None = None
    outputs: tuple[str, ...] = ("color",)

    def __post_init__(self):
        # Strings are accepted wherever the enums are ("phong", "Phong"); stored as the enums.
        for name, kind in (
            ("model", ShadingModel),
            ("interpolation", Interpolation),
            ("rasterizer", Rasterizer),
            ("scanline_mode", ScanlineMode),
        ):
            object.__setattr__(self, name, as_enum(kind, getattr(self, name), name))
        object.__setattr__(self, "msaa", check_msaa(self.msaa))
        if self.size is not None:
            object.__setattr__(self, "size", checks.size(self.size, "size"))
        check_pixel_centres(self.outputs, self.msaa)

    @property
    def extras(self) -> bool:
        """Whether any output beside the colour is drawn (the depth, normal and id targets)."""
        return any(k != "color" for k in self.outputs)

    def prepare(self, scene: "Scene") -> "Scene":
        """``scene`` as this request draws it: the scene itself when the request changes nothing, else a
        shallow copy (the nodes, and their GPU caches, are shared; the caller's scene is left as it was),
        framed again for ``size`` when framing made its camera and no camera replaces it, then given the
        camera options, the rasterizer and the background."""
        from renderer.scene.framing import frame_for_size

        reframe = (
            self.size is not None
            and self.camera.camera is None
            and scene.framing is not None
            and scene.framing[1] == scene.camera
            and tuple(self.size) != tuple(scene.size)
        )
        overrides = (self.rasterizer, self.scanline_mode, self.background)
        if not reframe and self.camera == CameraOptions() and all(v is None for v in overrides):
            return scene
        scene = replace(scene, notes=list(scene.notes))
        if reframe:
            frame_for_size(scene, self.size)  # a portrait render of a framed mesh is not cropped
        self.camera.apply(scene)
        if self.rasterizer is not None:
            scene.rasterizer = self.rasterizer
        if self.scanline_mode is not None:
            scene.scanline_mode = self.scanline_mode
        if self.background is not None:
            scene.background = self.background
        return scene
