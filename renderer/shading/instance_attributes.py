"""The per-instance vertex attributes of an instanced draw, declared once: what of a node's Instance block
(uniforms.INSTANCE) its vertex stage reads, packed into few ``vec4f`` attributes.

Why attributes: a storage load whose index is not uniform is a loop over the SIMD lanes on llvmpipe
(docs/many-nodes.md, callgrind), and the vertex stage of an instanced draw loaded its Model and Material
so for every vertex; an instance-rate attribute is fetched by the vertex fetcher instead. Why packed: the
blocks hold 14 ``vec4f`` (two 4×4 matrices and six vectors) and the mesh up to 5 attributes, while WebGPU
allows 16 vertex attributes (``maxVertexAttributes``; Chromium's limit too); the vertex stage reads only
38 floats of them (two 3×3 matrices, the translation's high and low parts, the id, the material's three
colours and ks with the shininess), so ``PACKED`` puts a 3-vector in each attribute's xyz and a scalar in
its w: 10 attributes. Which float goes where follows what a vertex stage reads together: where a node's
linear part is the identity (IDENTITY_LINEAR: a translated copy, as in a TOML grid or the bench's) it
reads only the translation's two parts and the id, so those are the first two attributes, and the
matrices and the material each fill attributes of their own. llvmpipe fetches an attribute whole where
one lane of it is read: with the translation in the w lanes of the six matrix columns (the first
layout), the bench grid's vertex function took 110 instructions a vertex, with these two 97 (callgrind,
1,000 nodes; moderngl's ``position + offset`` 88).

From ``PACKED`` come all three places that agree on the layout: the WGSL struct and the function the cull
pass's gather writes the drawn members' attributes with (``wgsl_source``: ``#include
<instance_attributes>``), the NumPy packing the CPU writes them with where it culls (``pack``), and the
expressions the generated vertex stage rebuilds ``u_model`` and ``u_material`` from (``unpacked``). What
no attribute holds is a component the shaders never read; it is rebuilt as ``pack_model`` writes it for
an affine world matrix (the identity's fourth column of the matrices, 1 in the translation's w), so the
rebuilt blocks are the blocks (tests/test_instance_attributes.py).
"""

from dataclasses import dataclass
from functools import cache

import numpy as np

from renderer.shading import uniforms


@dataclass(frozen=True)
class Packed:
    """One per-instance ``vec4f``: ``xyz`` a 3-vector of the Instance block (a matrix column ``[c]`` or a
    vector field), ``w`` one float of it, or None (0)."""

    name: str
    xyz: str
    w: str | None = None


PACKED = (
    Packed("translation_high", "model.translation_high", "model.translation_low.w"),  # w: the id output
    Packed("translation_low", "model.translation_low", "material.specular.w"),  # w: the shininess
    Packed("linear_0", "model.linear_from_model[0]", "model.normal_from_model[2].x"),
    Packed("linear_1", "model.linear_from_model[1]", "model.normal_from_model[2].y"),
    Packed("linear_2", "model.linear_from_model[2]", "model.normal_from_model[2].z"),
    Packed("normal_0", "model.normal_from_model[0]"),
    Packed("normal_1", "model.normal_from_model[1]"),
    Packed("emissive", "material.emissive", "material.specular.x"),
    Packed("ambient", "material.ambient", "material.specular.y"),
    Packed("diffuse", "material.diffuse", "material.specular.z"),
)

# The components no attribute holds, as pack_model / pack_material write them (affine world matrices);
# every other one is 0.
_ONES = frozenset(
    {"model.linear_from_model[3].w", "model.normal_from_model[3].w", "model.translation_high.w"}
)

PREFIX = "instance_"  # of the attributes' names in a vertex stage's VertexIn (beside the mesh's)
STRUCT = uniforms.Struct("InstanceAttributes", [uniforms.Field(p.name, "vec4f") for p in PACKED])
_LANES = "xyzw"


def _components(p: Packed) -> list[tuple[str, str]]:
    """(component path, lane) of each float ``p`` holds."""
    out = [(f"{p.xyz}.{c}", c) for c in "xyz"]
    return [*out, (p.w, "w")] if p.w is not None else out


