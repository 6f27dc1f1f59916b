"""Every declared shader variant: its generated interface agrees with its vertex layout and with itself
(checked on the text, without a GPU), each model file holds only its stage functions, the models' rules
come out of the one declaration, and naga (through wgpu-native) compiles every variant's module and
links it into a pipeline with its vertex layout and targets."""

import dataclasses
import re

import numpy as np
import pytest

from renderer import wgsl
from renderer.errors import ShadeError
from renderer.gpu.mesh_buffers import vertex_arrays
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.meshes import build_shape
from renderer.shading import instance_attributes
from renderer.shading.variants import (
    MODELS,
    ShaderVariant,
    Stage,
    VertexLayout,
    all_variants,
    instanced_variant,
    variant,
)

VARIANTS = all_variants()
MATERIAL_FIELDS = ("emissive", "ambient", "diffuse", "specular")  # wgsl Material, in order
FORMATS = {"float32x2": "vec2f", "float32x3": "vec3f"}


def _struct(src: str, name: str) -> list[tuple[str, str, str]]:
    """(attributes, name, type) of each member of ``struct name`` in ``src``."""
    body = re.search(rf"struct {name} {{\n(.*?)\n}}", src, re.S).group(1)
    return [re.fullmatch(r"\s*(.*?)\s*(\w+): (\w+),", line).groups() for line in body.splitlines()]


def _function(src: str, stage: str, name: str) -> str:
    match = re.search(rf"@{stage}\nfn {name}\((.*?)\n}}\n", src, re.S)
    assert match, f"no @{stage} fn {name}"
    return match.group(1)


def test_the_declaration_lists_every_combination_once():
    # Each model × its interpolations × textured × outputs: 16 (Gouraud has two interpolations); as
    # many instanced, and the instanced ones lit per fragment (Phong) also without ke carried: 4; each
    # instanced one loading its blocks from storage or reading instance attributes: 2 × 20; and those
    # reading attributes lit per fragment also with the group's one material: 4.
    per_fragment = sum(len(r.interpolations) for r in MODELS.values() if r.lit is Stage.FRAGMENT)
    plain = 4 * sum(len(r.interpolations) for r in MODELS.values())
    count = plain + 2 * (plain + 4 * per_fragment) + 4 * per_fragment
    assert len(VARIANTS) == len(set(VARIANTS)) == count
    assert {v.model for v in VARIANTS} == set(ShadingModel)
    assert len({v.name for v in VARIANTS}) == len(VARIANTS)


@pytest.mark.parametrize("v", VARIANTS, ids=lambda v: v.name)
def test_the_vertex_input_is_the_vertex_layout(v):
    src = v.source()
    buffer, *instance = v.vertex_buffers
    members = _struct(src, "VertexIn")
    # WebGPU's maxVertexAttributes (16, Chromium's too): every variant fits it.
    assert len(members) == sum(len(b["attributes"]) for b in v.vertex_buffers) <= 16
    if v.attributes:  # after the mesh's: the packed instance attributes, one block per instance
        (instance,) = instance
        fields = instance_attributes.STRUCT.fields
        assert instance["step_mode"] == "instance" and instance["array_stride"] == 16 * len(fields)
        first = len(v.vertex_layout.attributes)
        assert members[first:] == [
            (f"@location({first + i})", f"instance_{f.name}", "vec4f") for i, f in enumerate(fields)
        ]
        assert [(a["shader_location"], a["offset"], a["format"]) for a in instance["attributes"]] == [
            (first + i, 16 * i, "float32x4") for i in range(len(fields))
        ]
        members = members[:first]
    else:
        assert not instance
    assert len(members) == len(buffer["attributes"]) == len(v.vertex_layout.attributes)
    offset = 0
    for (attrs, name, type_), attribute, declared in zip(
        members, buffer["attributes"], v.vertex_layout.attributes, strict=True
    ):
        assert attrs == f"@location({attribute['shader_location']})" and name == declared.name
        assert FORMATS[attribute["format"]] == type_ and attribute["offset"] == offset
        offset += {"vec2f": 8, "vec3f": 12}[type_]
    assert buffer["array_stride"] == offset
    # And the arrays the upload builds have exactly that many floats per vertex.
    mesh = build_shape("icosphere", {"subdivisions": 1})
    mesh.uvs, mesh.colors = np.zeros((len(mesh.positions), 2)), np.ones((len(mesh.positions), 3))
    vertices, _ = vertex_arrays(mesh, v.vertex_layout)
    assert vertices.shape[1] * 4 == offset


