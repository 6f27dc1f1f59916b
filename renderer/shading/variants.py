"""Shader variants, declared once: every pipeline's WGSL interface is generated from here.

A variant is one point on the axes of ``ShaderVariant`` (model, interpolation, textured, outputs,
instanced). What a pipeline needs that is not an override constant — the vertex layout, the ``VertexIn``
and ``Varyings`` structs with their ``@location`` numbers and ``@interpolate`` qualifiers, the entry
points and the override values a variant always sets — is derived from the variant and the per-model rules in
``MODELS``, the way ``uniforms.py`` derives the uniform structs: the generated text is plain WGSL (no
template logic), and ``shade wgsl --dump`` prints the whole module of any variant.

What stays in a model's file (``wgsl/<model>.wgsl``) is the model itself, as stage functions with fixed
names that the generated entry points call:
  ``vertex_lit(v: VertexIn) -> Lit``   the equation before the interpolator (``MODELS[m].lit`` = VERTEX);
  ``fragment_lit(p, n) -> Lit``        the equation per fragment on the carried position and normal
                                       (``lit`` = FRAGMENT);
  ``vertex_normal(v: VertexIn) -> vec3f`` the normal carried to the fragments (always for a FRAGMENT
                                       model; for the outputs otherwise);
  ``fragment_normal(p, n) -> vec3f``   the normal the normal output reports, from the carried one.

Every variant is one shader module with entry points ``vs_main`` and ``fs_main``.

Adding an axis (an instanced vertex input, a compute path): give ``ShaderVariant`` a field whose default
is today's pipelines (so every existing variant, and its text, stays as it is); say what it changes in
the few generators below — ``vertex_layout``/``vertex_buffers`` (an instance buffer), ``varyings``,
``_vertex_body``/``_fragment_body`` (or a new entry point in ``entry_points``) — and list its values in
``AXES`` so ``all_variants()`` (the tests, the web page, ``shade wgsl``) enumerates it. A model that
cannot take a value says so in its ``ModelRule`` (as ``interpolations`` does for LINEAR).
Adding a model: an enum member, one WGSL file with the stage functions above, one ``ModelRule``.
"""

import itertools
from dataclasses import dataclass, field, fields
from enum import Enum, StrEnum
from functools import cache, cached_property

from renderer.errors import ShadeError
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.shading import instance_attributes, uniforms


@dataclass(frozen=True)
class Attribute:
    """One vertex attribute: its WGSL name and type; ``per_face`` ones are stored on each triangle's
    provoking vertex (renderer/gpu/mesh_buffers.py: flat_buffers)."""

    name: str
    type: str
    per_face: bool = False

    @property
    def format(self) -> str:
        return _FORMATS[self.type][0]

    @property
    def size(self) -> int:
        return _FORMATS[self.type][1]


_FORMATS = {"vec2f": ("float32x2", 8), "vec3f": ("float32x3", 12)}  # WGSL type → (vertex format, bytes)

POSITION = Attribute("position", "vec3f")
NORMAL = Attribute("normal", "vec3f")
CENTROID = Attribute("centroid", "vec3f", per_face=True)
FACE_NORMAL = Attribute("face_normal", "vec3f", per_face=True)
UV = Attribute("uv", "vec2f")  # textured: the texture coordinate
TINT = Attribute("tint", "vec3f")  # textured: the vertex colour, 1 where the mesh has none
TEXTURED_ATTRIBUTES = (UV, TINT)


