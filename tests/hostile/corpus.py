"""A hostile corpus of inputs, built into a folder by code (FIFOs, sockets, device links and sparse files
cannot be committed as files): every class of "a path a file names" that shade render and shade batch
must refuse or survive without hanging, without reading outside ``--confine`` and without a traceback.

Each ``Case`` builds its files into an empty folder and says what INPUT to render, which extra options to
give, and what must happen: ``error`` (exit 1, one line matching ``pattern``, no image) or ``note`` (the
image is written and a note matches ``pattern``). ``tests/test_hostile_paths.py`` runs every case
through ``shade render`` and ``shade batch`` in subprocesses with timeouts, so a hang fails.
"""

import json
import os
import socket
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

QUAD_OBJ = """v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
usemtl red
f 1/1 2/2 3/3
f 1/1 3/3 4/4
"""


def png(width: int = 2, height: int = 2, rgba=(200, 30, 30, 255)) -> bytes:
    """A valid RGBA PNG of one colour."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    row = b"\0" + bytes(rgba) * width
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    idat = zlib.compress(row * height)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


def obj_with_mtl(d: Path, mtllib: str = "quad.mtl", map_kd: str | None = "t.png") -> Path:
    (d / "quad.obj").write_text(f"mtllib {mtllib}\n" + QUAD_OBJ)
    if mtllib == "quad.mtl":
        (d / "quad.mtl").write_text("newmtl red\nKd 0.8 0.1 0.1\n" + (f"map_Kd {map_kd}\n" if map_kd else ""))
    if map_kd == "t.png":
        (d / "t.png").write_bytes(png())
    return d / "quad.obj"


def gltf(d: Path, buffer_uri: str = "quad.bin", image_uri: str | None = "t.png", name="quad.gltf") -> Path:
    """A textured quad as a .gltf with an external buffer (positions, UVs, indices) and image."""
    positions = struct.pack("<12f", -1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0)
    uvs = struct.pack("<8f", 0, 1, 1, 1, 1, 0, 0, 0)
    indices = struct.pack("<6H", 0, 1, 2, 0, 2, 3)
    blob = positions + uvs + indices
    if buffer_uri == "quad.bin":
        (d / "quad.bin").write_bytes(blob)
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "quad"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2,
                                    "material": 0}]}],
        "materials": [{"name": "m", "pbrMetallicRoughness": {"metallicFactor": 0.0}}],
        "buffers": [{"uri": buffer_uri, "byteLength": len(blob)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 32},
                        {"buffer": 0, "byteOffset": 80, "byteLength": 12}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-1, -1, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
    }  # fmt: skip
    if image_uri is not None:
        doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
        doc["textures"] = [{"source": 0}]
        doc["images"] = [{"uri": image_uri}]
        if image_uri == "t.png":
            (d / "t.png").write_bytes(png())
    (d / name).write_text(json.dumps(doc))
    return d / name


def scene(d: Path, body: str, name: str = "s.toml") -> Path:
    (d / name).write_text(body)
    return d / name


def fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def unix_socket(path: Path) -> Path:
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(path))
    s.close()  # the socket file stays
    return path


def sparse(path: Path, size: int) -> Path:
    with open(path, "wb") as f:
        f.truncate(size)
    return path


def outside(d: Path) -> Path:
    """A folder beside the confined one, with an MTL, a texture, a buffer and a mesh in it."""
    o = d.parent / f"{d.name}-outside"
    o.mkdir(exist_ok=True)
    (o / "x.mtl").write_text("newmtl red\nKd 0.1 0.9 0.1\n")
    (o / "t.png").write_bytes(png(rgba=(10, 250, 10, 255)))
    gltf(o)  # quad.gltf + quad.bin + t.png
    obj_with_mtl(o)
    return o


@dataclass
class Case:
    id: str
    klass: str  # what kind of attack (the test ids group by it)
    build: Callable[[Path], Path]  # makes the files in an empty folder, returns the INPUT
    expect: str  # "error" or "note"
    pattern: str  # regular expression the error line or a note must match
    confine: bool = False  # render with --confine <the folder>
    options: list[str] = field(default_factory=list)


def _fifo_scene_mesh(d: Path) -> Path:
    fifo(d / "p.obj")
    return scene(d, '[[nodes]]\nmesh = "p.obj"\n')


def _scene_texture(target: Callable[[Path], object]):
    def build(d: Path) -> Path:
        target(d)
        return scene(d, '[[nodes]]\nmesh = { shape = "plane" }\nmaterial = { texture = "p.png" }\n')

    return build


def _link(d: Path, name: str, to: str) -> None:
    (d / name).symlink_to(to)


CASES = [
    # --- kinds of file: a FIFO, a device, a socket, a folder, wherever a file is named ---------------
    Case("fifo-input", "kind", lambda d: fifo(d / "p.obj"), "error", r"p\.obj: is a FIFO"),
    Case("fifo-scene-input", "kind", lambda d: fifo(d / "p.toml"), "error", r"p\.toml: is a FIFO"),
    Case("fifo-scene-mesh", "kind", _fifo_scene_mesh, "error", r"nodes\[0\]\.mesh: .*p\.obj: is a FIFO"),
    Case("fifo-scene-texture", "kind", _scene_texture(lambda d: fifo(d / "p.png")), "error",
         r"material\.texture: .*p\.png: is a FIFO"),
    Case("fifo-mtllib", "kind", lambda d: (fifo(d / "p.mtl"), obj_with_mtl(d, mtllib="p.mtl"))[1], "note",
         r"material library p\.mtl is a FIFO"),
    Case("fifo-map-kd", "kind", lambda d: (fifo(d / "p.png"), obj_with_mtl(d, map_kd="p.png"))[1], "note",
         r"p\.png: is a FIFO .*rendering it untextured"),
    Case("fifo-gltf-buffer", "kind", lambda d: (fifo(d / "p.bin"), gltf(d, buffer_uri="p.bin"))[1],
         "error", r"quad\.gltf: cannot read mesh \(.*p\.bin: is a FIFO"),
    Case("fifo-gltf-image", "kind", lambda d: (fifo(d / "p.png"), gltf(d, image_uri="p.png"))[1], "note",
         r"p\.png: is a FIFO"),
    Case("link-to-fifo-texture", "kind",
         _scene_texture(lambda d: (fifo(d / "real"), _link(d, "p.png", "real"))), "error",
         r"material\.texture: .*p\.png: is a FIFO"),
    Case("devzero-input", "kind", lambda d: (_link(d, "z.obj", "/dev/zero"), d / "z.obj")[1], "error",
         r"z\.obj: is a character device"),
    Case("devzero-mtllib", "kind", lambda d: obj_with_mtl(d, mtllib="/dev/zero"), "note",
         r"material library /dev/zero is a character device"),
    Case("devzero-map-kd", "kind", lambda d: obj_with_mtl(d, map_kd="/dev/zero"), "note",
         r"/dev/zero: is a character device"),
    Case("devzero-gltf-buffer", "gltf-folder", lambda d: gltf(d, buffer_uri="/dev/zero"), "error",
         r"cannot read mesh \(/dev/zero: leads outside the glTF file's folder"),
    Case("devzero-gltf-image", "gltf-folder", lambda d: gltf(d, image_uri="/dev/zero"), "note",
         r"/dev/zero: leads outside the glTF file's folder"),
    Case("link-devzero-gltf-buffer", "kind",
         lambda d: (_link(d, "z.bin", "/dev/zero"), gltf(d, buffer_uri="z.bin"))[1], "error",
         r"leads outside the glTF file's folder"),
    Case("dotdot-gltf-buffer", "gltf-folder",
         lambda d: (outside(d), gltf(d, buffer_uri=f"../{d.name}-outside/quad.bin"))[1], "error",
         r"leads outside the glTF file's folder"),
    Case("scheme-gltf-image", "gltf-folder", lambda d: gltf(d, image_uri="file:///etc/passwd"), "note",
         r"a URI with a scheme"),
    Case("http-gltf-buffer", "gltf-folder", lambda d: gltf(d, buffer_uri="http://127.0.0.1:9/b.bin"),
         "error", r"a URI with a scheme"),
    Case("fifo-gltf-link-inside", "kind",
         lambda d: (fifo(d / "p.bin"), _link(d, "l.bin", "p.bin"), gltf(d, buffer_uri="l.bin"))[2],
         "error", r"l\.bin: is a FIFO"),
    Case("devzero-scene-texture", "kind",
         lambda d: scene(d, '[[nodes]]\nmesh = { shape = "plane" }\nmaterial = { texture = "/dev/zero" }\n'),
         "error", r"/dev/zero: is a character device"),
    Case("socket-texture", "kind", _scene_texture(lambda d: unix_socket(d / "p.png")), "error",
         r"p\.png: is a socket"),
    Case("folder-mtllib", "kind", lambda d: ((d / "p.mtl").mkdir(), obj_with_mtl(d, mtllib="p.mtl"))[1],
         "note", r"material library p\.mtl is a folder"),
    # --- sizes: declared by the file system, refused before a byte is read ---------------------------
    Case("sparse-3gib-mesh", "size", lambda d: sparse(d / "big.obj", 3 * 2**30), "error",
         r"big\.obj: file is 3,072\.0 MiB; at most 2,048 MiB"),
    Case("sparse-texture", "size", _scene_texture(lambda d: sparse(d / "p.png", 600 * 2**20)), "error",
         r"p\.png: texture file is 600\.0 MiB; at most 512 MiB"),
    Case("sparse-mtllib", "size", lambda d: (sparse(d / "p.mtl", 3 * 2**30), obj_with_mtl(d, "p.mtl"))[1],
         "note", r"material library p\.mtl .*3,072\.0 MiB"),
    # --- confinement: every path a file names, checked on the opened file ----------------------------
    Case("confine-mtllib", "confine",
         lambda d: (outside(d), obj_with_mtl(d, mtllib=f"../{d.name}-outside/x.mtl"))[1],
         "error", r"outside --confine", confine=True),
    Case("confine-map-kd", "confine",
         lambda d: (outside(d), obj_with_mtl(d, map_kd=f"../{d.name}-outside/t.png"))[1],
         "error", r"outside --confine", confine=True),
    Case("confine-gltf-input-buffer", "confine",
         lambda d: (outside(d), _link(d, "m.gltf", f"../{d.name}-outside/quad.gltf"),
                    scene(d, '[[nodes]]\nmesh = "m.gltf"\n'))[2],
         "error", r"outside --confine", confine=True),
    Case("confine-link-mtllib", "confine",
         lambda d: (outside(d), _link(d, "l.mtl", f"../{d.name}-outside/x.mtl"), obj_with_mtl(d, "l.mtl"))[2],
         "error", r"outside --confine", confine=True),
    Case("confine-scene-mesh-mtllib", "confine",
         lambda d: (outside(d), _link(d, "m.obj", f"../{d.name}-outside/quad.obj"),
                    scene(d, '[[nodes]]\nmesh = "m.obj"\n'))[2],
         "error", r"outside --confine", confine=True),
    Case("confine-absolute-devzero", "confine", lambda d: obj_with_mtl(d, mtllib="/dev/zero"), "error",
         r"outside --confine", confine=True),
]  # fmt: skip
