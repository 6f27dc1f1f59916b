"""``shade web``: a scene as one self-contained HTML page that draws it with the browser's WebGPU.

The page carries everything it needs and fetches nothing: the include-resolved WGSL of ``wgsl/`` (the
one loader, the same files the native renderer compiles), the mesh buffers (base64, in the layouts of
``renderer/gpu/mesh_buffers.py``), the Model and Material blocks packed by ``renderer/shading/uniforms.py``,
the byte layout of the Camera and Lights blocks its script fills as the view changes, the override
constants of ``renderer/shading/specialize.py``, and every shader variant a node can be drawn with
(``renderer/shading/variants.py``: its WGSL module, entry points, vertex layout and fixed constants) with
the table of which variant each model, interpolation and texturing draws — the models' rules are data
here, not code — and, where nodes share a mesh, the native renderer's instanced groups with their
Instance blocks and wgsl/cull.wgsl (``web_instances.py``). The script (``page/page.js``, with
``page/instancing.js`` and ``page/scanline.js``) only sets up WebGPU, buffers, uniforms, dispatches and
input; no shading is written in JavaScript.
"""

import base64
import dataclasses
import json
import re
from importlib import resources
from pathlib import Path

import numpy as np

from renderer.app import web_instances
from renderer.errors import ShadeError
from renderer.gpu.frame import Renderer
from renderer.gpu.mesh_buffers import vertex_arrays
from renderer.scene.lights import MAX_LIGHTS, PointLight
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.meshes import Mesh, retessellated
from renderer.scene.scene import Scene
from renderer.scene.textures import Texture
from renderer.shading import specialize, uniforms
from renderer.shading.variants import MODELS, ShaderVariant, VertexLayout, all_variants, variant

# Tessellation steps offered for built-in shapes (icosphere subdivisions ± step, segments × 2^step).
STEPS = (-2, -1, 0, 1, 2, 3)
# A finer step is embedded only while all nodes together stay under this many triangles at that step.
STEP_TRIANGLES = 200_000
# Past this much embedded data a page is too heavy for a browser tab to open comfortably.
MAX_PAGE_BYTES = 256 * 2**20

# The uniform blocks the page's script fills itself (Model and Material come packed from Python).
BLOCKS = (uniforms.CAMERA, uniforms.LIGHTS, uniforms.MATERIAL)

KINDS = ("plain", "textured")  # untextured and textured pipelines (another vertex layout, bind group 2)


def layout_name(layout: VertexLayout) -> str:
    """The page's name of a vertex layout: ``smooth``, ``flat_textured``, ..."""
    return layout.name.lower()


def _variant_entry(shader: ShaderVariant) -> dict:
    """A variant as the page builds its pipelines: the module, its entry points and vertex layout, and
    the override values it fixes on the 8-bit canvas and on the float target readFloat draws into."""
    return {
        "wgsl": shader.source(),
        "entry_points": list(shader.entry_points),
        "layout": layout_name(shader.vertex_layout),
        "constants": {"display": shader.constants(True), "float": shader.constants(False)},
    }


def _variants() -> tuple[dict, dict]:
    """(every variant the page draws with — no depth/normal/id outputs there — by name; the name drawn
    for each model, interpolation and kind, the models' rules applied by ``variant()``)."""
    # The instanced variants come with the page's instanced draws (web_instances.py), where it has any.
    entries = {v.name: _variant_entry(v) for v in all_variants() if not (v.outputs or v.instanced)}
    table = {
        m.value: {
            i.value: {kind: variant(m, i, kind == "textured").name for kind in KINDS} for i in Interpolation
        }
        for m in ShadingModel
    }
    return entries, table


# What each model computes where, and what it cannot show (the course's wording, shortened).
CAPTIONS = {
    "flat": "Flat (Lambert): the lighting equation once per triangle, with the triangle's geometric "
    "normal and L, V at its centroid; every pixel of a triangle gets that one colour. It cannot show a "
    "curved surface: the facets stay visible, and a highlight inside a triangle is lost.",
    "gouraud": "Gouraud: the equation at each vertex with the vertex normal; the rasterizer interpolates "
    "the colours across the triangle. Smooth shading, but a highlight that falls between vertices is "
    "missed or smeared into a star, and Mach bands show along the edges.",
    "phong": "Phong: position and normal interpolated across the triangle, the normal renormalized, and "
    "the equation evaluated at every pixel. Highlights inside triangles appear; the silhouette is still "
    "the polygon's, since only the shading is smooth, not the geometry.",
}


def _b64(array: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(array).tobytes()).decode("ascii")


def _mesh_entry(mesh: Mesh) -> dict:
    """The mesh's buffers in every vertex layout a node may draw it with (any node can be switched to any
    model in the page; the textured layouts only where the mesh has texture coordinates or colours)."""
    textured = mesh.uvs is not None or mesh.colors is not None
    entry: dict = {"triangles": int(mesh.triangle_count)}
    for layout in VertexLayout:
        if layout.textured and not textured:
            continue
        vertices, indices = vertex_arrays(mesh, layout)
        entry[layout_name(layout)] = {
            "vertices": _b64(vertices.astype("<f4")),
            "indices": _b64(indices.astype("<u4")),
            "count": int(indices.size),
        }
    return entry