@pytest.mark.parametrize("v", VARIANTS, ids=lambda v: v.name)
def test_the_stages_agree_on_the_varyings(v):
    src = v.source()
    assert "#include" not in src and src.count("fn lighting_terms(") == 1
    members = _struct(src, "Varyings")
    assert members[0] == ("@builtin(position)", "clip", "vec4f")
    for i, (attrs, _, _) in enumerate(members[1:]):
        assert re.fullmatch(rf"@location\({i}\) @interpolate\((perspective|flat)\)", attrs)
    names = [name for _, name, _ in members]
    vs = _function(src, "vertex", v.entry_points[0])
    fs = _function(src, "fragment", v.entry_points[1])
    # The vertex stage writes each varying once; the fragment stage reads only varyings there are.
    assert sorted(re.findall(r"out\.(\w+) =", vs)) == sorted(names)
    assert set(re.findall(r"\bin\.(\w+)", fs)) <= set(names)
    assert ("-> Outputs" in fs) == v.outputs and ("in.uv" in fs) == v.textured


def test_the_qualifiers_are_the_models():
    flat = _struct(variant("flat", textured=True, outputs=True).source(), "Varyings")
    assert {n for a, n, _ in flat if "flat" in a} == {"modulated", "added", "normal"}
    linear = variant("gouraud", "linear").source()
    # Never @interpolate(linear): lavapipe makes such varyings NaN on clipped triangles (colour·w / w).
    assert "@interpolate(perspective) w: f32" in linear and "in.colour_times_w / in.w" in linear
    assert not any("linear" in a for a, _, _ in _struct(linear, "Varyings"))
    phong = _struct(variant("phong", outputs=True).source(), "Varyings")
    assert [n for _, n, _ in phong] == ["clip", "rel_position", "normal"]  # outputs add nothing to carry


@pytest.mark.parametrize("model", list(ShadingModel))
def test_a_model_file_holds_only_its_stage_functions(model):
    text = wgsl.resources.files(wgsl).joinpath(f"{model.value}.wgsl").read_text()
    assert not re.search(r"@vertex|@fragment|\bstruct\b|#include|@location", text)
    defined = set(re.findall(r"^fn (\w+)\(", text, re.M))
    rule = MODELS[model]
    needed = {"vertex_normal", "fragment_normal"}
    needed.add("vertex_lit" if rule.lit is Stage.VERTEX else "fragment_lit")
    assert defined == needed
    assert "fn lighting(" not in text and "pow(" not in text  # the equation lives in lighting.wgsl


@pytest.mark.parametrize("v", [v for v in VARIANTS if v.loads_storage], ids=lambda v: v.name)
def test_an_instanced_module_is_the_per_node_module_reading_its_blocks_from_storage(v):
    """The same model, lighting and outputs text: only group 1 (storage buffers and private u_model /
    u_material in place of the uniform blocks), the entry points' signature, and the loads differ."""
    per_node = ShaderVariant(v.model, v.interpolation, v.textured, v.outputs)
    ours, theirs = v.source().splitlines(), per_node.source().splitlines()
    assert set(theirs) - set(ours) == {
        "@group(1) @binding(0) var<uniform> u_model: Model;",
        "@group(1) @binding(1) var<uniform> u_material: Material;",
        "fn vs_main(v: VertexIn) -> Varyings {",
        f"// Generated by renderer/shading/variants.py for the variant {per_node.name}: do not edit.",
        next(line for line in theirs if line.startswith("// `shade wgsl --dump")),
    }
    added = set(ours) - set(theirs)
    assert "var<private> u_model: Model;" in added and "var<private> u_material: Material;" in added
    assert "@group(1) @binding(0) var<storage, read> instances: array<Instance>;" in added
    vs, fs = _function(v.source(), "vertex", "vs_main"), _function(v.source(), "fragment", "fs_main")
    assert "@builtin(instance_index) instance_index: u32" in vs
    # The blocks are loaded before any statement of the per-node entry points reads them.
    assert vs.splitlines()[2:5] == [
        "    let instance = instance_nodes[instance_index];",
        "    u_model = instances[instance].model;",
        "    u_material = instances[instance].material;",
    ]
    # The fragment stage reads no storage: what it reads of the instance (Phong's material, the id output)
    # comes as flat varyings, after the per-node module's own.
    carried = []
    if MODELS[v.model].lit is Stage.FRAGMENT:
        names = MATERIAL_FIELDS if v.emissive else MATERIAL_FIELDS[1:]
        carried += [(f"material_{name}", "vec4f", f"u_material.{name}") for name in names]
    if v.outputs:
        carried.append(("node_id", "f32", "u_model.translation_low.w"))
    assert v.instance_carried() == carried
    assert vs.splitlines()[5 : 5 + len(carried)] == [f"    out.{n} = {field};" for n, _, field in carried]
    assert fs.splitlines()[1 : 1 + len(carried)] == [f"    {field} = in.{n};" for n, _, field in carried]
    assert "instances[" not in fs and "instance_nodes" not in fs
    # Without ke carried the fragment stage sets it to zero, right after the carried ones.
    zero = ["    u_material.emissive = vec4f(0.0);"] * (not v.emissive)
    assert fs.splitlines()[1 + len(carried) : 1 + len(carried) + len(zero)] == zero
    assert ("u_material.emissive" in fs) == (MODELS[v.model].lit is Stage.FRAGMENT)
    first = len(per_node.varyings())
    assert _struct(v.source(), "Varyings")[first + 1 :] == [
        (f"@location({first + i}) @interpolate(flat)", name, type_)
        for i, (name, type_, _) in enumerate(carried)
    ]