class VertexLayout(Enum):
    """What a mesh's vertex buffer holds, in order: the key its GPU copy is cached under. Several models
    read one layout (Gouraud and Phong share SMOOTH), so a mesh is uploaded once per layout."""

    SMOOTH = (POSITION, NORMAL)
    FLAT = (POSITION, CENTROID, FACE_NORMAL)
    SMOOTH_TEXTURED = (POSITION, NORMAL, *TEXTURED_ATTRIBUTES)
    FLAT_TEXTURED = (POSITION, CENTROID, FACE_NORMAL, *TEXTURED_ATTRIBUTES)

    @property
    def attributes(self) -> tuple[Attribute, ...]:
        return self.value

    @property
    def flat(self) -> bool:
        """Per-face data on provoking vertices (the buffer is built differently)."""
        return any(a.per_face for a in self.attributes)

    @property
    def textured(self) -> bool:
        return UV in self.attributes

    @property
    def buffer_layout(self) -> dict:
        """The wgpu vertex-buffer layout: attributes packed in order, location = position in the list."""
        attributes, offset = [], 0
        for location, a in enumerate(self.attributes):
            attributes.append({"shader_location": location, "offset": offset, "format": a.format})
            offset += a.size
        return {"array_stride": offset, "step_mode": "vertex", "attributes": attributes}

    def wgsl(self) -> str:
        body = "".join(f"    @location({i}) {a.name}: {a.type},\n" for i, a in enumerate(self.attributes))
        return f"struct VertexIn {{\n{body}}}\n"


class Stage(StrEnum):
    VERTEX = "vertex"
    FRAGMENT = "fragment"


@dataclass(frozen=True)
class ModelRule:
    """What a shading model is, as far as the pipeline's interface goes."""

    attributes: VertexLayout  # the untextured layout its vertex stage reads
    lit: Stage  # where the equation is evaluated: before the interpolator (its colours carried) or after
    carried: str  # the @interpolate qualifier of the colours and normal it hands over
    interpolations: tuple[Interpolation, ...] = (Interpolation.PERSPECTIVE,)
    constants: dict = field(default_factory=dict)  # override values its pipelines always set
    wgsl: str = ""  # the model's file in wgsl/ (default: the model's name)


MODELS: dict[ShadingModel, ModelRule] = {
    # Once per triangle: each vertex carries its triangle's centroid and face normal, so each computes
    # the same colour, and @interpolate(flat) hands the provoking vertex's to every fragment.
    ShadingModel.FLAT: ModelRule(VertexLayout.FLAT, Stage.VERTEX, "flat"),
    # Per vertex; the colour interpolated perspective-correctly or in screen space (the course's
    # incremental scanline algorithm).
    ShadingModel.GOURAUD: ModelRule(
        VertexLayout.SMOOTH,
        Stage.VERTEX,
        "perspective",
        interpolations=(Interpolation.PERSPECTIVE, Interpolation.LINEAR),
    ),
    # Per fragment. lighting() runs in the fragment stage only, on inputs its vertex stage made finite
    # (positions are validated at load, undefined vertex normals become zero): FINITE_INPUTS.
    ShadingModel.PHONG: ModelRule(
        VertexLayout.SMOOTH, Stage.FRAGMENT, "perspective", constants={"FINITE_INPUTS": 1.0}
    ),
}


@dataclass(frozen=True)
class Varying:
    name: str
    type: str
    interpolate: str  # the WGSL qualifier: "perspective" or "flat"