def _texture_entry(texture: Texture) -> dict:
    """An sRGB RGBA8 texture with the mip chain the native renderer uploads, and its wrap modes."""
    return {
        "name": texture.source.rsplit("/", 1)[-1],
        "size": list(texture.size),
        "wrap": list(texture.wrap),
        "mips": [_b64(level.astype(np.uint8)) for level in texture.mips],
    }


def _tessellations(meshes: list[Mesh]) -> tuple[list[int], list[list[int]], list[Mesh]]:
    """(offered steps, per node the index into the unique meshes for each step, the unique meshes).

    A node that is not a built-in shape keeps its mesh at every step; a step is offered only while the
    whole scene stays under STEP_TRIANGLES there (step 0, the scene as loaded, always)."""
    unique: list[Mesh] = []
    keys: dict = {}

    def index(mesh: Mesh) -> int:
        key = id(mesh) if mesh.shape is None else repr(mesh.shape)
        if key not in keys:
            keys[key] = len(unique)
            unique.append(mesh)
        return keys[key]

    # retessellated depends on the shape alone: made once per shape and step, not once per node (10,000
    # copies of one sphere took 110 s here).
    made: dict[tuple[str, int], Mesh] = {}

    def at(mesh: Mesh, step: int) -> Mesh:
        if step == 0 or mesh.shape is None:
            return mesh
        key = (repr(mesh.shape), step)
        if key not in made:
            made[key] = retessellated(mesh, step)
        return made[key]

    rows: dict[int, tuple[int, ...]] = {}
    for step in STEPS:
        try:
            level = [at(m, step) for m in meshes]
        except ShadeError:
            continue  # too fine for this shape: not offered
        if step != 0 and sum(m.triangle_count for m in level) > STEP_TRIANGLES:
            continue
        rows[step] = tuple(index(mesh) for mesh in level)
    # A step that changes nothing (a cube; subdivisions already at 0) is not offered twice.
    kept: dict[tuple[int, ...], int] = {}
    for step in sorted(rows, key=abs):
        kept.setdefault(rows[step], step)
    steps = sorted(kept.values())
    table = [[rows[step][i] for step in steps] for i in range(len(meshes))]
    used = sorted({i for row in table for i in row})
    renumber = {old: new for new, old in enumerate(used)}
    return steps, [[renumber[i] for i in row] for row in table], [unique[i] for i in used]


def _light_orbit(scene: Scene) -> dict | None:
    """Where the demo's light animation moves the first world-space point light (None: none to move)."""
    movable = [isinstance(light, PointLight) and light.space == "world" for light in scene.lights]
    index = movable.index(True) if any(movable) else None
    if index is None:
        return None
    lo, hi = scene.bounds()
    return {
        "light": index,
        "centre": ((lo + hi) / 2).tolist(),
        "radius": max(float(np.linalg.norm(hi - lo)), 1e-9),
    }


def _light_entry(light) -> dict:
    """A light as the page's script packs it: a camera-space one keeps its camera-space values and says
    so (the script places it for its own orbiting camera each frame, as lights.in_world does); a world
    one is written as before (its page data unchanged). Is = intensity · color, folded here."""
    color = list(light.color) if light.intensity == 1.0 else [c * light.intensity for c in light.color]
    if isinstance(light, PointLight):
        position, attenuation = list(light.position), list(light.attenuation)
        entry = {"type": "point", "position": position, "attenuation": attenuation}
    else:
        entry = {"type": "directional", "direction": list(light.direction)}
    entry["color"] = color
    if light.space == "camera":
        entry["space"] = "camera"
    return entry


def _node_entry(scene: Scene, node, world, index: int, levels: list[int], textures: list[Texture]) -> dict:
    """A node as the page draws it: its pipeline's choices, its packed blocks, its mesh per step."""
    cull, front = specialize.culling(node.mesh.closed, world)
    return {
        "name": node.name,
        "model": ShadingModel(node.model or scene.model).value,
        "interpolation": Interpolation(node.interpolation or Interpolation.PERSPECTIVE).value,
        "cull": cull,
        "front": front,
        "constants": specialize.node_constants(node.material),
        "model_block": _b64(uniforms.pack_model(world, index)),
        "material_block": _b64(uniforms.pack_material(node.material)),
        "shininess": float(node.material.shininess),
        "meshes": levels,
        "texture": next((i for i, t in enumerate(textures) if t is Renderer.texture_of(node)), None),
    }


