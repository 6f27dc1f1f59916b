"""glTF's ``EXT_mesh_gpu_instancing``: a node drawing its mesh once per instance, each instance's
TRANSLATION, ROTATION and SCALE read from accessors. trimesh (5.2.5) keeps the extension's JSON in the
node's metadata and draws the mesh once; shade reads the accessors itself, from the file's own bytes (a
GLB's binary chunk) or the buffers it names (read through ``paths.read_input``, inside the file's
folder, or a ``data:`` URI), and makes each instance a child of the node, sharing its mesh, so the
renderer draws them with one instanced draw. An instance's transform is T · R · S made exactly as
trimesh makes a node's from its translation, rotation and scale, so a file of instances draws the same
image, byte for byte, as the same file with one plain child node per instance.

Everything the extension says is checked, and anything wrong is one line naming the node, the attribute
and the problem: an accessor that does not exist, of the wrong type or component type, sparse, without
a buffer view, reading past its view or buffer; attributes of different counts; a value that is not
finite; a rotation that is not a unit quaternion; a buffer that cannot be read.
"""

import base64
import binascii
import struct
from pathlib import Path
from urllib.parse import unquote

import numpy as np

from renderer.errors import ShadeError
from renderer.io import paths
from renderer.io.paths import short, show
from renderer.scene import memory

EXTENSION = "EXT_mesh_gpu_instancing"
# componentType → (struct code, bytes, the divisor of a normalized integer)
_COMPONENTS = {5120: ("i1", 1, 127.0), 5122: ("i2", 2, 32767.0), 5126: ("f4", 4, None)}
_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
# The extension's table: each attribute's accessor type and component types.
ATTRIBUTES = {
    "TRANSLATION": ("VEC3", (5126,)),
    "ROTATION": ("VEC4", (5126, 5120, 5122)),
    "SCALE": ("VEC3", (5126,)),
}
_NAMES = {5126: "float", 5120: "normalized byte", 5122: "normalized short"}
UNIT_TOLERANCE = 1e-3  # how far from 1 a rotation's length may be (glTF asks for unit quaternions)
_EYE = np.eye(4)


class _Problem(Exception):
    """One thing wrong with the extension (turned into a ShadeError naming the file and node)."""


def instance_matrices(ext, ctx: dict, path: Path, node: str, room: int) -> list[np.ndarray]:
    """Each instance's transform (the node's local frame from the instance's), in order. ``ctx``: the
    glTF's JSON (``doc``) and bytes (``data``) and a cache of its buffers; ``room``: how many more
    nodes the file may have."""
    try:
        columns = _attributes(ext, ctx, path)
        count = len(next(iter(columns.values())))
        if count > room:
            raise _Problem(f"{count:,} instances: more than the {room:,} nodes a file may still have")
        where = f"{short(path)}: node {show(node)}: {count:,} instances"
        memory.check_fits(where, {"nodes": count * memory.NODE_BYTES}, "use fewer")
        return _matrices(columns, count)
    except _Problem as exc:
        raise ShadeError(f"{short(path)}: node {show(node)}: {EXTENSION}: {exc}") from None


def check_file(ctx: dict, path: Path) -> None:
    """Every node's extension checked before trimesh reads the file: trimesh reads every accessor, and
    a broken one of the extension's would fail inside it with a message that names neither."""
    nodes = ctx["doc"].get("nodes")
    for i, node in enumerate(nodes if isinstance(nodes, list) else []):
        extensions = node.get("extensions") if isinstance(node, dict) else None
        if isinstance(extensions, dict) and EXTENSION in extensions:
            try:
                _attributes(extensions[EXTENSION], ctx, path)
            except _Problem as exc:
                name = node.get("name", str(i))
                raise ShadeError(f"{short(path)}: node {show(name)}: {EXTENSION}: {exc}") from None


def _attributes(ext, ctx: dict, path: Path) -> dict[str, np.ndarray]:
    attributes = ext.get("attributes") if isinstance(ext, dict) else None
    if not isinstance(attributes, dict):
        raise _Problem(f"expected attributes {{TRANSLATION, ROTATION, SCALE: accessor}}, got {show(ext)}")
    unknown = [name for name in attributes if name not in ATTRIBUTES and not str(name).startswith("_")]
    if unknown:
        raise _Problem(f"unknown attribute {show(unknown[0])} (expected TRANSLATION, ROTATION, SCALE)")
    columns = {
        name: _accessor(ctx, attributes[name], name, path) for name in ATTRIBUTES if name in attributes
    }
    if not columns:
        raise _Problem("no TRANSLATION, ROTATION or SCALE attribute")
    counts = {name: len(values) for name, values in columns.items()}
    if len(set(counts.values())) > 1:
        raise _Problem(
            "attributes of different counts: " + ", ".join(f"{n} {c:,}" for n, c in counts.items())
        )
    if "ROTATION" in columns:
        length = np.linalg.norm(columns["ROTATION"], axis=1)
        bad = np.flatnonzero(~(np.abs(length - 1.0) <= UNIT_TOLERANCE))
        if bad.size:
            i = int(bad[0])
            raise _Problem(f"ROTATION: instance {i} is not a unit quaternion (length {length[i]:.6g})")
    return columns


