"""The Python API: load a scene or mesh, render it to NumPy (colour, depth, normals, ids of one frame,
drawn once), save the arrays. Re-exported from ``renderer`` (``import renderer as shade``).

The GPU device is made on the first ``render`` and kept for the process, with its pipelines and uploaded
meshes: rendering many views or scenes in a loop costs only the frames (see the README).
"""

from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.scene import scene as scene_module
from renderer.scene.camera import Camera
from renderer.scene.materials import Interpolation, ShadingModel, as_enum
from renderer.scene.scene import Scene

OUTPUTS = ("color", "depth", "normal", "id")
_ALIASES = {"colour": "color", "normals": "normal", "ids": "id"}


def load(
    source=None,
    *,
    normals: str = "auto",
    crease: float | None = None,
    view: tuple[float, float] | None = None,
) -> Scene:
    """A ``Scene`` from ``source``:

    - a path (``str`` or ``Path``) to a scene file (``.toml``) or a mesh file (obj, ply, stl, off, glb,
      gltf), which is framed by a default camera and given a key light;
    - a ``trimesh.Trimesh`` or ``trimesh.Scene`` already in memory (framed and lit the same way);
    - ``None``: the built-in default scene.

    ``normals`` and ``crease`` choose vertex normals of a mesh (as ``shade render --normals/--crease``);
    ``view=(azimuth, elevation)`` in degrees re-frames the scene from that direction (as ``--view``).
    """
    from renderer.io import mesh_files, scene_file

    if source is None:
        scene = scene_file.load_default_scene()
    elif isinstance(source, str | Path):
        path = Path(source)
        if path.suffix.lower() == ".toml":
            scene = scene_file.load_scene_file(path)
        elif path.suffix.lower() in mesh_files.SUFFIXES:
            scene = scene_file.scene_for_mesh(path, normals, crease)
        elif not path.exists():
            raise ShadeError(f"{path}: no such file")
        else:
            kinds = ", ".join(sorted(mesh_files.SUFFIXES))
            raise ShadeError(f"{path}: not a scene (.toml) or mesh file ({kinds})")
    elif type(source).__module__.split(".")[0] == "trimesh":
        name = getattr(source, "metadata", {}).get("name") or type(source).__name__.lower()
        mesh_file = mesh_files.from_trimesh(source, Path(str(name)), normals, crease)
        scene = scene_file.scene_for_mesh_file(mesh_file)
    else:
        raise ShadeError(
            f"load() takes a path, a trimesh.Trimesh or trimesh.Scene, or None; got {type(source).__name__}"
        )
    if view is not None:
        scene_file.frame(scene, tuple(view))
    return scene


def render(
    scene: Scene,
    size: tuple[int, int] | None = None,
    *,
    model: ShadingModel | str | None = None,
    interpolation: Interpolation | str | None = None,
    outputs: str | Iterable[str] = "color",
    camera: Camera | None = None,
    msaa: int = 1,
    views: Iterable[Camera] | None = None,
):
    """Render ``scene`` offscreen and return NumPy arrays (row 0 at the top).

    ``size`` (width, height) defaults to the scene's; ``model`` ("flat", "gouraud", "phong") and
    ``interpolation`` ("perspective", "linear": Gouraud's) override every node's; ``camera`` replaces the
    scene's for this call only. ``outputs`` names what to return: one name gives that array, a sequence
    gives a tuple in the same order, all from the same frame, drawn once:

    - ``"color"``: float32 (H, W, 4), linear RGB before clamping, alpha = coverage;
    - ``"depth"``: float32 (H, W), view-space distance along the viewing direction (world units,
      positive), 0 where nothing is covered;
    - ``"normal"``: float32 (H, W, 3), the unit world-space normal each model shades with (flat: the
      face normal; Gouraud and Phong: the interpolated vertex normal, renormalised), 0 where uncovered;
    - ``"id"``: int32 (H, W), the index of the covering node in ``scene.drawables()`` order, −1 where
      nothing is covered.

    ``msaa=4`` smooths edges (colour only: depth, normals and ids are values at pixel centres).

    ``views``: a sequence or iterator of cameras; each array then gains a leading axis, one frame per
    camera, each identical to ``render(scene, size, camera=c)``, drawn many per submit (docs/views.md).
    """
    from renderer.gpu.offscreen_render import render_array, render_outputs
    from renderer.io.scene_file import check_size, frame_for_size

    if not isinstance(scene, Scene):
        raise ShadeError(f"render() takes a Scene (shade.load(...) makes one), got {type(scene).__name__}")
    if camera is not None and not isinstance(camera, Camera):
        raise ShadeError(f"camera must be a shade.Camera, got {type(camera).__name__}")
    if views is not None and camera is not None:
        raise ShadeError("give camera= (one frame) or views= (one frame per camera), not both")
    single = isinstance(outputs, str)
    names = [outputs] if single else list(outputs)
    names = [_ALIASES.get(n, n) if isinstance(n, str) else n for n in names]
    bad = [n for n in names if n not in OUTPUTS]
    if bad or not names:
        raise ShadeError(f"outputs: {bad[0] if bad else 'none'!r} is not one of {', '.join(OUTPUTS)}")
    model = as_enum(ShadingModel, model, "model")
    interpolation = as_enum(Interpolation, interpolation, "interpolation")
    if msaa not in (1, 4):
        raise ShadeError(f"msaa must be 1 or 4, got {msaa!r}")
    extra = [n for n in names if n != "color"]
    if extra and msaa != 1:
        raise ShadeError(f"{', '.join(extra)}: values at pixel centres, rendered with msaa=1 only")
    if size is not None:
        if (
            not isinstance(size, tuple | list)
            or len(size) != 2
            or not all(isinstance(v, int | np.integer) and not isinstance(v, bool) for v in size)
        ):
            raise ShadeError(f"size must be (width, height) integers, got {size!r}")
        size = (int(size[0]), int(size[1]))
        check_size(*size)
        if scene.framing is not None and camera is None and size != tuple(scene.size):
            # A mesh framed for its default size is framed again for this one (on a shallow copy), so a
            # portrait render is not cropped; the caller's scene is left as it was.
            scene = replace(scene)
            frame_for_size(scene, size)
    if camera is not None:
        scene = replace(scene, camera=camera)  # a shallow copy: the nodes (and their GPU caches) are shared
    scene.camera.validate()
    scene.validate()
    if views is not None:
        from renderer.gpu import views as multi

        stacks = multi.render_stacked(scene, size or scene.size, views, names, model, interpolation, msaa)
        return stacks[0] if single else stacks
    if extra:
        frame = render_outputs(scene, size, model, interpolation)
    else:
        frame = {"color": render_array(scene, size, model, interpolation, msaa)}
    arrays = tuple(frame[n] for n in names)
    return arrays[0] if single else arrays