@dataclass(frozen=True)
class ShaderVariant:
    """One pipeline's shader interface. Build it with ``variant()``, which applies the model's rules."""

    model: ShadingModel
    interpolation: Interpolation = Interpolation.PERSPECTIVE
    textured: bool = False  # texture coordinates and tint in, bind group 2 sampled
    outputs: bool = False  # depth, normal and id beside the colour (wgsl/outputs.wgsl)
    # One draw for many nodes: u_model and u_material read per instance from storage buffers (group 1:
    # wgsl/instance_bindings.wgsl) by the vertex stage instead of one node's uniform blocks, and what the
    # fragment stage reads of them handed on as flat varyings; the rest of the module is the same.
    instanced: bool = False
    # An instanced draw whose vertex stage reads the blocks it needs as per-instance vertex attributes of
    # a second vertex buffer (renderer/shading/instance_attributes.py: the drawn members' packed in draw
    # order by the cull pass's gather, or by the CPU) instead of loading them from storage at
    # instance_index: what native draws use; the web page keeps the storage loads.
    attributes: bool = False
    # An instanced draw of nodes that all have the same material values, lit per fragment: the fragment
    # stage reads u_material from the group's one Material block (a uniform, group 1 binding 2: what a
    # node drawn alone reads) instead of flat varyings, so a triangle carries three fewer vectors through
    # the rasteriser's bins (they were a third of its setup's memory writes: docs/many-nodes.md).
    shared_material: bool = False
    # An instanced draw of nodes whose material has no emissive term (HAS_EMISSIVE = 0 in its pipeline
    # key): where the equation runs per fragment, ke is not handed on as a flat varying (a vector every
    # fragment's setup would carry and no fragment reads) but set to zero in the fragment stage. Only
    # instanced variants of a model lit per fragment have the choice (elsewhere ke is read where it is).
    emissive: bool = True

    def __post_init__(self):
        if self.interpolation not in self.rule.interpolations:
            raise ShadeError(f"{self.model.value} has no {self.interpolation.value} interpolation")
        if self.attributes and not self.instanced:
            raise ShadeError(f"{self.name}: only an instanced variant reads instance attributes")
        if self.shared_material and not (self.attributes and self.rule.lit is Stage.FRAGMENT):
            raise ShadeError(f"{self.name}: only an attribute variant lit per fragment shares a material")
        if not (self.emissive or self.carries_material):
            raise ShadeError(f"{self.name}: only an instanced variant lit per fragment carries ke")

    @property
    def loads_storage(self) -> bool:
        """Whether its vertex stage loads the instance's blocks from storage at instance_index."""
        return self.instanced and not self.attributes

    @property
    def carries_material(self) -> bool:
        """Whether the fragment stage gets the material as flat varyings (instanced, lit per fragment,
        the members' materials not all the same)."""
        return self.instanced and self.rule.lit is Stage.FRAGMENT and not self.shared_material

    @property
    def rule(self) -> ModelRule:
        return MODELS[self.model]

    @property
    def name(self) -> str:
        """``gouraud/linear/textured/outputs``: the label of its module and the page's key."""
        parts = [self.model.value, self.interpolation.value]
        parts += ["textured"] * self.textured + ["outputs"] * self.outputs
        parts += ["instanced"] * self.instanced + ["attributes"] * self.attributes
        parts += ["shared-material"] * self.shared_material + ["no-emissive"] * (not self.emissive)
        return "/".join(parts)

    @cached_property  # asked for every node of every frame; an enum lookup by value is not free
    def vertex_layout(self) -> VertexLayout:
        attributes = self.rule.attributes.attributes + (TEXTURED_ATTRIBUTES if self.textured else ())
        return VertexLayout(attributes)

    @property
    def vertex_buffers(self) -> list[dict]:
        """The wgpu vertex-buffer layouts, one per buffer slot: the mesh's, and where the variant reads
        instance attributes, the packed attributes of each drawn instance (locations after the mesh's)."""
        buffers = [self.vertex_layout.buffer_layout]
        if self.attributes:
            struct = instance_attributes.STRUCT
            attributes = [
                {"shader_location": at, "offset": struct.offsets[f.name], "format": "float32x4"}
                for at, f in self._instance_locations()
            ]
            buffers.append({"array_stride": struct.size, "step_mode": "instance", "attributes": attributes})
        return buffers

    def vertex_in(self) -> str:
        """The VertexIn struct: the mesh's attributes, then the instance attributes where it reads them."""
        text = self.vertex_layout.wgsl()
        if not self.attributes:
            return text
        extra = "".join(
            f"    @location({at}) {instance_attributes.PREFIX}{f.name}: vec4f,\n"
            for at, f in self._instance_locations()
        )
        return text.removesuffix("}\n") + extra + "}\n"

    def _instance_locations(self) -> list[tuple[int, object]]:
        """(shader location, field) of each instance attribute: after the mesh's, so the WGSL struct and
        the wgpu buffer layout number them alike."""
        first = len(self.vertex_layout.attributes)
        return [(first + i, f) for i, f in enumerate(instance_attributes.STRUCT.fields)]

    @property
    def entry_points(self) -> tuple[str, str]:
        return "vs_main", "fs_main"

    def constants(self, display: bool) -> dict[str, float]:
        """Override values the pipeline sets whatever the scene: the model's own, and FINITE_ALPHA on an
        8-bit display target (its output contract: alpha 0 marks a non-finite colour)."""
        return {**({"FINITE_ALPHA": 1.0} if display else {}), **self.rule.constants}

    @property
    def linear(self) -> bool:
        return self.interpolation is Interpolation.LINEAR

    def varyings(self) -> list[Varying]:
        """What the vertex stage hands the fragment stage, in location order."""
        out = []
        if self.rule.lit is Stage.VERTEX:
            colors = ["modulated", "added"] if self.textured else ["colour"]
            if self.linear:
                # Screen-space interpolation as colour·w and w, both perspective-correct (see _LINEAR_NOTE).
                out += [Varying(f"{c}_times_w", "vec3f", "perspective") for c in colors]
                out.append(Varying("w", "f32", "perspective"))
            else:
                out += [Varying(c, "vec3f", self.rule.carried) for c in colors]
        if self.rule.lit is Stage.FRAGMENT or self.outputs:
            out += [
                Varying("rel_position", "vec3f", "perspective"),
                Varying("normal", "vec3f", self.rule.carried),
            ]
        if self.textured:
            out += [Varying("uv", "vec2f", "perspective"), Varying("tint", "vec3f", "perspective")]
        if self.instanced:
            out += [Varying(name, type_, "flat") for name, type_, _ in self.instance_carried()]
        return out

    def instance_carried(self) -> list[tuple[str, str, str]]:
        """An instanced variant's per-instance values its fragment stage reads, as (varying, WGSL type,
        the field of u_model / u_material it fills): the material where the equation runs per fragment,
        the id where the outputs are drawn. The vertex stage loads them from the instance's block and
        hands them on flat (a copy: the same bits), so no fragment reads storage."""
        carried = []
        if self.carries_material:
            carried += [
                (f"material_{f.name}", f.type, f"u_material.{f.name}")
                for f in uniforms.MATERIAL.fields
                if self.emissive or f.name != "emissive"
            ]
        if self.outputs:
            carried.append(("node_id", "f32", "u_model.translation_low.w"))  # outputs.wgsl's id
        return carried

    def wgsl(self) -> str:
        """The module's source before includes are resolved (``source()`` resolves them)."""
        return _generate(self)

    def source(self) -> str:
        """The full WGSL of this variant's module: what the pipeline compiles."""
        return _source(self)