@cache
def _source_of() -> dict[str, tuple[str, str]]:
    """component path → (attribute, lane)."""
    return {path: (p.name, lane) for p in PACKED for path, lane in _components(p)}


def _field_components(prefix: str, struct: uniforms.Struct) -> list[tuple[str, list[str]]]:
    """(field, the component paths of each of its vec4f, in order) of a Model or Material."""
    out = []
    for f in struct.fields:
        base = f"{prefix}.{f.name}"
        vectors = [f"{base}[{c}]" for c in range(4)] if f.type == "mat4x4f" else [base]
        out.append((f.type, [[f"{v}.{c}" for c in _LANES] for v in vectors]))
    return out


def _vec4(paths: list[str], attribute: str) -> str:
    """A vec4f of these component paths from the attributes (``attribute``: what their names follow in
    WGSL, e.g. ``v.``): a run of lanes of one attribute as one swizzle."""
    parts, run = [], None  # run: (attribute, lanes)
    for path in paths:
        source = _source_of().get(path)
        if source is not None and run is not None and run[0] == source[0]:
            run = (run[0], run[1] + source[1])
            continue
        if run is not None:
            parts.append(f"{attribute}{PREFIX}{run[0]}.{run[1]}")
            run = None
        if source is not None:
            run = source
        else:
            parts.append("1.0" if path in _ONES else "0.0")
    if run is not None:
        parts.append(f"{attribute}{PREFIX}{run[0]}.{run[1]}")
    return f"vec4f({', '.join(parts)})"


def unpacked(attribute: str = "v.") -> list[str]:
    """The vertex stage's statements that rebuild u_model and u_material from the attributes."""
    lines = []
    for var, prefix, struct in (
        ("u_model", "model", uniforms.MODEL),
        ("u_material", "material", uniforms.MATERIAL),
    ):
        values = []
        for type_, vectors in _field_components(prefix, struct):
            columns = [_vec4(paths, attribute) for paths in vectors]
            values.append(f"mat4x4f({', '.join(columns)})" if type_ == "mat4x4f" else columns[0])
        lines.append(f"{var} = {struct.name}({', '.join(values)});")
    return lines


def wgsl_source() -> str:
    """The generated ``#include <instance_attributes>``: the struct, and ``packed(b)``, the attributes
    of one Instance (what the cull pass's gather writes per drawn member: wgsl/gather.wgsl)."""
    values = []
    for p in PACKED:
        w = f"b.{p.w}" if p.w is not None else "0.0"
        values.append(f"        vec4f(b.{p.xyz}.xyz, {w}),")
    return "\n".join(
        [
            "// Generated from renderer/shading/instance_attributes.py: do not edit.",
            STRUCT.wgsl(),
            "fn packed(b: Instance) -> InstanceAttributes {",
            "    return InstanceAttributes(",
            *values,
            "    );",
            "}",
            "",
        ]
    )


def _column(blocks: np.ndarray, path: str) -> np.ndarray:
    """The float32 values at ``path`` of each Instance in ``blocks``: ``block.field`` or
    ``block.field[c]`` (a matrix column) as its xyz, or one lane of it (``….x``)."""
    head, _, lane = path.rpartition(".")
    if lane not in _LANES:
        head, lane = path, ""
    block, name = head.split(".")
    column = None
    if name.endswith("]"):
        name, column = name[:-1].split("[")
    value = blocks[block][name]
    if column is not None:
        value = value[:, int(column)]
    return value[:, _LANES.index(lane)] if lane else value[:, :3]


def pack(blocks: np.ndarray) -> np.ndarray:
    """The attributes of each Instance in ``blocks`` (a uniforms.INSTANCE array): the bytes the gather
    writes for them."""
    out = np.zeros(len(blocks), dtype=STRUCT.dtype)
    for p in PACKED:
        out[p.name][:, :3] = _column(blocks, p.xyz)
        if p.w is not None:
            out[p.name][:, 3] = _column(blocks, p.w)
    return out
