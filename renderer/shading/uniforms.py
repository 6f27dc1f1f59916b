"""Every uniform struct, declared once: WGSL text and NumPy packing are both derived from here.

Layout follows the WGSL spec's alignment rules (§ memory layout: align/size per type; a struct's
alignment is its largest member's, its size rounded up to that; array stride = roundUp(align, size)).
Only ``vec4f`` and ``mat4x4f`` are used in practice, with scalars packed into ``.w``, so no padding
fields appear; the rules are implemented in general so the tests can check them on awkward types too.
"""

from dataclasses import dataclass

import numpy as np

from renderer.scene.lights import MAX_LIGHTS

# (size, align, numpy dtype of one element, element shape) for each WGSL host-shareable type we use.
_TYPES = {
    "f32": (4, 4, "<f4", ()),
    "u32": (4, 4, "<u4", ()),
    "vec2f": (8, 8, "<f4", (2,)),
    "vec3f": (12, 16, "<f4", (3,)),
    "vec4f": (16, 16, "<f4", (4,)),
    "vec4u": (16, 16, "<u4", (4,)),
    "mat4x4f": (64, 16, "<f4", (4, 4)),
}


def _round_up(align: int, n: int) -> int:
    return (n + align - 1) // align * align


@dataclass(frozen=True)
class Field:
    name: str
    type: "str | Struct"
    count: int | None = None  # an array of this many elements

    def size_align(self) -> tuple[int, int]:
        size, align = self.type.size_align() if isinstance(self.type, Struct) else _TYPES[self.type][:2]
        if self.count is None:
            return size, align
        return _round_up(align, size) * self.count, align

    def wgsl_type(self) -> str:
        base = self.type.name if isinstance(self.type, Struct) else self.type
        return base if self.count is None else f"array<{base}, {self.count}>"

    def numpy_format(self):
        if isinstance(self.type, Struct):
            fmt = (self.type.dtype, ())
        else:
            fmt = (np.dtype(_TYPES[self.type][2]), _TYPES[self.type][3])
        return (fmt[0], (self.count, *fmt[1])) if self.count is not None else fmt


class Struct:
    def __init__(self, name: str, fields: list[Field]):
        self.name, self.fields = name, fields
        self.offsets: dict[str, int] = {}
        offset, align = 0, 0
        for f in fields:
            f_size, f_align = f.size_align()
            offset = _round_up(f_align, offset)
            self.offsets[f.name] = offset
            offset += f_size
            align = max(align, f_align)
        self.align = align
        self.size = _round_up(align, offset)
        self.dtype = np.dtype(
            {
                "names": [f.name for f in fields],
                "formats": [np.dtype(f.numpy_format()) for f in fields],
                "offsets": [self.offsets[f.name] for f in fields],
                "itemsize": self.size,
            }
        )

    def size_align(self) -> tuple[int, int]:
        return self.size, self.align

    def wgsl(self) -> str:
        body = "\n".join(f"    {f.name}: {f.wgsl_type()}," for f in self.fields)
        return f"struct {self.name} {{\n{body}\n}};\n"

    def zeros(self) -> np.ndarray:
        return np.zeros((), dtype=self.dtype)


def split(v) -> tuple[np.ndarray, np.ndarray]:
    """float64 → (high, low) float32 parts with high + low ≈ v to about 2⁻⁴⁸ relative."""
    v = np.asarray(v, dtype=np.float64)
    high = v.astype(np.float32)
    return high, (v - high.astype(np.float64)).astype(np.float32)


def mat(m: np.ndarray) -> np.ndarray:
    """A float64 row-major 4×4 as WGSL stores mat4x4f: column-major, float32."""
    return np.ascontiguousarray(np.asarray(m, dtype=np.float64).T, dtype=np.float32)


# --- the structs the shaders use ---------------------------------------------------------------------

CAMERA = Struct(
    "Camera",
    [
        Field("clip_from_rel", "mat4x4f"),
        # xyz: the eye in the shader's space: the origin when rendering camera-relative (the default);
        # the absolute eye only in the naive world-space mode kept to measure what camera-relative fixes.
        Field("eye", "vec4f"),
        # The eye's world position as float32 high + low parts (relative-to-eye rendering: see MODEL).
        Field("eye_high", "vec4f"),
        Field("eye_low", "vec4f"),
        # xyz: the unit viewing direction in world space (view −Z): the depth output is
        # dot(position − eye, forward), the distance along it.
        Field("forward", "vec4f"),
    ],
)

LIGHT = Struct(
    "Light",
    [
        # xyz: position relative to the eye (w = 1) or travel direction (w = 0)
        Field("position_or_direction", "vec4f"),
        Field("color", "vec4f"),  # rgb: Is
        Field("attenuation", "vec4f"),  # xyz: c0, c1, c2
    ],
)

LIGHTS = Struct(
    "Lights",
    [
        Field("ambient", "vec4f"),  # rgb: Ia, w: number of lights in use
        Field("lights", LIGHT, MAX_LIGHTS),
    ],
)

