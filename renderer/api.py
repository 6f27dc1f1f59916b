"""The Python API: load a scene or mesh, render it to NumPy (colour, depth, normals, ids of one frame,
drawn once), save the arrays. Re-exported from ``renderer`` (``import renderer as shade``).

The GPU device is made on the first ``render`` and kept for the process, with its pipelines and uploaded
meshes: rendering many views or scenes in a loop costs only the frames (see the README).

Threads: safe to call from several at once. There is one device per process and ``render`` serialises
on it (``renderer.gpu.offscreen_render.DEVICE_LOCK``, held from validation to readback): lavapipe
already draws one frame on every core, so a device per thread would add memory, not speed. ``load`` may
run in parallel (its file cache is locked).

Ownership: ``load`` returns objects the caller owns: its own scene, nodes, materials, cameras and lights,
and meshes and textures whose arrays are read-only and shared with the file cache (nothing is copied;
assign a new array to change one, which affects that object alone). Editing what ``load`` returned never
changes what a later ``load`` returns.

Bad input: every argument and every field of a scene is checked before any GPU work
(``renderer.scene.checks`` and ``Scene.validate``); anything wrong is a ``ShadeError`` whose message
names the parameter, never another exception and never a quietly wrong image. ``save`` refuses what the
format cannot hold faithfully.
"""

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.io import outputs as kinds
from renderer.io.request import CREASE_DEGREES, CameraOptions, Request, check_pixel_centres
from renderer.scene import bulk, checks, versions
from renderer.scene import scene as scene_module
from renderer.scene.camera import Camera
from renderer.scene.framing import frame
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.meshes import Mesh
from renderer.scene.rasterizer import Rasterizer, ScanlineMode
from renderer.scene.scene import Scene
from renderer.scene.textures import Texture

OUTPUTS = kinds.NAMES  # color, depth, normal, id (renderer/io/outputs.py)


def load(
    source=None,
    *,
    normals: str = "auto",
    crease: float | None = None,
    view: tuple[float, float] | None = None,
    front: str | None = None,
) -> Scene:
    """A ``Scene`` from ``source``:

    - a path (``str`` or ``Path``) to a scene file (``.toml``) or a mesh file (obj, ply, stl, off, glb,
      gltf), which is framed from its front and lit by a key and a fill light that follow the camera; a
      sample mesh's name (``"spot"``: ``shade meshes`` lists them), and ``"meshes/spot.obj"`` where no
      such file exists (after a wheel install), read the packaged sample, with a note in ``scene.notes``;
    - a ``trimesh.Trimesh`` or ``trimesh.Scene`` already in memory (framed and lit the same way);
    - ``None``: the built-in default scene.

    ``normals`` and ``crease`` choose vertex normals of a mesh (as ``shade render --normals/--crease``;
    a scene file sets them per node); ``view=(azimuth, elevation)`` in degrees re-frames the scene from
    that direction (as ``--view``). The scene is the caller's own: editing it never changes a later load.
    A mesh's default view looks at its front: glTF's +Z, or what an OBJ/PLY says in a ``# front -z``
    comment (``renderer.io.mesh_files.FRONT_RULE``); ``front`` ("+z", "-z", "+x", "-x") says it for a
    mesh that does not (a trimesh object has no such comment: ``front="-z"`` for spot).
    """

    _check_load_options(source, normals, crease, view, front)
    # What a file holds is checked, and refused in a ShadeError; many nodes are made without the
    # collector's repeated walks over them (renderer/scene/bulk.py).
    with np.errstate(all="ignore"), bulk.paused_collector():
        return _owned(_load(source, normals, crease, view, front))


def _load(source, normals: str, crease: float | None, view, front: str | None = None) -> Scene:
    from renderer.io import mesh_files, scene_file

    if source is None:
        scene = scene_file.load_default_scene()
    elif isinstance(source, str | os.PathLike):
        scene = _load_path(source, normals, crease)
    elif type(source).__module__.split(".")[0] == "trimesh":
        name = getattr(source, "metadata", None)
        name = (name.get("name") if isinstance(name, dict) else None) or type(source).__name__.lower()
        try:
            mesh_file = mesh_files.from_trimesh(source, Path(str(name)), normals, crease)
        except ShadeError:
            raise
        except Exception as exc:  # an object trimesh made but cannot describe (no vertices, say)
            raise ShadeError(
                f"source: cannot read this {type(source).__name__} ({checks.short(exc)})"
            ) from None
        scene = scene_file.scene_for_mesh_file(mesh_file)
    else:
        raise ShadeError(
            f"load() takes a path, a trimesh.Trimesh or trimesh.Scene, or None; got {type(source).__name__}"
        )
    if front is not None:
        if scene.framing is None:
            raise ShadeError("front: only for a mesh file or trimesh object (a scene file has its camera)")
        scene.front = front
        frame(scene)
    if view is not None:
        frame(scene, view)
    return scene


