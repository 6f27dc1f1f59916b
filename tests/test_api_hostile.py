"""A hostile corpus for the Python API: every public function, every parameter and every field of the
scene classes, each given a wrong type, NaN, ±Inf, a value past float32 or the documented bounds, a
negative, an empty or a wrong shape. Each must raise ShadeError with a one-line message naming the
parameter (never TypeError, AttributeError, ValueError, IndexError or a Rust abort), and none may give a
quietly wrong image or file: a refused ``save`` writes nothing."""

import math

import numpy as np
import pytest
from conftest import MESHES, ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

import renderer as shade
from renderer.scene.textures import Texture

NAN, INF = math.nan, math.inf


def _r(value) -> str:
    """A short one-line repr for a case's name."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 32 else text[:31] + "…"


def _scene():
    return shade.load(None)


def _node(scene):
    return scene.drawables()[0][0]


def _tri_mesh(**arrays):
    """A one-triangle mesh built by hand, with any array replaced."""
    fields = {
        "positions": np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]),
        "normals": np.array([[0.0, 0, 1]] * 3),
        "faces": np.array([[0, 1, 2]]),
    }
    fields.update(arrays)
    extra = {k: fields.pop(k) for k in ("uvs", "colors") if k in fields}
    return shade.Mesh(**fields, **extra)


def _with(setter):
    """Render a fresh default scene after ``setter(scene)`` changed it."""

    def call():
        scene = _scene()
        setter(scene)
        return shade.render(scene, (16, 12))

    return call


def _set_node(field, value):
    return _with(lambda s: setattr(_node(s), field, value))


def _set_material(field, value):
    return _with(lambda s: setattr(_node(s).material, field, value))


def _set_scene(field, value):
    return _with(lambda s: setattr(s, field, value))


def _render(**kwargs):
    return lambda: shade.render(_scene(), **{"size": (16, 12), **kwargs})


def _camera(**fields):
    return lambda: shade.render(_scene(), (16, 12), camera=shade.Camera(**fields))


def _mesh_render(**arrays):
    def call():
        scene = _scene()
        _node(scene).mesh = _tri_mesh(**arrays)
        return shade.render(scene, (16, 12))

    return call


BAD_NUMBERS = [NAN, INF, -INF, "1", None, True, [1.0], 10**400, 1 + 1j]
BAD_COLOURS = [(NAN, 0, 0), (1e39, 0, 0), (INF, 0, 0), (-1, 0, 0), (0, 0), (0, 0, 0, 0), "red", None, 0.5]
BAD_VECTORS = [(NAN, 0, 0), (1e39, 0, 0), (0, -INF, 0), (0, 0), "0,0,0", None, (True, 0, 0), 1.0]

CASES = [
    # --- load(source, normals, crease, view) ---
    *[(f"load source={_r(v)}", lambda v=v: shade.load(v), "load() takes") for v in (42, 3.5, b"a.obj", [])],
    ("load source missing", lambda: shade.load("no/such.obj"), "no such file"),
    ("load source NUL", lambda: shade.load("a\0.obj"), "NUL"),
    ("load source folder", lambda: shade.load(str(MESHES)), "not a scene"),
    ("load source unknown suffix", lambda: shade.load(str(ROOT / "README.md")), "not a scene"),
    *[
        (f"load normals={_r(v)}", lambda v=v: shade.load(MESHES / "spot.obj", normals=v), "normals")
        for v in ("bogus", None, 3, ["auto"])
    ],
    *[
        (f"load crease={_r(v)}", lambda v=v: shade.load(MESHES / "spot.obj", crease=v), "crease")
        for v in (*(v for v in BAD_NUMBERS if v is not None), -1.0, 0.0, 181.0)
    ],
    ("load normals for a scene file", lambda: shade.load(None, normals="flat"), "normals, crease"),
    *[
        (f"load view={_r(v)}", lambda v=v: shade.load(None, view=v), "view")
        for v in (
            "30,20",
            (30,),
            (30, 20, 1),
            (NAN, 0),
            (0, INF),
            (0, 91),
            (0, -90.5),
            30,
            ("30", "20"),
            (True, 0),
            (1e300, 0),
        )
    ],
    # --- render(scene, size, model, interpolation, outputs, camera, msaa) ---
    *[
        (f"render scene={_r(v)}", lambda v=v: shade.render(v), "render() takes a Scene")
        for v in (None, "meshes/spot.obj", 42)
    ],
    *[
        (f"render size={_r(v)}", _render(size=v), "size")
        for v in (
            16,
            (16,),
            (16, 8, 1),
            (16.0, 8),
            (0, 8),
            (-1, 8),
            (8, 10**6),
            (True, 8),
            ("16", "8"),
            (NAN, 8),
            "16x8",
        )
    ],
    *[(f"render model={_r(v)}", _render(model=v), "model") for v in ("toon", 4, [], b"flat")],
    *[(f"render interpolation={_r(v)}", _render(interpolation=v), "interpolation") for v in ("cubic", 1)],
    *[
        (f"render outputs={_r(v)}", _render(outputs=v), "outputs")
        for v in (None, 42, [], ["color", 3], "depthh", {"color"}, b"color", ("color", None))
    ],
    *[(f"render msaa={_r(v)}", _render(msaa=v), "msaa") for v in (4.0, 2, 0, -4, "4", True, None, 8, NAN)],
    ("render msaa with outputs", _render(msaa=4, outputs=("color", "depth")), "msaa=1 only"),
    *[(f"render camera={_r(v)}", _render(camera=v), "camera") for v in ({"eye": (0, 0, 3)}, "cam", 4)],
    *[
        (f"render views={_r(v)}", _render(views=v), "views")
        for v in ("cams", 42, [42], [], iter([]), [shade.Camera(eye=(NAN, 0, 0))], shade.Camera(), {"a": 1})
    ],
    ("render views and camera", _render(views=[shade.Camera()], camera=shade.Camera()), "not both"),
    # --- Camera fields (through render's camera= and scene.camera) ---
    *[(f"camera eye={_r(v)}", _camera(eye=v), "camera.eye") for v in BAD_VECTORS],
    *[(f"camera target={_r(v)}", _camera(target=v), "camera.target") for v in BAD_VECTORS[:4]],
    *[(f"camera up={_r(v)}", _camera(up=v), "camera.up") for v in BAD_VECTORS[:4]],
    *[(f"camera fov_y={_r(v)}", _camera(fov_y=v), "fov") for v in (*BAD_NUMBERS, 0.0, -10.0, 180.0, 1e9)],
    *[(f"camera near={_r(v)}", _camera(near=v), "near") for v in (*BAD_NUMBERS, 0.0, -1.0)],
    *[(f"camera far={_r(v)}", _camera(far=v), "far") for v in (*BAD_NUMBERS[:3], 0.05, -1.0)],
    ("camera eye = target", _camera(eye=(0, 0, 0)), "camera"),
    ("camera up along view", _camera(up=(0, 0, 1)), "camera"),
    ("camera projection", _camera(projection="fisheye"), "projection"),
    *[
        (f"camera ortho_height={_r(v)}", _camera(projection="orthographic", ortho_height=v), "ortho_height")
        for v in (*BAD_NUMBERS[:5], 0.0, -2.0)
    ],
    *[(f"camera fx={_r(v)}", _camera(fx=v, fy=50.0, cx=8.0, cy=6.0), "fx") for v in (*BAD_NUMBERS[:5], 0.0)],
    ("camera intrinsics missing", _camera(fx=50.0), "intrinsics"),
    *[
        (
            f"camera intrinsics_size={_r(v)}",
            _camera(fx=50.0, fy=50.0, cx=8.0, cy=6.0, intrinsics_size=v),
            "intrinsics_size",
        )
        for v in ((0, 0), (16.0, 12), "16x12", (16,))
    ],
    # --- Scene fields ---
    *[(f"scene.background={_r(v)}", _set_scene("background", v), "background") for v in BAD_COLOURS],
    *[(f"scene.ambient={_r(v)}", _set_scene("ambient", v), "ambient") for v in BAD_COLOURS],
    *[(f"scene.model={_r(v)}", _set_scene("model", v), "model") for v in ("toon", None, 3)],
    *[
        (f"scene.size={_r(v)}", _with(lambda s, v=v: setattr(s, "size", v)), "size")
        for v in ((0, 0), (16.0, 16), None, "512x512", (-4, 4))
    ],
    *[(f"scene.camera={_r(v)}", _set_scene("camera", v), "camera") for v in (None, "cam", 3)],
    *[(f"scene.lights={_r(v)}", _set_scene("lights", v), "lights") for v in (None, [None], [42], "light")],
    ("scene.lights nine", _set_scene("lights", [shade.PointLight((0, 0, 3))] * 9), "lights"),
    *[(f"scene.roots={_r(v)}", _set_scene("roots", v), "node") for v in (None, [None], [42], "node")],
    # --- lights ---
    *[
        (f"point position={_r(v)}", _set_scene("lights", [shade.PointLight(v)]), "lights[0].position")
        for v in BAD_VECTORS
    ],
    *[
        (
            f"point color={_r(v)}",
            _set_scene("lights", [shade.PointLight((0, 0, 3), color=v)]),
            "lights[0].color",
        )
        for v in BAD_COLOURS
    ],
    *[
        (
            f"point attenuation={_r(v)}",
            _set_scene("lights", [shade.PointLight((0, 0, 3), attenuation=v)]),
            "attenuation",
        )
        for v in ((0, 0, 0), (-1, 0, 0), (NAN, 0, 0), (1, 0), "1,0,0")
    ],
    *[
        (f"directional direction={_r(v)}", _set_scene("lights", [shade.DirectionalLight(v)]), "direction")
        for v in ((0, 0, 0), *BAD_VECTORS)
    ],
    # --- nodes ---
    *[(f"node.material={_r(v)}", _set_node("material", v), "material") for v in (None, "red", 42)],
    *[
        (f"node.{f}={_r(v)}", _set_node(f, v), f)
        for f in ("translate", "rotate", "scale")
        for v in BAD_VECTORS
    ],
    ("node.scale zero", _set_node("scale", (0, 0, 0)), "node"),
    *[
        (f"node.matrix={_r(v)}", _set_node("matrix", v), "matrix")
        for v in (np.full((4, 4), NAN), np.eye(3), "eye", np.eye(4) * 1e39, [[1, 2], [3, 4]])
    ],
    *[(f"node.model={_r(v)}", _set_node("model", v), "model") for v in ("toon", 3)],
    *[(f"node.interpolation={_r(v)}", _set_node("interpolation", v), "interpolation") for v in ("cubic", 2)],
    *[(f"node.name={_r(v)}", _set_node("name", v), "name") for v in (42, None)],
    *[(f"node.mesh={_r(v)}", _set_node("mesh", v), "mesh") for v in ("sphere", 42)],
    *[(f"node.children={_r(v)}", _set_node("children", v), "node") for v in (None, [42], "kids")],
    ("node in a cycle", _with(lambda s: _node(s).children.append(_node(s))), "reached twice"),
    ("node under two parents", _with(lambda s: s.roots.append(_node(s))), "reached twice"),
    # --- materials ---
    *[
        (f"material.{f}={_r(v)}", _set_material(f, v), f)
        for f in ("emissive", "ambient", "diffuse", "specular")
        for v in BAD_COLOURS
    ],
    *[
        (f"material.shininess={_r(v)}", _set_material("shininess", v), "shininess")
        for v in (*BAD_NUMBERS, -1.0, 1e39, 2e6)
    ],
    *[(f"material.texture={_r(v)}", _set_material("texture", v), "texture") for v in ("tex.png", 42)],
    # --- hand-built meshes and textures ---
    ("mesh faces out of range", _mesh_render(faces=np.array([[0, 1, 3]])), "out of range"),
    ("mesh faces negative", _mesh_render(faces=np.array([[0, 1, -1]])), "out of range"),
    ("mesh faces float", _mesh_render(faces=np.array([[0.0, 1.0, 2.0]])), "mesh.faces"),
    ("mesh faces wrong shape", _mesh_render(faces=np.array([0, 1, 2])), "mesh.faces"),
    ("mesh no faces", _mesh_render(faces=np.zeros((0, 3), int)), "no triangles"),
    (
        "mesh positions NaN",
        _mesh_render(positions=np.array([[NAN, 0, 0], [1, 0, 0], [0, 1, 0]])),
        "not finite",
    ),
    (
        "mesh positions 1e39",
        _mesh_render(positions=np.array([[1e39, 0, 0], [1, 0, 0], [0, 1, 0]])),
        "float32",
    ),
    ("mesh positions (n, 2)", _mesh_render(positions=np.zeros((3, 2))), "mesh.positions"),
    ("mesh positions strings", _mesh_render(positions=[["a", "b", "c"]] * 3), "mesh.positions"),
    ("mesh positions ragged", _mesh_render(positions=[[0, 0, 0], [1, 0]]), "mesh.positions"),
    ("mesh normals rows", _mesh_render(normals=np.array([[0.0, 0, 1]] * 2)), "normals"),
    ("mesh normals NaN", _mesh_render(normals=np.array([[NAN, 0, 1]] * 3)), "normals"),
    ("mesh uvs shape", _mesh_render(uvs=np.zeros((3, 3))), "mesh.uvs"),
    ("mesh uvs rows", _mesh_render(uvs=np.zeros((2, 2))), "uvs"),
    ("mesh colors NaN", _mesh_render(colors=np.full((3, 3), NAN)), "colors"),
    ("mesh colors negative", _mesh_render(colors=np.full((3, 3), -1.0)), "colors"),
    ("texture texels float", lambda: Texture(np.zeros((4, 4, 4)), "t"), "texels"),
    ("texture texels RGB", lambda: Texture(np.zeros((4, 4, 3), np.uint8), "t"), "texels"),
    ("texture texels 0x0", lambda: Texture(np.zeros((0, 0, 4), np.uint8), "t"), "texels"),
    *[
        (
            f"texture wrap={_r(v)}",
            _set_material("texture", Texture(np.zeros((2, 2, 4), np.uint8), "t", v)),
            "wrap",
        )
        for v in (("bogus", "repeat"), "repeat", ("repeat",), None)
    ],
]


def _save(array, path="out.png", **kwargs):
    return lambda tmp: shade.save(tmp / path if isinstance(path, str) else path, array, **kwargs)


_COLOR = np.full((4, 4, 4), 0.5, np.float32)
_DEPTH = np.full((4, 4), 2.0, np.float32)
_IDS = np.zeros((4, 4), np.int32)
_NORMALS = np.zeros((4, 4, 3), np.float32)

SAVE_CASES = [
    *[(f"save path={_r(v)}", _save(_COLOR, v), "path") for v in (42, None, b"x.png", 3.5)],
    ("save path NUL", _save(_COLOR, "x\0.png"), "NUL"),
    ("save path suffix", _save(_COLOR, "x.txt"), "color output is written as"),
    *[
        (f"save array={_r(v)}", _save(v), "array")
        for v in (
            None,
            "img",
            [[1, 2], [3]],
            np.zeros(4),
            np.zeros((4, 4, 4), complex),
            np.array([[object()]]),
        )
    ],
    *[(f"save 0-pixel {s}", _save(np.zeros(s, np.float32)), "1x1") for s in ((0, 0, 4), (0, 4, 4), (4, 0))],
    *[(f"save colour {v}", _save(np.full((4, 4, 4), v, np.float32)), "non-finite") for v in (NAN, INF)],
    *[(f"save kind={_r(v)}", _save(_COLOR, kind=v), "kind") for v in ("bogus", 3, ["color"])],
    ("save kind mismatch", _save(_DEPTH, kind="color"), "color array is (H, W, 4)"),
    ("save RGB without kind", _save(np.zeros((4, 4, 3), np.float32)), "kind='normal'"),
    ("save depth negative png", _save(_DEPTH - 3.0, "d.png"), "negative"),
    ("save depth over 16 bits", _save(_DEPTH * 1e5, "d.png"), "exceeds 16 bits"),
    *[
        (f"save depth_scale={_r(v)}", _save(_DEPTH, "d.png", depth_scale=v), "depth_scale")
        for v in (0, 0.0, -1.0, NAN, INF, "1000", True, None)
    ],
    ("save depth NaN", _save(np.full((4, 4), NAN, np.float32), "d.npy"), "non-finite"),
    ("save id -7 png", _save(_IDS - 7, "i.png"), "-1..65534"),
    ("save id 65535 png", _save(_IDS + 65535, "i.png"), "-1..65534"),
    ("save id float", _save(_DEPTH, "i.png", kind="id"), "integers"),
    ("save normal 2 png", _save(_NORMALS + 2.0, "n.png", kind="normal"), "[-1, 1]"),
    ("save normal shape", _save(_COLOR, "n.png", kind="normal"), "(H, W, 3)"),
    *[(f"save bits={_r(v)}", _save(_COLOR, bits=v), "bits") for v in (12, 16.0, "16", True, None, 0)],
    *[(f"save transparent={_r(v)}", _save(_COLOR, transparent=v), "transparent") for v in ("yes", 1, None)],
    ("save linear", _save(_COLOR, linear="no"), "linear"),
    *[
        (f"save background={_r(v)}", _save(_COLOR, transparent=True, background=v), "background")
        for v in ((NAN, 0, 0), "black", (0, 0), (1e39, 0, 0))
    ],
    ("save unknown option", _save(_COLOR, quality=9), "unknown option"),
    ("save depth unknown option", _save(_DEPTH, "d.npy", bits=16), "unknown option"),
]


def _assert_shade_error(call, named: str) -> str:
    try:
        result = call()
    except shade.ShadeError as exc:
        message = str(exc)
        assert "\n" not in message, message
        assert named.lower() in message.lower(), f"{message!r} does not name {named!r}"
        return message
    except BaseException as exc:  # the point: no other exception may escape
        pytest.fail(f"{type(exc).__name__} instead of ShadeError: {exc}")
    pytest.fail(f"accepted (returned {type(result).__name__}) instead of ShadeError naming {named!r}")


@pytest.mark.parametrize(("case", "call", "named"), CASES, ids=[c[0] for c in CASES])
def test_every_bad_argument_and_field_is_a_shade_error_naming_it(case, call, named):
    _assert_shade_error(call, named)


@pytest.mark.parametrize(("case", "call", "named"), SAVE_CASES, ids=[c[0] for c in SAVE_CASES])
def test_save_refuses_what_it_cannot_write_faithfully_and_writes_nothing(case, call, named, tmp_path):
    _assert_shade_error(lambda: call(tmp_path), named)
    assert not list(tmp_path.iterdir())


def test_the_corpus_covers_every_public_function_and_scene_class():
    # Every public callable and class has cases above (a new one must join the corpus).
    text = " ".join(c[0] for c in CASES + SAVE_CASES)
    for word in (
        "load",
        "render",
        "save",
        "camera",
        "scene.",
        "point",
        "directional",
        "node.",
        "material.",
        "mesh",
        "texture",
    ):
        assert word in text, word
    assert len(CASES) + len(SAVE_CASES) > 300


# --- inputs not in the corpus: hypothesis draws values for every field and argument ---------------------

_ANY = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=4),
    st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), max_size=5).map(tuple),
    st.lists(st.integers(-3, 3), max_size=4),
)
_FIELDS = [
    ("scene", "background"), ("scene", "ambient"), ("scene", "model"), ("scene", "size"),
    ("camera", "eye"), ("camera", "target"), ("camera", "up"), ("camera", "fov_y"), ("camera", "near"),
    ("camera", "far"), ("camera", "projection"), ("camera", "ortho_height"), ("camera", "fx"),
    ("node", "translate"), ("node", "rotate"), ("node", "scale"), ("node", "model"),
    ("node", "interpolation"), ("node", "matrix"), ("material", "emissive"), ("material", "ambient"),
    ("material", "diffuse"), ("material", "specular"), ("material", "shininess"),
    ("light", "position"), ("light", "color"), ("light", "attenuation"),
]  # fmt: skip
_ARGS = ["size", "model", "interpolation", "outputs", "msaa"]


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(
    st.lists(st.tuples(st.sampled_from(_FIELDS), _ANY), min_size=1, max_size=3), st.sampled_from(_ARGS), _ANY
)
def test_any_values_are_rendered_finite_or_refused_with_a_shade_error(changes, arg, value):
    scene = _scene()
    scene.lights = [shade.PointLight((2.0, 2.0, 3.0))]
    owners = {"scene": scene, "camera": scene.camera, "node": _node(scene),
              "material": _node(scene).material, "light": scene.lights[0]}  # fmt: skip
    for (owner, field), v in changes:
        setattr(owners[owner], field, v)
    kwargs = {"size": (16, 12), arg: value}
    try:
        result = shade.render(scene, **kwargs)
    except shade.ShadeError as exc:
        assert "\n" not in str(exc)
        return
    arrays = result if isinstance(result, tuple) else (result,)
    for a in arrays:
        assert np.isfinite(a).all()


_VALUES = st.sampled_from([0.0, 0.5, 1.0, -1.0, -7.0, 65.535, 65.536, 1e5, 1e39, NAN, INF, -INF])


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(
    st.sampled_from(["d.png", "d.npy", "i.png", "i.npy"]),
    st.sampled_from([np.float32, np.float64, np.int32, np.int64, np.uint16, np.bool_]),
    st.lists(_VALUES, min_size=1, max_size=4),
    st.sampled_from([None, 1000.0, 1.0, 0.0, -1.0, NAN]),
)
def test_a_saved_depth_or_id_reads_back_as_given_or_is_refused(tmp_path_factory, name, dtype, values, scale):
    with np.errstate(all="ignore"):
        array = np.resize(np.asarray(values, np.float64), (2, 3)).astype(dtype)
    path = tmp_path_factory.mktemp("save") / name
    kind = "depth" if name.startswith("d") else "id"
    options = {} if scale is None or kind == "id" else {"depth_scale": scale}
    try:
        shade.save(path, array, kind=kind, **options)
    except shade.ShadeError as exc:
        assert "\n" not in str(exc) and not path.exists()
        return
    if path.suffix == ".npy":
        np.testing.assert_array_equal(np.load(path), array)
        return
    from PIL import Image

    stored = np.asarray(Image.open(path)).astype(np.int64)
    if kind == "id":
        expected = array.astype(np.int64) + 1
    else:
        expected = np.round(array.astype(np.float64) * (1000.0 if scale is None else scale)).astype(np.int64)
    np.testing.assert_array_equal(stored, expected)  # what was written is what was given, not wrapped