def page_data(scene: Scene, size: tuple[int, int], title: str, model: str | None = None) -> dict:
    """Everything the page's script reads, as JSON-ready data."""
    scene.validate()
    drawables = scene.drawables()
    if not drawables:
        raise ShadeError("the scene has no meshes: nothing to draw")
    steps, table, unique = _tessellations([node.mesh for node, _ in drawables])
    # What each node samples, as the native renderer decides (its texture, white for vertex colours).
    textures: list[Texture] = []
    for node, _ in drawables:
        texture = Renderer.texture_of(node)
        if texture is not None and all(t is not texture for t in textures):
            textures.append(texture)
    nodes = [
        _node_entry(scene, node, world, index, levels, textures)
        for index, ((node, world), levels) in enumerate(zip(drawables, table, strict=True))
    ]
    lights = [_light_entry(light) for light in scene.lights]
    variants, variant_of = _variants()
    data = {
        "title": title,
        "size": list(size),
        "model": model,
        "background": list(scene.background),
        "ambient": list(scene.ambient),
        "camera": dataclasses.asdict(scene.camera),
        "lights": lights,
        "max_lights": MAX_LIGHTS,
        "light_orbit": _light_orbit(scene),
        "layouts": {s.name: uniforms.layout(s) for s in BLOCKS},
        "frame_constants": specialize.frame_constants(scene),
        "variants": variants,
        "variant_of": variant_of,
        "vertex_layouts": {layout_name(layout): layout.buffer_layout for layout in VertexLayout},
        "textures": [_texture_entry(t) for t in textures],
        "steps": steps,
        "meshes": [_mesh_entry(m) for m in unique],
        "nodes": nodes,
        "captions": CAPTIONS,
        "notes": list(scene.notes),
        "rasterizer": str(scene.rasterizer),
        "scanline_mode": str(scene.scanline_mode),
        "scanline": _scanline_entry(),
    }
    grouped = web_instances.instancing(drawables, nodes, unique, len(steps), _variant_entry)
    if grouped is not None:  # absent where nothing is grouped: such a page's data is as before
        data["instancing"] = grouped
    return data


def _scanline_entry() -> dict:
    """What page/scanline.js needs to run the scanline rasterizer: its WGSL (the one loader's), the
    override values per model (renderer/gpu/scanline.py's), the vertex layout each model reads and its
    floats per vertex, and the byte layouts of the Raster and View blocks it fills."""
    from renderer.gpu.scanline import MODEL_CONSTANT, SHADED_BYTES, source
    from renderer.gpu.scanline_batches import TABLE_BYTES

    stride = {layout_name(layout): 9 if layout.flat else 6 for layout in VertexLayout if not layout.textured}
    return {
        "wgsl": source(),
        "constants": {
            m.value: {
                **MODELS[m].constants,
                "MODEL": MODEL_CONSTANT[m],
                "STRIDE": stride[layout_name(MODELS[m].attributes)],
            }
            for m in ShadingModel
        },
        "layout": {m.value: layout_name(MODELS[m].attributes) for m in ShadingModel},
        "stride": stride,
        "shaded_bytes": SHADED_BYTES,
        "table_bytes": TABLE_BYTES,
        "blocks": {s.name: uniforms.layout(s) for s in (*uniforms.SCANLINE, uniforms.INSTANCE)},
    }


def _resource(name: str) -> str:
    return resources.files("renderer.app.page").joinpath(name).read_text(encoding="utf-8")


def build_page(scene: Scene, size: tuple[int, int], title: str, model: str | None = None) -> str:
    """The whole HTML page as text."""
    data = json.dumps(page_data(scene, size, title, model), separators=(",", ":"))
    if len(data) > MAX_PAGE_BYTES:
        raise ShadeError(
            f"the page would hold {len(data) / 2**20:.0f} MiB of mesh data (at most "
            f"{MAX_PAGE_BYTES // 2**20} MiB): use a coarser mesh"
        )
    # Inside <script> only "</script" and "<!--" could end or confuse the block: escape every "<".
    data = data.replace("<", "\\u003c")
    values = {"TITLE": _html_escape(title), "STYLE": _resource("page.css"), "DATA": data}
    values["SCRIPT"] = _resource("page.js")
    values["SCANLINE"] = _resource("scanline.js")
    values["INSTANCING"] = _resource("instancing.js")
    values["PANELS"] = panel_labels()
    # One pass, so a placeholder-like string inside the data is never substituted.
    placeholder = r"\{\{(TITLE|STYLE|DATA|SCRIPT|SCANLINE|INSTANCING|PANELS)\}\}"
    return re.sub(placeholder, lambda m: values[m.group(1)], _resource("page.html"))


def panel_labels() -> str:
    """The side-by-side view's panel labels, as the demo's: the model and what it computes where."""
    label = '<div class="panel"><b>{}</b><span>{}</span></div>'
    return "".join(label.format(m.title, _html_escape(m.caption)) for m in ShadingModel)


def _html_escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


def write_page(path: Path, page: str) -> None:
    from renderer.io.image_io import write_bytes

    write_bytes(path, page.encode("utf-8"))