def _check_load_options(source, normals, crease, view, front=None) -> None:
    from renderer.io.mesh_files import FILE_NORMALS, FRONTS

    checks.choice(normals, "normals", FILE_NORMALS)
    if crease is not None:
        checks.number(crease, "crease", CREASE_DEGREES.low, CREASE_DEGREES.high, positive=True)
    is_scene = source is None or (isinstance(source, str | os.PathLike) and _suffix(source) == ".toml")
    if is_scene and (normals != "auto" or crease is not None):
        raise ShadeError(
            "normals, crease: for mesh files and trimesh objects; a scene file sets them per node"
        )
    if view is not None:
        _azimuth, elevation = checks.vector(view, "view (azimuth, elevation)", 2, -1e6, 1e6)
        checks.number(elevation, "view: elevation", -90.0, 90.0)
    if front is not None:
        checks.choice(front, "front", FRONTS)


def _suffix(source) -> str:
    try:
        return Path(source).suffix.lower()
    except TypeError:  # a PathLike whose __fspath__ returns bytes
        raise ShadeError(f"source: expected a str or pathlib.Path, got {type(source).__name__}") from None


def _load_path(source, normals: str, crease: float | None) -> Scene:
    from renderer.io import mesh_files, samples, scene_file
    from renderer.io.paths import resolve_input, short

    suffix = _suffix(source)
    path = Path(source)
    resolve_input(path, Path.cwd())  # a NUL byte, a link loop or an over-long name: one line
    sample = samples.find(path)
    if sample is not None:  # "spot", or "meshes/spot.obj" where there is no such file (a wheel install)
        scene = scene_file.scene_for_mesh(sample, normals, crease)
        if len(path.parts) > 1:
            scene.notes.append(f"{short(path)}: no such file here; read the sample mesh {short(sample)}")
        return scene
    if suffix == ".toml":
        return scene_file.load_scene_file(path)
    if suffix in mesh_files.SUFFIXES:
        return scene_file.scene_for_mesh(path, normals, crease)
    if not path.exists():
        raise ShadeError(f"{short(path)}: no such file")
    kinds = ", ".join(sorted(mesh_files.SUFFIXES))
    raise ShadeError(f"{short(path)}: not a scene (.toml) or mesh file ({kinds})")