# The axes and their values, in the order a variant's name lists them.
AXES = {
    "model": tuple(ShadingModel),
    "interpolation": tuple(Interpolation),
    "textured": (False, True),
    "outputs": (False, True),
    "instanced": (False, True),
    "attributes": (False, True),
    "shared_material": (False, True),
    "emissive": (True, False),
}
assert tuple(AXES) == tuple(f.name for f in fields(ShaderVariant))


@cache  # once per distinct choice: the renderer asks for every draw of every frame
def variant(
    model: ShadingModel | str,
    interpolation: Interpolation | str | None = None,
    textured: bool = False,
    outputs: bool = False,
    instanced: bool = False,
    attributes: bool = False,
    shared_material: bool = False,
    emissive: bool = True,
) -> ShaderVariant:
    """The variant drawn for these choices: an interpolation the model does not have (only Gouraud has
    LINEAR) falls back to its first, and ``emissive=False`` is kept only where the variant carries the
    material (elsewhere ke is read where it is), so every model accepts every option and no two keys
    draw alike."""
    model = ShadingModel(model)
    interpolation = Interpolation(interpolation or Interpolation.PERSPECTIVE)
    if interpolation not in MODELS[model].interpolations:
        interpolation = MODELS[model].interpolations[0]
    attributes = attributes and instanced
    shared_material = shared_material and attributes and MODELS[model].lit is Stage.FRAGMENT
    emissive = emissive or shared_material or not (instanced and MODELS[model].lit is Stage.FRAGMENT)
    choice = (instanced, attributes, shared_material, emissive)
    return ShaderVariant(model, interpolation, textured, outputs, *choice)


