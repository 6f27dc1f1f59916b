"""Draw a scene into any colour/depth target: the one render function the offscreen command and the
window share. Uniforms are written from the scene graph each frame; GPU objects are cached per mesh,
per node and per pipeline key.
"""

from dataclasses import dataclass

import numpy as np
import wgpu

from renderer import transforms, uniforms
from renderer.gpu.mesh_buffers import GpuMesh, upload
from renderer.gpu.pipelines import PipelineKey, Pipelines
from renderer.lights import PointLight
from renderer.materials import Interpolation, ShadingModel
from renderer.scene import Node, Scene


@dataclass
class Target:
    """Where a frame goes: views for colour (and its MSAA resolve) and depth, and their formats."""

    color_view: object
    depth_view: object
    color_format: str
    size: tuple[int, int]
    sample_count: int = 1
    resolve_view: object | None = None


@dataclass
class FrameStats:
    draws: int = 0
    triangles: int = 0
    uniform_bytes: int = 0


class Renderer:
    """Draws scenes. The two switches exist to *measure* the stability fixes, and stay on otherwise:
    ``camera_relative=False`` uploads float32 world coordinates (the naive way) and ``reversed_z=False``
    uses the conventional depth mapping.
    """

    def __init__(self, device, camera_relative: bool = True, reversed_z: bool = True):
        self.device = device
        self.camera_relative, self.reversed_z = camera_relative, reversed_z
        self.pipelines = Pipelines(device)
        usage = wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST
        self.camera_buffer = device.create_buffer(label="u_camera", size=uniforms.CAMERA.size, usage=usage)
        self.lights_buffer = device.create_buffer(label="u_lights", size=uniforms.LIGHTS.size, usage=usage)
        self.frame_group = device.create_bind_group(
            label="frame bind group",
            layout=self.pipelines.frame_layout,
            entries=[
                {"binding": 0, "resource": {"buffer": self.camera_buffer}},
                {"binding": 1, "resource": {"buffer": self.lights_buffer}},
            ],
        )
        self._meshes: dict[tuple[int, ShadingModel], tuple[object, GpuMesh]] = {}
        self._nodes: dict[int, tuple[Node, object, object, object]] = {}

    # --- cached GPU objects ------------------------------------------------------------------------

    def gpu_mesh(self, node: Node, model: ShadingModel) -> GpuMesh:
        key = (id(node.mesh), ShadingModel.FLAT if model is ShadingModel.FLAT else ShadingModel.PHONG)
        if key not in self._meshes:  # the mesh is kept alive beside its buffers so its id stays unique
            self._meshes[key] = (node.mesh, upload(self.device, node.mesh, model, label=node.name))
        return self._meshes[key][1]

    def forget(self, node: Node) -> None:
        """Release a node's uniform buffers and its mesh's vertex buffers (when replacing a mesh)."""
        entry = self._nodes.pop(id(node), None)
        if entry is not None:
            entry[1].destroy()
            entry[2].destroy()
        for key in [k for k in self._meshes if k[0] == id(node.mesh)]:
            gpu = self._meshes.pop(key)[1]
            gpu.vertex_buffer.destroy()
            if gpu.index_buffer is not None:
                gpu.index_buffer.destroy()

    def _node_resources(self, node: Node):
        if id(node) not in self._nodes:
            usage = wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST
            mb = self.device.create_buffer(
                label=f"{node.name} u_model", size=uniforms.MODEL.size, usage=usage
            )
            mat = self.device.create_buffer(
                label=f"{node.name} u_material", size=uniforms.MATERIAL.size, usage=usage
            )
            group = self.device.create_bind_group(
                label=f"{node.name} bind group",
                layout=self.pipelines.node_layout,
                entries=[
                    {"binding": 0, "resource": {"buffer": mb}},
                    {"binding": 1, "resource": {"buffer": mat}},
                ],
            )
            self._nodes[id(node)] = (node, mb, mat, group)
        return self._nodes[id(node)][1:]

    # --- uniforms -------------------------------------------------------------------------------------

    def _write(self, buffer, value: np.ndarray) -> int:
        self.device.queue.write_buffer(buffer, 0, value.tobytes())
        return value.nbytes

    def _origin(self, scene: Scene) -> np.ndarray:
        """What the CPU subtracts from every position before the float32 cast: the eye, or nothing."""
        return np.asarray(scene.camera.eye, dtype=np.float64) * (1.0 if self.camera_relative else 0.0)

    def _write_frame(self, scene: Scene, aspect: float) -> int:
        origin = self._origin(scene)
        eye_in_shader = np.asarray(scene.camera.eye, dtype=np.float64) - origin  # zero, camera-relative
        cam = uniforms.CAMERA.zeros()
        clip_from_eye_rel = scene.camera.clip_from_rel(aspect, self.reversed_z)
        cam["clip_from_rel"] = uniforms.mat(clip_from_eye_rel @ transforms.translate(-eye_in_shader))
        cam["eye"] = (*eye_in_shader, 1.0)
        lights = uniforms.LIGHTS.zeros()
        lights["ambient"] = (*scene.ambient, len(scene.lights))
        for i, light in enumerate(scene.lights):
            slot = lights["lights"][i]
            if isinstance(light, PointLight):
                # Eye-relative in float64 before the cast, like every position the GPU sees.
                slot["position_or_direction"] = (*(np.asarray(light.position) - origin), 1.0)
                slot["attenuation"] = (*light.attenuation, 0.0)
            else:
                slot["position_or_direction"] = (*light.direction, 0.0)
            slot["color"] = (*light.color, 0.0)
        return self._write(self.camera_buffer, cam) + self._write(self.lights_buffer, lights)

    def _write_node(self, node: Node, world_from_model: np.ndarray, origin: np.ndarray) -> int:
        model_buffer, material_buffer, _ = self._node_resources(node)
        m = uniforms.MODEL.zeros()
        m["rel_from_model"] = uniforms.mat(transforms.translate(-origin) @ world_from_model)
        m["normal_from_model"] = uniforms.mat(transforms.normal_from_model(world_from_model))
        mat = uniforms.MATERIAL.zeros()
        k = node.material
        mat["emissive"], mat["ambient"] = (*k.emissive, 0.0), (*k.ambient, 0.0)
        mat["diffuse"], mat["specular"] = (*k.diffuse, 0.0), (*k.specular, k.shininess)
        return self._write(model_buffer, m) + self._write(material_buffer, mat)

    # --- the frame ------------------------------------------------------------------------------------

    def render(
        self,
        scene: Scene,
        target: Target,
        model: ShadingModel | None = None,
        interpolation: Interpolation | None = None,
    ) -> FrameStats:
        """Encode and submit one frame. ``model`` and ``interpolation`` override every node's."""
        stats = FrameStats()
        w, h = target.size
        stats.uniform_bytes += self._write_frame(scene, w / h)
        origin = self._origin(scene)
        draws = []
        for node, world in scene.drawables():
            node_model = model or node.model or scene.model
            stats.uniform_bytes += self._write_node(node, world, origin)
            node_interpolation = interpolation or node.interpolation or Interpolation.PERSPECTIVE
            draws.append((node, node_model, node_interpolation, self.gpu_mesh(node, node_model)))

        encoder = self.device.create_command_encoder(label="frame encoder")
        bg = scene.background
        colour = {
            "view": target.color_view,
            "resolve_target": target.resolve_view,
            "clear_value": (bg[0], bg[1], bg[2], 0.0),  # alpha 0: no coverage
            "load_op": wgpu.LoadOp.clear,
            "store_op": wgpu.StoreOp.store,
        }
        depth = {
            "view": target.depth_view,
            "depth_clear_value": 0.0 if self.reversed_z else 1.0,  # the far plane
            "depth_load_op": wgpu.LoadOp.clear,
            "depth_store_op": wgpu.StoreOp.store,
        }
        rp = encoder.begin_render_pass(
            label="frame pass", color_attachments=[colour], depth_stencil_attachment=depth
        )
        rp.set_bind_group(0, self.frame_group)
        for node, node_model, node_interpolation, mesh in draws:
            key = PipelineKey(
                node_model, node_interpolation, target.color_format, target.sample_count, self.reversed_z
            )
            rp.set_pipeline(self.pipelines.get(key))
            rp.set_bind_group(1, self._node_resources(node)[2])
            rp.set_vertex_buffer(0, mesh.vertex_buffer)
            if mesh.index_buffer is None:
                rp.draw(mesh.count)
            else:
                rp.set_index_buffer(mesh.index_buffer, wgpu.IndexFormat.uint32)
                rp.draw_indexed(mesh.count)
            stats.draws += 1
            stats.triangles += node.mesh.triangle_count
        rp.end()
        self.device.queue.submit([encoder.finish()])
        return stats