@pytest.mark.parametrize(
    "v", [v for v in VARIANTS if v.attributes and not v.shared_material], ids=lambda v: v.name
)
def test_an_instance_attribute_module_is_the_storage_module_reading_attributes_instead(v):
    """The same text as the variant loading storage, except group 1 (no storage), the vertex input (the
    instance attributes after the mesh's) and the vertex stage's first lines (u_model and u_material
    rebuilt from them: instance_attributes.unpacked, checked against the blocks in
    test_instance_attributes.py)."""
    storage = dataclasses.replace(v, attributes=False)
    ours, theirs = v.source().splitlines(), storage.source().splitlines()
    removed, added = set(theirs) - set(ours), set(ours) - set(theirs)
    assert {line for line in removed if "@group(1)" in line} == {
        "@group(1) @binding(0) var<storage, read> instances: array<Instance>;",
        "@group(1) @binding(1) var<storage, read> instance_nodes: array<u32>;",
    }
    assert "var<storage" not in v.source() and "instance_index" not in v.source()
    vs = _function(v.source(), "vertex", "vs_main")
    assert vs.splitlines()[0] == "v: VertexIn) -> Varyings {"
    assert vs.splitlines()[2:4] == [f"    {line}" for line in instance_attributes.unpacked("v.")]
    assert _function(v.source(), "fragment", "fs_main") == _function(storage.source(), "fragment", "fs_main")
    assert _struct(v.source(), "Varyings") == _struct(storage.source(), "Varyings")
    assert {line for line in added if "@location" in line} == {
        f"    @location({len(v.vertex_layout.attributes) + i}) instance_{f.name}: vec4f,"
        for i, f in enumerate(instance_attributes.STRUCT.fields)
    }


@pytest.mark.parametrize("v", [v for v in VARIANTS if v.shared_material], ids=lambda v: v.name)
def test_a_shared_material_module_reads_the_groups_block_instead_of_varyings(v):
    """The attribute module without the material varyings: u_material is group 1's uniform (binding 2,
    the pipeline layout's shared material), neither stage assigns it, the id output still travels."""
    carried = dataclasses.replace(v, shared_material=False)
    assert v.emissive and carried.carries_material and not v.carries_material
    src = v.source()
    assert "@group(1) @binding(2) var<uniform> u_material: Material;" in src
    assert "var<private> u_material" not in src and "var<private> u_model: Model;" in src
    vs, fs = _function(src, "vertex", "vs_main"), _function(src, "fragment", "fs_main")
    assert "u_material =" not in vs and "u_material." not in fs and "material_" not in src
    assert vs.splitlines()[2] == f"    {instance_attributes.unpacked('v.')[0]}"
    kept = [m for m in _struct(carried.source(), "Varyings") if not m[1].startswith("material_")]
    assert [m[1:] for m in _struct(src, "Varyings")] == [m[1:] for m in kept]
    assert ("node_id" in fs) == v.outputs