def instanced_variant(
    shader: ShaderVariant,
    constants: tuple[tuple[str, float], ...],
    attributes: bool = True,
    shared_material: bool = False,
) -> ShaderVariant:
    """The variant of an instanced draw of nodes drawn alone with ``shader`` and these override values
    (a pipeline key's): reading instance attributes (or storage), the material from the group's one block
    where every member has the same (``shared_material``), else without the emissive varying where
    HAS_EMISSIVE = 0 says no member has ke."""
    emissive = dict(constants).get("HAS_EMISSIVE", 1.0) != 0.0
    s, choice = shader, (True, attributes, shared_material, emissive)
    return variant(s.model, s.interpolation, s.textured, s.outputs, *choice)


def all_variants() -> list[ShaderVariant]:
    """Every distinct variant the declaration allows: each combination of the axes' values that every
    model's rule accepts."""
    out = []
    for values in itertools.product(*AXES.values()):
        try:
            out.append(ShaderVariant(*values))
        except ShadeError:  # a value the model does not have (flat with linear interpolation)
            continue
    return out


# --- the generated WGSL ------------------------------------------------------------------------------

_LINEAR_NOTE = """\
// Screen-space interpolation without @interpolate(linear): on Mesa 22.3 lavapipe, linear varyings come
// out NaN on every triangle the clipper has to cut. Instead colour·w and w are interpolated
// perspective-correctly and divided: with screen barycentrics b and clip w,
// persp(A·w) / persp(w) = (Σ bᵢAᵢ / Σ bᵢ/wᵢ) / (1 / Σ bᵢ/wᵢ) = Σ bᵢAᵢ, exactly the linear interpolation;
// and A·w is linear in clip space, so vertices made by clipping carry the right values.
"""


def _varyings_struct(variant: ShaderVariant) -> str:
    lines = ["struct Varyings {", "    @builtin(position) clip: vec4f,"]
    for i, v in enumerate(variant.varyings()):
        lines.append(f"    @location({i}) @interpolate({v.interpolate}) {v.name}: {v.type},")
    return "\n".join([*lines, "}"]) + "\n"


# The instanced vertex stage first loads the instance's blocks into the module's u_model and u_material
# (private variables there: wgsl/instance_bindings.wgsl; or rebuilds them from its instance attributes:
# instance_attributes.unpacked), so the model and lighting text is unchanged; the
# fragment stage fills the fields it reads from flat varyings (instance_carried). Measured with callgrind
# (docs/many-nodes.md): a storage load whose index is not uniform is a loop over the SIMD lanes on
# llvmpipe, so loading the blocks per fragment made the fragment function 1.44x the varyings' version.
_LOAD = ["u_model = instances[{0}].model;", "u_material = instances[{0}].material;"]


def _vertex_body(variant: ShaderVariant) -> list[str]:
    body = []
    if variant.attributes:  # u_material is the group's uniform block where the members share it
        body += instance_attributes.unpacked("v.")[: 1 if variant.shared_material else 2]
    elif variant.instanced:
        body += ["let instance = instance_nodes[instance_index];", *(s.format("instance") for s in _LOAD)]
    if variant.instanced:
        body += [f"out.{name} = {field};" for name, _, field in variant.instance_carried()]
    body += ["let p = rel_position(v.position);", "out.clip = u_camera.clip_from_rel * vec4f(p, 1.0);"]
    if variant.rule.lit is Stage.VERTEX:
        body.append("let lit = vertex_lit(v);")
        colors = {"modulated": "lit.modulated", "added": "lit.added"} if variant.textured else {}
        for name, value in (colors or {"colour": "lit.total"}).items():
            if variant.linear:
                body.append(f"out.{name}_times_w = {value} * out.clip.w;")
            else:
                body.append(f"out.{name} = {value};")
        if variant.linear:
            body.append("out.w = out.clip.w;")
    if variant.rule.lit is Stage.FRAGMENT or variant.outputs:
        body += ["out.rel_position = p;", "out.normal = vertex_normal(v);"]
    if variant.textured:
        body += ["out.uv = v.uv;", "out.tint = v.tint;"]
    return body