def _owned(scene: Scene) -> Scene:
    """The scene with every node, material, mesh and texture object its own (what the file cache holds is
    shared no more). The loaders build a new scene, nodes and materials on every call; meshes and
    textures may be the file cache's (renderer/io/mesh_files.py, file_materials.py), so those are
    replaced by shallow copies: their read-only arrays, derived values and GPU uploads are shared, and
    assigning a new array changes that copy alone. Objects shared inside the scene stay shared (one copy
    each). Done in place: copying 100,000 nodes that nobody else holds would only cost time."""
    valid = scene.__dict__.get("_valid") == versions.now()  # validated, and nothing changed since
    copies: dict[int, object] = {}

    def own(obj):
        if obj is None:
            return None
        if id(obj) not in copies:
            clone = versions.clone(obj)  # copy.copy's values with a rev of its own, made without setattr
            copies[id(obj)] = clone
            if isinstance(clone, Mesh) and clone.shape is not None:
                shape, params, normals, crease = clone.shape
                object.__setattr__(clone, "shape", (shape, dict(params), normals, crease))
            if isinstance(clone, Texture):
                object.__setattr__(clone, "notes", list(clone.notes))
        return copies[id(obj)]

    owned: set[int] = set()  # materials whose texture is already the owned copy
    for node in scene.walk():
        object.__setattr__(node, "mesh", own(node.mesh))
        material = node.material
        if material.texture is not None and id(material) not in owned:
            object.__setattr__(material, "texture", own(material.texture))
            owned.add(id(material))
    scene.__dict__.pop("_parts", None)  # validate's record of which objects the nodes use: not these
    if valid:  # the same values throughout: valid as before (Scene.validate need not walk it again)
        scene.mark_valid()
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
    dtype: str = "float32",
    rasterizer: Rasterizer | str | None = None,
    scanline_mode: ScanlineMode | str | None = None,
    out: str | os.PathLike | Sequence | None = None,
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
    ``out`` streams them to files instead and returns the paths written: a pattern such as
    ``"frames/{i:05d}.png"`` or one path per view; each file is the one ``shade render`` writes for that
    camera (PNG, or JPEG, WebP, TIFF, BMP by suffix), written whole or not at all; names are checked
    before any work (renderer/gpu/view_files.py).

    ``dtype="uint8"`` returns the colour as the display image instead: uint8 (H, W, 4), RGB clamped and
    sRGB-encoded, alpha 255 (opaque), ready for ``PIL.Image.fromarray`` — the same bytes as the PNG
    ``shade render`` writes. Depth, normals and ids are then drawn in a second frame.

    ``rasterizer="scanline"`` draws with the course's scanline algorithm in a compute shader instead of
    the GPU's rasterizer (``scanline_mode`` "incremental", the slide's I += C, or "direct"); None keeps
    the scene's (hardware unless its file says otherwise). See docs/scanline.md.

    Safe from several threads: calls are serialised on the process's one device (see the module).
    """
    from renderer.gpu.offscreen_render import DEVICE_LOCK, render_array, render_display, render_outputs

    single, request = render_request(
        scene, size, model, interpolation, outputs, camera, msaa, views, rasterizer, scanline_mode
    )
    names, model, interpolation, msaa, size = (
        list(request.outputs),
        request.model,
        request.interpolation,
        request.msaa,
        request.size,
    )
    checks.choice(dtype, "dtype", ("float32", "uint8"))  # float32: linear; uint8: sRGB, for PIL
    if out is not None:
        from renderer.gpu.view_files import check_out

        check_out(out, views, names, dtype)
    elif views is not None and dtype != "float32":
        raise ShadeError(
            "dtype='uint8' renders one view: call render(scene, camera=c, dtype='uint8') per view"
        )
    with DEVICE_LOCK:  # from validation to readback: the scene is not changed by another call meanwhile
        # A mesh framed for its default size is framed again for this one, so a portrait render is not
        # cropped; camera and rasterizer on a shallow copy: the caller's scene is left as it was.
        scene = request.prepare(scene)
        scene.validate()
        if views is not None:
            from renderer.gpu import views as multi

            if out is not None:
                from renderer.gpu.view_files import render_files

                return render_files(scene, size or scene.size, views, out, model, interpolation, msaa)
            stacks = multi.render_stacked(scene, size or scene.size, views, names, model, interpolation, msaa)
            return stacks[0] if single else stacks
        frame: dict = {}
        if any(n != "color" for n in names):
            frame = render_outputs(scene, size, model, interpolation)
        elif dtype == "float32":
            frame = {"color": render_array(scene, size, model, interpolation, msaa)}
        if dtype == "uint8" and "color" in names:  # the display image, as shade render's PNG
            frame["color"] = render_display(scene, size, model, interpolation, msaa)
    arrays = tuple(frame[n] for n in names)
    return arrays[0] if single else arrays


def render_request(
    scene, size, model, interpolation, outputs, camera, msaa, views=None, rasterizer=None, scanline_mode=None
) -> tuple[bool, Request]:
    """The arguments of ``render`` checked, as (whether one output name was given, the render request:
    renderer/io/request.py, the rules ``shade render`` and batch jobs obey too). Every entry point that
    renders a Scene for the API calls this first; the scene itself is checked by ``Scene.validate`` (each
    camera of ``views`` as it is drawn)."""
    if not isinstance(scene, Scene):
        raise ShadeError(f"render() takes a Scene (shade.load(...) makes one), got {type(scene).__name__}")
    if camera is not None and not isinstance(camera, Camera):
        raise ShadeError(f"camera must be a shade.Camera, got {type(camera).__name__}")
    if views is not None:
        from renderer.gpu.views import check_views

        if camera is not None:
            raise ShadeError("give camera= (one frame) or views= (one frame per camera), not both")
        check_views(views)
    single, names = _output_names(outputs)
    msaa = checks.integer(msaa, "msaa", 1, 4)
    check_pixel_centres(names, msaa, msaa_option="msaa=1")
    # The model, interpolation, rasterizer, msaa and size are checked as the Request is made.
    camera_options = CameraOptions(camera=camera)
    return single, Request(
        size, model, interpolation, msaa, camera_options, rasterizer, scanline_mode, outputs=tuple(names)
    )


def check_render_options(scene, size, model, interpolation, outputs, camera, msaa, views=None):
    """``render_request``'s checks, as the tuple (single, output names, model, interpolation, msaa, size
    or None)."""
    single, r = render_request(scene, size, model, interpolation, outputs, camera, msaa, views)
    return single, list(r.outputs), r.model, r.interpolation, r.msaa, r.size


def _output_names(outputs) -> tuple[bool, list[str]]:
    if isinstance(outputs, str):
        single, names = True, [outputs]
    elif isinstance(outputs, list | tuple):
        single, names = False, list(outputs)
    else:
        raise ShadeError(f"outputs: expected a name or a list/tuple of names, got {checks.short(outputs)}")
    bad = [n for n in names if kinds.canonical(n) is None]
    if bad or not names:
        raise ShadeError(
            f"outputs: {checks.short(bad[0]) if bad else 'none'} is not one of {', '.join(OUTPUTS)}"
        )
    return single, [kinds.canonical(n) for n in names]


def save(path, array: np.ndarray, kind: str | None = None, **options) -> None:
    """Write an array returned by ``render`` to ``path``, by suffix.

    ``kind`` ("color", "depth", "normal", "id") is guessed from the array's shape and type when omitted.
    Colour: ``.png`` (sRGB, 8 bits; ``bits=16``; ``transparent=True`` for RGBA with coverage alpha;
    ``linear=True`` for no sRGB; with ``transparent=True`` pass ``background=scene.background`` when it is
    not black, since edge pixels are un-mixed from it), ``.npy`` (float32), ``.exr`` (RGBA float32, needs
    ``openexr``). An (H, W, 3) array needs ``kind="normal"``.
    Depth, normal, id: see ``renderer.io.image_io.save_output`` (``.npy``, ``.exr``, 16-bit ``.png``;
    ``depth_scale=1000`` for a depth PNG).

    Refused, with nothing written: non-finite values; an empty (0-pixel) image; values a 16-bit PNG
    cannot hold (a depth below 0 or above 65535 after ``depth_scale``, which must be positive; an id
    below −1 or from 65535 up; a normal component outside [−1, 1]); ids that are not integers.
    """
    from renderer.io import image_io

    path = _save_path(path)
    array = _save_array(array)
    kind = _save_kind(array, kind)
    _check_save_shape(array, kind)
    image_io.check_output(path, kind)
    if kind != "color":
        unknown = set(options) - {"depth_scale"}
        if unknown:
            raise ShadeError(f"save: unknown option {sorted(unknown)[0]!r} for a {kind} output")
        scale = checks.number(options.get("depth_scale", 1000.0), "save: depth_scale", positive=True)
        _check_png16(path, kind, array, scale)
        image_io.save_output(path, kind, array, depth_scale=scale)
        return
    unknown = set(options) - {"bits", "transparent", "linear", "background"}
    if unknown:
        raise ShadeError(f"save: unknown option {sorted(unknown)[0]!r} for a colour image")
    if "bits" in options:
        checks.integer(options["bits"], "save: bits", 8, 16)
    for flag in ("transparent", "linear"):
        if flag in options and not isinstance(options[flag], bool):
            raise ShadeError(f"save: {flag}: expected True or False, got {checks.short(options[flag])}")
    if "background" in options:
        options["background"] = checks.color(options["background"], "save: background")
    if array.dtype.kind != "f":
        _save_display(path, array, options)
        return
    image_io.save_color(path, array, **options)


def _save_display(path: Path, array: np.ndarray, options: dict) -> None:
    """An integer colour array: only ``render(dtype="uint8")``'s display image, written as it is (8 bits,
    already sRGB) — it cannot be made linear, 16-bit, transparent or float again."""
    from renderer.io import image_io

    if array.dtype != np.uint8:
        raise ShadeError(
            f"save: a colour array is float32 (linear) or uint8 (the display image), got {array.dtype}"
        )
    wants = [name for name in ("transparent", "linear") if options.get(name)]
    if options.get("bits", 8) != 8:
        wants.append(f"bits={options['bits']}")
    suffix = image_io.suffix_of(path)
    if wants or suffix not in image_io.PIL_FORMATS:
        what = ", ".join(wants) or suffix
        raise ShadeError(
            f"save: a uint8 array is the 8-bit display image, written as {', '.join(image_io.PIL_FORMATS)}; "
            f"{what} needs render's float32 array"
        )
    image_io.save_png_8bit(path, array)


def _save_path(path) -> Path:
    from renderer.io.paths import resolve_input

    if not isinstance(path, str | os.PathLike):
        raise ShadeError(f"save: path: expected a str or pathlib.Path, got {type(path).__name__}")
    try:
        path = Path(path)
    except TypeError:  # a PathLike whose __fspath__ returns bytes
        raise ShadeError(f"save: path: expected a str or pathlib.Path, got {type(path).__name__}") from None
    if str(path) in ("", "."):
        raise ShadeError("save: path: not a file name")
    resolve_input(path, Path.cwd())  # a NUL byte, a link loop or an over-long name: one line
    return path


def _save_array(array) -> np.ndarray:
    try:
        array = np.asarray(array)
    except Exception:  # ragged lists, objects NumPy cannot hold
        raise ShadeError(f"save: array: expected a NumPy array, got {type(array).__name__}") from None
    if array.dtype.kind not in "iuf":
        raise ShadeError(f"save: array: expected numbers, got a {array.dtype} array")
    if array.ndim < 2 or min(array.shape) < 1:
        raise ShadeError(f"save: array: an image needs at least 1x1 pixels, got shape {array.shape}")
    if array.dtype.kind == "f" and not np.isfinite(array).all():
        bad = int((~np.isfinite(array)).sum())
        raise ShadeError(f"save: the array holds {bad} non-finite values; nothing written")
    return array


def _save_kind(array: np.ndarray, kind) -> str:
    if kind is None:
        if array.ndim == 3 and array.shape[2] == 4:
            return "color"
        if array.ndim == 3 and array.shape[2] == 3:
            # RGB colour or a normal map? Guessing wrong writes (n+1)/2 of a colour: make the caller say.
            raise ShadeError(
                "save: an (H, W, 3) array may be colour or normals: pass kind='normal' (or RGBA)"
            )
        if array.ndim == 2:
            return "id" if np.issubdtype(array.dtype, np.integer) else "depth"
        raise ShadeError(f"save: cannot tell what a {array.dtype} array of shape {array.shape} is")
    if kinds.canonical(kind) is None:
        raise ShadeError(f"save: kind: {checks.not_one_of(kind, OUTPUTS)}")
    return kinds.canonical(kind)


def _check_save_shape(array: np.ndarray, kind: str) -> None:
    ndim, channels = kinds.KINDS[kind].ndim, kinds.KINDS[kind].channels  # what each kind of array is
    if array.ndim != ndim or (channels is not None and array.shape[2] != channels):
        layout = "(H, W)" if channels is None else f"(H, W, {channels})"
        raise ShadeError(f"save: a {kind} array is {layout}, got shape {array.shape}")
    if kind == "id" and array.dtype.kind not in "iu":
        raise ShadeError(f"save: ids are integers (render's int32), got a {array.dtype} array")


def _check_png16(path: Path, kind: str, array: np.ndarray, scale: float) -> None:
    """What a 16-bit PNG cannot hold faithfully is refused (the file would wrap or clip it silently)."""
    from renderer.io.image_io import suffix_of

    if suffix_of(path) != ".png":
        return
    name = checks.short(str(path))
    if kind == "depth":
        lo, hi = float(array.min()), float(array.max())
        if lo < 0:
            raise ShadeError(f"{name}: depth {lo:g} is negative; a 16-bit PNG holds 0..65535 (write .npy)")
        if not round(hi * scale) <= 65535:
            raise ShadeError(
                f"{name}: depth up to {hi:g} times depth_scale {scale:g} exceeds 16 bits (65535); lower "
                "depth_scale or write .npy/.exr"
            )
    elif kind == "id":
        lo, hi = int(array.min()), int(array.max())
        if lo < -1 or hi >= 65535:
            raise ShadeError(f"{name}: ids {lo}..{hi} do not fit a 16-bit PNG (-1..65534); write .npy")
    elif kind == "normal" and (top := float(np.abs(array).max())) > 1.0 + 1e-5:  # float32 unit length
        raise ShadeError(f"{name}: normal components must be in [-1, 1] for a PNG, got {top:g}")


def _show(scene: Scene) -> bytes:
    """How a Scene shows itself in Jupyter (``Scene._repr_png_``): rendered at its size, as ``shade
    render`` draws it. Registered here, with the public surface (``shade.load`` loads it, and so does
    ``renderer.app.notebook``); the GPU is imported only when a scene is first shown."""
    from renderer.gpu.offscreen_render import preview_png

    return preview_png(scene)


scene_module.DISPLAY_PNG.append(_show)