MODEL = Struct(
    "Model",
    [
        # world_from_model without its translation, which travels as float32 high + low parts: the
        # shader forms (t_high − eye_high) + (t_low − eye_low), nearly float64-exact, so a node's block
        # does not change when only the camera moves (it is uploaded once, not every frame).
        Field("linear_from_model", "mat4x4f"),
        Field("normal_from_model", "mat4x4f"),  # inverse-transpose of the 3×3, in a mat4 to avoid padding
        Field("translation_high", "vec4f"),
        Field("translation_low", "vec4f"),  # w: the node's index in the scene's drawables (the id output)
    ],
)

MATERIAL = Struct(
    "Material",
    [
        Field("emissive", "vec4f"),  # ke
        Field("ambient", "vec4f"),  # ka
        Field("diffuse", "vec4f"),  # kd
        Field("specular", "vec4f"),  # rgb: ks, w: shininess n
    ],
)

ALL = [CAMERA, LIGHT, LIGHTS, MODEL, MATERIAL]

# One node of an instanced draw: its two blocks side by side in a storage buffer (wgsl/instance_bindings),
# packed by the same pack_model / pack_material, so an instanced node's shader sees the same bytes; and
# its bounding sphere for the cull pass (wgsl/cull.wgsl).
INSTANCE = Struct(
    "Instance",
    [
        Field("model", MODEL),
        Field("material", MATERIAL),
        # The sphere's world centre as float32 high + low parts (xyz; as the translation: relative to the
        # eye's high + low parts on the GPU); w of the high part: the radius in world units.
        Field("sphere_high", "vec4f"),
        Field("sphere_low", "vec4f"),
    ],
)

# The frame's frustum for the cull pass: the six inward planes (n, d) of the eye-relative space, |n| = 1,
# as frame.frustum_planes makes them for the CPU test.
FRUSTUM = Struct("Frustum", [Field("planes", "vec4f", 6)])

# What draw_indexed_indirect reads (WebGPU's GPUDrawIndexedIndirect layout); the cull pass writes
# instance_count, the rest is written once. base_vertex is an i32 there, always 0 here.
DRAW_ARGS = Struct(
    "DrawArgs",
    [
        Field(n, "u32")
        for n in ("index_count", "instance_count", "first_index", "base_vertex", "first_instance")
    ],
)

# The scanline rasterizer's own blocks (wgsl/scanline.wgsl, renderer/gpu/scanline.py), generated as a
# separate include so the model shaders' source (which the web page embeds) is unchanged.
RASTER = Struct(
    "Raster",
    [
        # A batch's totals: x nodes, y triangles, z vertices; w: the word of its mesh buffer where the
        # indices start (per node: scanline.wgsl's nodes)
        Field("counts", "vec4u"),
    ],
)

VIEW = Struct(
    "View",
    [
        Field("viewport", "vec4f"),  # x, y, width, height in target pixels
        Field("pass_index", "vec4u"),  # x: 0 depth, 1 owner, 2 colour; y: traced key + 1 (0: none)
    ],
)

SCANLINE = [RASTER, VIEW]


def pack_lights(lights, ambient, origin) -> np.ndarray:
    """The Lights block of world-space lights (``lights.in_world`` places camera-space ones for the
    frame's camera first); point lights are made relative to ``origin`` (the eye) in float64 first."""
    from renderer.scene.lights import PointLight

    block = LIGHTS.zeros()
    block["ambient"] = (*ambient, len(lights))
    for i, light in enumerate(lights):
        if light.space != "world":
            raise ValueError("pack_lights takes world-space lights: place them with lights.in_world")
        slot = block["lights"][i]
        if isinstance(light, PointLight):
            slot["position_or_direction"] = (*(np.asarray(light.position, dtype=np.float64) - origin), 1.0)
            slot["attenuation"] = (*light.attenuation, 0.0)
        else:
            slot["position_or_direction"] = (*light.direction, 0.0)
        slot["color"] = (*(np.asarray(light.color, dtype=np.float64) * light.intensity), 0.0)
    return block


def pack_camera(clip_from_rel: np.ndarray, eye_in_shader, origin, forward) -> np.ndarray:
    """The Camera block: the projection of eye-relative space, the eye in the shader's space, ``origin``
    (what positions are taken relative to: the eye) as float32 high + low parts, and the unit viewing
    direction."""
    block = CAMERA.zeros()
    block["clip_from_rel"] = mat(clip_from_rel)
    block["eye"] = (*np.asarray(eye_in_shader, dtype=np.float64), 1.0)
    high, low = split(origin)
    block["eye_high"], block["eye_low"] = (*high, 0.0), (*low, 0.0)
    block["forward"] = (*np.asarray(forward, dtype=np.float64), 0.0)
    return block


