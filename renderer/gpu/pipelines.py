"""Render pipelines, created once per key (shader variant, colour format, samples, constants, culling) and
cached. The shader variant (renderer/shading/variants.py) gives the module's WGSL, its entry points, its
vertex layout and the override values it always sets; textured variants also take a third bind group
(texture + sampler), untextured ones the two-group layout."""

from dataclasses import dataclass

import wgpu

from renderer.io import outputs
from renderer.shading.variants import ShaderVariant, VertexLayout
from renderer.wgsl import load_wgsl

DEPTH_FORMAT = "depth32float"
# The extra colour targets of wgsl/outputs.wgsl, in location order 1, 2, 3 (the output table's: view depth,
# unit world normal (xyz), node index). Pipelines and passes with them are separate variants: a plain
# frame has none.
OUTPUT_FORMATS = tuple(k.gpu_format for k in outputs.EXTRA)


def is_display_format(color_format: str) -> bool:
    """An 8-bit target (the offscreen display target, the window): no NaN, alpha says finiteness."""
    return "8unorm" in color_format


# The smooth vertex buffer read for its positions only (the wireframe overlay).
_SMOOTH = VertexLayout.SMOOTH.buffer_layout
POSITION_ONLY_LAYOUT = {**_SMOOTH, "attributes": _SMOOTH["attributes"][:1]}


@dataclass(frozen=True)
class PipelineKey:
    variant: ShaderVariant
    color_format: str
    sample_count: int
    reversed_z: bool = True
    constants: tuple[tuple[str, float], ...] = ()  # WGSL override values; () = the full equation
    cull_mode: str = "none"
    front_face: str = "ccw"


class Pipelines:
    """Bind group layouts (shared by all models) and the lazily built pipeline for each key."""

    def __init__(self, device):
        self.device = device
        visibility = wgpu.ShaderStage.VERTEX | wgpu.ShaderStage.FRAGMENT
        uniform = {"type": wgpu.BufferBindingType.uniform}
        entries = [{"binding": b, "visibility": visibility, "buffer": uniform} for b in (0, 1)]
        self.frame_layout = device.create_bind_group_layout(label="frame: camera+lights", entries=entries)
        self.node_layout = device.create_bind_group_layout(label="node: model+material", entries=entries)
        self.layout = device.create_pipeline_layout(
            label="shade pipeline layout", bind_group_layouts=[self.frame_layout, self.node_layout]
        )
        fragment = wgpu.ShaderStage.FRAGMENT
        texture = {"sample_type": "float", "view_dimension": "2d"}
        self.texture_layout = device.create_bind_group_layout(
            label="texture: base colour+sampler",
            entries=[
                {"binding": 0, "visibility": fragment, "texture": texture},
                {"binding": 1, "visibility": fragment, "sampler": {"type": "filtering"}},
            ],
        )
        self.textured_layout = device.create_pipeline_layout(
            label="shade textured pipeline layout",
            bind_group_layouts=[self.frame_layout, self.node_layout, self.texture_layout],
        )
        # An instanced draw's group 1: the group's Instance blocks and the members it draws (read by the
        # vertex stage where it loads them from storage: wgsl/instance_bindings.wgsl), and the members'
        # one Material where they all have the same (wgsl/instance_shared_material.wgsl).
        storage = {"type": wgpu.BufferBindingType.read_only_storage}
        self.instance_layout = device.create_bind_group_layout(
            label="instances: blocks+members+shared material",
            entries=[
                *({"binding": b, "visibility": visibility, "buffer": storage} for b in (0, 1)),
                {"binding": 2, "visibility": visibility, "buffer": uniform},
            ],
        )
        self.instanced_layout = device.create_pipeline_layout(
            label="shade instanced pipeline layout",
            bind_group_layouts=[self.frame_layout, self.instance_layout],
        )
        self.instanced_textured_layout = device.create_pipeline_layout(
            label="shade instanced textured pipeline layout",
            bind_group_layouts=[self.frame_layout, self.instance_layout, self.texture_layout],
        )
        self._modules: dict[ShaderVariant, object] = {}
        self._pipelines: dict[PipelineKey, object] = {}
        self.created = 0  # pipelines built so far (each key once)

    def module(self, variant: ShaderVariant):
        """The variant's shader module (its generated WGSL), compiled once."""
        if variant not in self._modules:
            self._modules[variant] = self.device.create_shader_module(
                label=f"{variant.name}.wgsl", code=variant.source()
            )
        return self._modules[variant]

    def get(self, key: PipelineKey):
        if key not in self._pipelines:
            self._pipelines[key] = self._create(key)
            self.created += 1
        return self._pipelines[key]

    def wireframe(self, color_format: str, sample_count: int):
        """The line pipeline of the wireframe overlay (positions only, same bind groups)."""
        key = ("wireframe", color_format, sample_count)
        if key not in self._pipelines:
            module = self.device.create_shader_module(label="wireframe.wgsl", code=load_wgsl("wireframe"))
            self._pipelines[key] = self.device.create_render_pipeline(
                label=f"wireframe/{color_format}/x{sample_count}",
                layout=self.layout,
                vertex={"module": module, "entry_point": "vs_main", "buffers": [POSITION_ONLY_LAYOUT]},
                primitive={"topology": wgpu.PrimitiveTopology.line_list},
                depth_stencil={
                    "format": DEPTH_FORMAT,
                    "depth_write_enabled": False,
                    "depth_compare": wgpu.CompareFunction.greater_equal,
                },
                multisample={"count": sample_count},
                fragment={"module": module, "entry_point": "fs_main", "targets": [{"format": color_format}]},
            )
            self.created += 1
        return self._pipelines[key]

    def _layout_of(self, variant: ShaderVariant):
        if variant.instanced:
            return self.instanced_textured_layout if variant.textured else self.instanced_layout
        return self.textured_layout if variant.textured else self.layout

    def _create(self, key: PipelineKey):
        variant = key.variant
        module = self.module(variant)
        vs, fs = variant.entry_points
        targets = [{"format": key.color_format}]
        if variant.outputs:
            targets += [{"format": f} for f in OUTPUT_FORMATS]
        label = f"{variant.model.value}/{variant.interpolation.value}/{key.color_format}/x{key.sample_count}"
        label += "/textured" if variant.textured else ""
        label += "" if key.reversed_z else "/standard-z"
        label += "".join(f"/{k}={v:g}" for k, v in key.constants) + f"/cull-{key.cull_mode}"
        label += "/outputs" if variant.outputs else ""
        label += "/instanced" if variant.instanced else ""
        # Reversed Z: nearer is larger. The standard mapping exists only to measure what reversed Z fixes.
        compare = wgpu.CompareFunction.greater if key.reversed_z else wgpu.CompareFunction.less
        constants = {**dict(key.constants), **variant.constants(is_display_format(key.color_format))}
        return self.device.create_render_pipeline(
            label=label,
            layout=self._layout_of(variant),
            # The same override values go to both stages: a constant given to one stage only leaves the
            # other at its default.
            vertex={
                "module": module,
                "entry_point": vs,
                "buffers": variant.vertex_buffers,
                "constants": constants,
            },
            primitive={
                "topology": wgpu.PrimitiveTopology.triangle_list,
                "front_face": key.front_face,
                "cull_mode": key.cull_mode,
            },
            depth_stencil={
                "format": DEPTH_FORMAT,
                "depth_write_enabled": True,
                "depth_compare": compare,
            },
            multisample={"count": key.sample_count},
            fragment={
                "module": module,
                "entry_point": fs,
                "targets": targets,
                "constants": constants,
            },
        )