def save(path, array: np.ndarray, kind: str | None = None, **options) -> None:
    """Write an array returned by ``render`` to ``path``, by suffix.

    ``kind`` ("color", "depth", "normal", "id") is guessed from the array's shape and type when omitted.
    Colour: ``.png`` (sRGB, 8 bits; ``bits=16``; ``transparent=True`` for RGBA with coverage alpha;
    ``linear=True`` for no sRGB; with ``transparent=True`` pass ``background=scene.background`` when it is
    not black, since edge pixels are un-mixed from it), ``.npy`` (float32), ``.exr`` (RGBA float32, needs
    ``openexr``). An (H, W, 3) array needs ``kind="normal"``; non-finite values are refused.
    Depth, normal, id: see ``renderer.io.image_io.save_output`` (``.npy``, ``.exr``, 16-bit ``.png``;
    ``depth_scale=1000`` for a depth PNG).
    """
    from renderer.io import image_io

    path = Path(path)
    array = np.asarray(array)
    if kind is None:
        if array.ndim == 3 and array.shape[2] == 4:
            kind = "color"
        elif array.ndim == 3 and array.shape[2] == 3:
            # RGB colour or a normal map? Guessing wrong writes (n+1)/2 of a colour: make the caller say.
            raise ShadeError(
                "save: an (H, W, 3) array may be colour or normals: pass kind='normal' (or RGBA)"
            )
        elif array.ndim == 2:
            kind = "id" if np.issubdtype(array.dtype, np.integer) else "depth"
        else:
            raise ShadeError(f"save: cannot tell what a {array.dtype} array of shape {array.shape} is")
    kind = _ALIASES.get(kind, kind)
    if kind not in OUTPUTS:
        raise ShadeError(f"save: kind must be one of {', '.join(OUTPUTS)}; got {kind!r}")
    image_io.check_output(path, kind)
    if np.issubdtype(array.dtype, np.floating) and not np.isfinite(array).all():
        bad = int((~np.isfinite(array)).sum())
        raise ShadeError(f"save: the {kind} array holds {bad} non-finite values; nothing written")
    if kind != "color":
        unknown = set(options) - {"depth_scale"}
        if unknown:
            raise ShadeError(f"save: unknown option {sorted(unknown)[0]!r} for a {kind} output")
        image_io.save_output(path, kind, array, **options)
        return
    unknown = set(options) - {"bits", "transparent", "linear", "background"}
    if unknown:
        raise ShadeError(f"save: unknown option {sorted(unknown)[0]!r} for a colour image")
    image_io.save_color(path, array, **options)


def _show(scene: Scene) -> bytes:
    """How a Scene shows itself in Jupyter (``Scene._repr_png_``): rendered at its size, as ``shade
    render`` draws it. Registered here, with the public surface (``shade.load`` loads it, and so does
    ``renderer.app.notebook``); the GPU is imported only when a scene is first shown."""
    from renderer.gpu.offscreen_render import preview_png

    return preview_png(scene)


scene_module.DISPLAY_PNG.append(_show)
