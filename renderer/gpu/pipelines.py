"""Render pipelines, created once per (model, interpolation, colour format, samples) and cached."""

from dataclasses import dataclass

import wgpu

from renderer.gpu.mesh_buffers import FLAT_LAYOUT, SMOOTH_LAYOUT
from renderer.materials import Interpolation, ShadingModel
from renderer.wgsl import load_wgsl

DEPTH_FORMAT = "depth32float"


@dataclass(frozen=True)
class PipelineKey:
    model: ShadingModel
    interpolation: Interpolation
    color_format: str
    sample_count: int
    reversed_z: bool = True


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
        self._modules: dict[ShadingModel, object] = {}
        self._pipelines: dict[PipelineKey, object] = {}

    def module(self, model: ShadingModel):
        if model not in self._modules:
            self._modules[model] = self.device.create_shader_module(
                label=f"{model.value}.wgsl", code=load_wgsl(model.value)
            )
        return self._modules[model]

    def get(self, key: PipelineKey):
        if key not in self._pipelines:
            self._pipelines[key] = self._create(key)
        return self._pipelines[key]

    def _create(self, key: PipelineKey):
        module = self.module(key.model)
        linear = key.model is ShadingModel.GOURAUD and key.interpolation is Interpolation.LINEAR
        vs, fs = ("vs_linear", "fs_linear") if linear else ("vs_main", "fs_main")
        layout = FLAT_LAYOUT if key.model is ShadingModel.FLAT else SMOOTH_LAYOUT
        label = f"{key.model.value}/{key.interpolation.value}/{key.color_format}/x{key.sample_count}"
        label += "" if key.reversed_z else "/standard-z"
        # Reversed Z: nearer is larger. The standard mapping exists only to measure what reversed Z fixes.
        compare = wgpu.CompareFunction.greater if key.reversed_z else wgpu.CompareFunction.less
        return self.device.create_render_pipeline(
            label=label,
            layout=self.layout,
            vertex={"module": module, "entry_point": vs, "buffers": [layout]},
            primitive={
                "topology": wgpu.PrimitiveTopology.triangle_list,
                "front_face": wgpu.FrontFace.ccw,
                # No culling yet: mirrored transforms flip winding and open meshes show back faces.
                "cull_mode": wgpu.CullMode.none,
            },
            depth_stencil={
                "format": DEPTH_FORMAT,
                "depth_write_enabled": True,
                "depth_compare": compare,
            },
            multisample={"count": key.sample_count},
            fragment={"module": module, "entry_point": fs, "targets": [{"format": key.color_format}]},
        )