def test_the_models_rules_come_from_the_declaration():
    # Only Gouraud has a screen-space variant; asking another model for it draws its own.
    assert variant("flat", "linear") == variant("flat") == ShaderVariant(ShadingModel.FLAT)
    assert variant("phong", "linear").interpolation is Interpolation.PERSPECTIVE
    assert variant("gouraud", "linear").interpolation is Interpolation.LINEAR
    with pytest.raises(ShadeError, match="flat has no linear interpolation"):
        ShaderVariant(ShadingModel.FLAT, Interpolation.LINEAR)
    # Leaving ke out is an instanced Phong choice only, made from the key's HAS_EMISSIVE.
    assert variant("gouraud", instanced=True, emissive=False) == variant("gouraud", instanced=True)
    assert variant("phong", emissive=False) == variant("phong")
    with pytest.raises(ShadeError, match="only an instanced variant lit per fragment carries ke"):
        ShaderVariant(ShadingModel.FLAT, instanced=True, emissive=False)
    for constants, name in (
        ((("HAS_EMISSIVE", 0.0), ("HAS_SPECULAR", 1.0)), "phong/perspective/instanced/no-emissive"),
        ((("HAS_EMISSIVE", 1.0),), "phong/perspective/instanced"),
        ((), "phong/perspective/instanced"),  # no constants: the full equation, ke read
    ):
        assert instanced_variant(variant("phong"), constants, attributes=False).name == name
        assert instanced_variant(variant("phong"), constants).name == name.replace(
            "instanced", "instanced/attributes"
        )
    assert instanced_variant(variant("flat"), (("HAS_EMISSIVE", 0.0),)) == variant(
        "flat", instanced=True, attributes=True
    )
    assert variant("flat", attributes=True) == variant("flat")
    # The group's one material: an attribute variant lit per fragment only (ke then read from it).
    shared = instanced_variant(variant("phong"), (("HAS_EMISSIVE", 0.0),), shared_material=True)
    assert shared.name == "phong/perspective/instanced/attributes/shared-material" and shared.emissive
    assert variant("gouraud", instanced=True, attributes=True, shared_material=True).shared_material is False
    assert variant("phong", instanced=True, shared_material=True) == variant("phong", instanced=True)
    with pytest.raises(ShadeError, match="only an attribute variant lit per fragment shares a material"):
        ShaderVariant(ShadingModel.PHONG, instanced=True, shared_material=True)
    with pytest.raises(ShadeError, match="only an instanced variant reads instance attributes"):
        ShaderVariant(ShadingModel.FLAT, attributes=True)
    assert variant("phong").constants(False) == {"FINITE_INPUTS": 1.0}
    assert variant("gouraud").constants(True) == {"FINITE_ALPHA": 1.0}
    assert variant("flat", textured=True).vertex_layout is VertexLayout.FLAT_TEXTURED
    assert variant("phong").vertex_layout is variant("gouraud").vertex_layout is VertexLayout.SMOOTH


def test_every_variant_compiles_and_links():
    """naga validates each module; creating the pipeline checks its vertex layout and colour targets
    against the entry points, and the stages' interface against each other."""
    from renderer.gpu.device import get_device
    from renderer.gpu.pipelines import PipelineKey, Pipelines

    pipelines = Pipelines(get_device())
    for v in VARIANTS:
        for color_format in ("rgba32float", "rgba8unorm-srgb"):
            pipelines.get(PipelineKey(v, color_format, 1))
    assert pipelines.created == 2 * len(VARIANTS)


def test_the_dump_prints_the_module_the_pipeline_compiles(capsys):
    from renderer.app.cli import main

    assert main(["wgsl", "--dump", "--model", "gouraud", "--interpolation", "linear", "--textured"]) == 0
    out = capsys.readouterr().out
    header, _ = out.split("\n\n", 1)
    assert out.endswith(variant("gouraud", "linear", True).source()) and "FINITE_ALPHA" not in header
    assert "(vertex, stride 44): @location(0) float32x3 at 0," in header
    assert main(["wgsl", "--dump", "--model", "phong", "--display"]) == 0
    assert "FINITE_ALPHA = 1, FINITE_INPUTS = 1" in capsys.readouterr().out
    assert main(["wgsl"]) == 0
    listing = capsys.readouterr().out.splitlines()
    assert len(listing) == 1 + len(VARIANTS)
    assert sum(line.split()[0] == "gouraud/linear/textured/outputs/instanced" for line in listing[1:]) == 1
    for argv, message in (
        (["--dump", "--model", "flat", "--interpolation", "linear"], "flat has no linear interpolation"),
        (["--dump"], "--dump needs --model"),
    ):
        with pytest.raises(SystemExit) as exit_:
            main(["wgsl", *argv])
        assert exit_.value.code == 2 and message in capsys.readouterr().err