def _carried(variant: ShaderVariant, name: str) -> str:
    return f"in.{name}_times_w / in.w" if variant.linear else f"in.{name}"


def _fragment_body(variant: ShaderVariant) -> list[str]:
    body = (
        [f"{field} = in.{name};" for name, _, field in variant.instance_carried()]
        if variant.instanced
        else []
    )
    if not variant.emissive:  # no member has ke (HAS_EMISSIVE = 0 skips it too)
        body.append("u_material.emissive = vec4f(0.0);")
    if variant.rule.lit is Stage.FRAGMENT:
        body.append("let lit = fragment_lit(in.rel_position, in.normal);")
        modulated, added, total = "lit.modulated", "lit.added", "lit.total"
    else:
        modulated, added = _carried(variant, "modulated"), _carried(variant, "added")
        total = _carried(variant, "colour")
    # textured() and fragment_output() (texturing.wgsl, lighting.wgsl) write the colour target.
    if variant.textured:
        target = f"textured({modulated}, {added}, in.uv, in.tint)"
    else:
        target = f"fragment_output({total})"
    if not variant.outputs:
        return [*body, f"return {target};"]
    normal = "fragment_normal(in.rel_position, in.normal)"
    return [
        *body,
        f"let colour = {target}.rgb;" if variant.textured else f"let colour = {total};",
        f"return frame_outputs(colour, in.rel_position, {normal});",
    ]


def _generate(variant: ShaderVariant) -> str:
    # outputs.wgsl always: the models' normal functions use shading_normal(); unused code costs nothing.
    group = ["instance_bindings"]
    if variant.attributes:
        material = "instance_shared_material" if variant.shared_material else "instance_material"
        group = ["instance_attribute_bindings", material]
    includes = [
        *group * variant.instanced,
        "lighting",
        "outputs",
        *["texturing"] * variant.textured,
        variant.rule.wgsl or variant.model.value,
    ]
    vs, fs = variant.entry_points
    result = "Outputs" if variant.outputs else "@location(0) vec4f"
    parts = [
        f"// Generated by renderer/shading/variants.py for the variant {variant.name}: do not edit.",
        f"// `shade wgsl --dump {_dump_options(variant)}` prints this module with its includes.",
        *(f"#include <{name}>" for name in includes),
        "",
        variant.vertex_in(),
        (_LINEAR_NOTE if variant.linear else "") + _varyings_struct(variant),
        "@vertex",
        f"fn {vs}(v: VertexIn{_INSTANCE_INDEX * variant.loads_storage}) -> Varyings {{",
        "    var out: Varyings;",
        *(f"    {line}" for line in _vertex_body(variant)),
        "    return out;",
        "}",
        "",
        "@fragment",
        f"fn {fs}(in: Varyings) -> {result} {{",
        *(f"    {line}" for line in _fragment_body(variant)),
        "}",
    ]
    return "\n".join(parts) + "\n"


_INSTANCE_INDEX = ", @builtin(instance_index) instance_index: u32"


def _dump_options(variant: ShaderVariant) -> str:
    options = [f"--model {variant.model.value}"]
    options += [f"--interpolation {variant.interpolation.value}"] * variant.linear
    options += ["--textured"] * variant.textured + ["--outputs"] * variant.outputs
    options += ["--instanced"] * variant.instanced + ["--attributes"] * variant.attributes
    options += ["--shared-material"] * variant.shared_material + ["--no-emissive"] * (not variant.emissive)
    return " ".join(options)


@cache
def _source(variant: ShaderVariant) -> str:
    from renderer.wgsl import resolve_includes

    # An instanced module has its own group 1 (instance_bindings): the per-node uniform blocks of
    # bindings.wgsl (node_bindings) are left out.
    skip = ("node_bindings",) if variant.instanced else ()
    return resolve_includes(variant.wgsl(), f"<{variant.name}>", skip=skip)