def _accessor(ctx: dict, index, name: str, path: Path) -> np.ndarray:
    """Accessor ``index`` of the file as (count, width) float64, checked for what ``name`` needs."""
    doc = ctx["doc"]
    accessors = doc.get("accessors") if isinstance(doc.get("accessors"), list) else []
    if type(index) is not int or not 0 <= index < len(accessors) or not isinstance(accessors[index], dict):
        raise _Problem(f"{name}: accessor {show(index)} does not exist (the file has {len(accessors)})")
    a = accessors[index]
    kind, allowed = ATTRIBUTES[name]
    what = f"{name}: accessor {index}"
    if a.get("type") != kind:
        raise _Problem(f"{what} is {show(a.get('type'))}, expected {kind}")
    component = a.get("componentType")
    if component not in allowed:
        names = " or ".join(_NAMES[c] for c in allowed)
        raise _Problem(f"{what} has componentType {show(component)}, expected {names}")
    if component != 5126 and a.get("normalized") is not True:
        raise _Problem(f"{what}: integer components must be normalized")
    count = a.get("count")
    if type(count) is not int or count < 1:
        raise _Problem(f"{what}: count must be a positive integer, got {show(count)}")
    if "sparse" in a:
        raise _Problem(f"{what} is sparse (not supported)")
    code, size, divisor = _COMPONENTS[component]
    width = _WIDTHS[kind]
    buffer, offset, stride = _view(ctx, a, what, size * width, count, path)
    raw = np.ndarray((count, width), np.dtype("<" + code), buffer, offset, (stride, size))
    values = raw.astype(np.float64)
    if divisor is not None:
        values = np.maximum(values / divisor, -1.0)
    bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
    if bad.size:
        raise _Problem(f"{name}: instance {int(bad[0])} is not finite: {show(values[bad[0]].tolist())}")
    return values


def _view(ctx: dict, a: dict, what: str, element: int, count: int, path: Path) -> tuple[bytes, int, int]:
    """(the buffer's bytes, where the accessor starts in them, its stride), every range checked."""
    views = ctx["doc"].get("bufferViews") if isinstance(ctx["doc"].get("bufferViews"), list) else []
    index = a.get("bufferView")
    if index is None:
        raise _Problem(f"{what} has no bufferView")
    if type(index) is not int or not 0 <= index < len(views) or not isinstance(views[index], dict):
        raise _Problem(f"{what}: bufferView {show(index)} does not exist (the file has {len(views)})")
    view = views[index]
    start, length = view.get("byteOffset", 0), view.get("byteLength")
    stride, offset = view.get("byteStride", element), a.get("byteOffset", 0)
    for key, value in (("byteOffset", start), ("byteLength", length), ("byteStride", stride)):
        if type(value) is not int or value < 0:
            raise _Problem(
                f"{what}: bufferView {index}.{key} must be a non-negative integer, got {show(value)}"
            )
    if type(offset) is not int or offset < 0:
        raise _Problem(f"{what}.byteOffset must be a non-negative integer, got {show(offset)}")
    if stride < element:
        raise _Problem(f"{what}: bufferView {index}.byteStride {stride} is less than an element ({element})")
    if offset + stride * (count - 1) + element > length:
        raise _Problem(f"{what}: {count:,} elements read past the end of bufferView {index} ({length} bytes)")
    buffer = _buffer(ctx, view.get("buffer"), path)
    if start + length > len(buffer):
        raise _Problem(f"{what}: bufferView {index} ends past its buffer ({len(buffer)} bytes)")
    return buffer, start + offset, stride


def _buffer(ctx: dict, index, path: Path) -> bytes:
    """Buffer ``index``'s bytes: a GLB's binary chunk, a ``data:`` URI, or a file beside the glTF."""
    cache = ctx.setdefault("buffers", {})
    if index in cache:
        return cache[index]
    buffers = ctx["doc"].get("buffers") if isinstance(ctx["doc"].get("buffers"), list) else []
    if type(index) is not int or not 0 <= index < len(buffers) or not isinstance(buffers[index], dict):
        raise _Problem(f"buffer {show(index)} does not exist (the file has {len(buffers)})")
    uri = buffers[index].get("uri")
    if uri is None:
        data = _glb_binary(ctx.get("data", b"")) if index == 0 else None
        if data is None:
            raise _Problem(f"buffer {index} has no uri and the file has no binary chunk")
    elif not isinstance(uri, str):
        raise _Problem(f"buffer {index}: uri must be a string, got {show(uri)}")
    elif uri.startswith("data:"):
        try:
            data = base64.b64decode(uri.partition(",")[2], validate=True)
        except (binascii.Error, ValueError):
            raise _Problem(f"buffer {index}: its data: URI is not valid base64") from None
    else:
        try:
            data = paths.read_input(paths.named_file(path.parent.absolute(), unquote(uri), True), what="file")
        except ShadeError as exc:
            raise _Problem(f"buffer {index}: {exc}") from None
    cache[index] = data
    return data


def _glb_binary(data: bytes) -> bytes | None:
    """A GLB's BIN chunk (the chunk after the JSON one), or None."""
    if data[:4] != b"glTF" or len(data) < 20:
        return None
    json_length = struct.unpack_from("<I", data, 12)[0]
    at = 20 + json_length
    if len(data) < at + 8:
        return None
    length, kind = struct.unpack_from("<II", data, at)
    return data[at + 8 : at + 8 + length] if kind == 0x004E4942 else None


def _matrices(columns: dict[str, np.ndarray], count: int) -> list[np.ndarray]:
    """T · R · S per instance, with trimesh's own functions in trimesh's order for a node's
    translation, rotation (XYZW, reordered to its WXYZ) and scale: the same bits as a plain node's."""
    from trimesh import transformations

    t, r, s = (columns.get(name) for name in ATTRIBUTES)
    out = []
    for i in range(count):
        m = _EYE
        if t is not None:
            m = np.dot(m, transformations.translation_matrix(t[i]))
        if r is not None:
            m = np.dot(m, transformations.quaternion_matrix(r[i][[3, 0, 1, 2]]))
        if s is not None:
            m = np.dot(m, np.diag(np.concatenate((s[i], [1.0]))))
        out.append(m)
    return out