def pack_model(world_from_model: np.ndarray, index: int = 0, camera_relative: bool = True) -> np.ndarray:
    """The Model block: the linear part, the normal matrix, the translation as high + low parts (the low
    part zero in the naive world-space mode: a plain float32 translation), and the node's ``index`` in
    the scene's drawables (the id output)."""
    from renderer.scene.transforms import normal_from_model

    block = MODEL.zeros()
    linear = np.array(world_from_model, dtype=np.float64)
    linear[:3, 3] = 0.0
    block["linear_from_model"] = mat(linear)
    block["normal_from_model"] = mat(normal_from_model(world_from_model))
    high, low = split(np.asarray(world_from_model, dtype=np.float64)[:3, 3])
    if not camera_relative:
        low = np.zeros(3, dtype=np.float32)
    block["translation_high"], block["translation_low"] = (*high, 1.0), (*low, float(index))
    return block


def pack_material(material) -> np.ndarray:
    block = MATERIAL.zeros()
    block["emissive"], block["ambient"] = (*material.emissive, 0.0), (*material.ambient, 0.0)
    block["diffuse"], block["specular"] = (*material.diffuse, 0.0), (*material.specular, material.shininess)
    return block


def layout(struct: Struct) -> dict:
    """Byte size and field offsets of a struct, for code outside Python that fills the same blocks
    (the web page's script): nested structs and arrays give their stride and own layout."""
    fields = {}
    for f in struct.fields:
        entry: dict = {"offset": struct.offsets[f.name]}
        if isinstance(f.type, Struct):
            entry["struct"] = layout(f.type)
        if f.count is not None:
            entry["count"], entry["stride"] = f.count, f.size_align()[0] // f.count
        fields[f.name] = entry
    return {"name": struct.name, "size": struct.size, "fields": fields}


def wgsl_source() -> str:
    """The generated ``#include <uniforms>``: constants and structs, in dependency order."""
    head = "// Generated from renderer/shading/uniforms.py: do not edit.\n"
    head += f"const MAX_LIGHTS: u32 = {MAX_LIGHTS}u;\n\n"
    return head + "\n".join(s.wgsl() for s in ALL)


def instance_wgsl_source() -> str:
    """The generated ``#include <instance_uniforms>``: the Instance struct (kept out of ``<uniforms>`` so
    the per-node modules' text, which the web page embeds, is unchanged)."""
    head = "// Generated from renderer/shading/uniforms.py: do not edit.\n"
    return head + "\n".join(s.wgsl() for s in (INSTANCE, FRUSTUM, DRAW_ARGS))


def pack_instance(world_from_model, material, index: int, sphere, camera_relative: bool = True):
    """An Instance: exactly the bytes ``pack_model`` and ``pack_material`` give the per-node blocks, and
    ``sphere`` = (world centre, radius) split as the translation is."""
    block = INSTANCE.zeros()
    block["model"] = pack_model(world_from_model, index, camera_relative)
    block["material"] = pack_material(material)
    centre, radius = sphere
    high, low = split(centre)
    block["sphere_high"], block["sphere_low"] = (*high, radius), (*low, 0.0)
    return block


def pack_instances(worlds, materials, indices, centres, radii, camera_relative: bool = True) -> np.ndarray:
    """``pack_instance`` of many nodes at once (an instanced draw's first frame writes every member):
    the same float64 operations on stacked arrays, so the same bytes (tests/test_instancing.py)."""
    from renderer.errors import ShadeError

    w = np.asarray(worlds, dtype=np.float64).reshape(-1, 4, 4)
    a = w[:, :3, :3]
    det = np.linalg.det(a)
    if not (np.isfinite(det) & (np.abs(det) >= 1e-300)).all():
        raise ShadeError("transform is singular (a scale of 0 on some axis?): normals are undefined")
    out = np.zeros(len(w), dtype=INSTANCE.dtype)
    model, material = out["model"], out["material"]
    linear = w.copy()
    linear[:, :3, 3] = 0.0
    model["linear_from_model"] = np.transpose(linear, (0, 2, 1))  # column-major, as mat() stores
    normal = np.tile(np.eye(4), (len(w), 1, 1))
    normal[:, :3, :3] = np.transpose(np.linalg.inv(a), (0, 2, 1))
    model["normal_from_model"] = np.transpose(normal, (0, 2, 1))
    high, low = split(w[:, :3, 3])
    if not camera_relative:
        low = np.zeros_like(low)
    model["translation_high"][:, :3], model["translation_high"][:, 3] = high, 1.0
    model["translation_low"][:, :3], model["translation_low"][:, 3] = low, np.asarray(indices, np.float64)
    for name in ("emissive", "ambient", "diffuse"):
        material[name][:, :3] = np.array([getattr(m, name) for m in materials], dtype=np.float64)
    material["specular"][:, :3] = np.array([m.specular for m in materials], dtype=np.float64)
    material["specular"][:, 3] = np.array([m.shininess for m in materials], dtype=np.float64)
    high, low = split(np.asarray(centres, dtype=np.float64).reshape(-1, 3))
    out["sphere_high"][:, :3], out["sphere_high"][:, 3] = high, np.asarray(radii, dtype=np.float64)
    out["sphere_low"][:, :3] = low
    return out


def scanline_wgsl_source() -> str:
    """The generated ``#include <scanline_uniforms>``: the scanline rasterizer's blocks."""
    return "// Generated from renderer/uniforms.py: do not edit.\n" + "\n".join(s.wgsl() for s in SCANLINE)
