"""The web page's instanced draws: which nodes the page draws with one ``drawIndexedIndirect``, and the
bytes it needs for them, from the native renderer's own grouping and packing.

Natively (renderer/gpu/instances.py) nodes with the same mesh, pipeline key and texture are one batch
(``batched`` over ``Pending.batch_key``), drawn in the order of each batch's first node; a batch of at
least ``MIN_INSTANCES`` is one instanced draw, culled in a compute pass (wgsl/cull.wgsl). The page's
nodes are grouped here by the same ``batched`` on the page's own pipeline key — the variant a node
draws under the page's model choice, its cull mode and winding, its override constants — with the
mesh (the same mesh object natively; the same buffers at every tessellation step on the page) and the
texture; once per model choice (the scene's models, or flat / Gouraud / Phong for every node), since
the variant is part of the key. Each group's Instance blocks are ``uniforms.pack_instances`` of its
members, as the native first frame writes them, for each tessellation step whose bounding spheres
differ (the cull test's sphere is the drawn mesh's). The script (page/instancing.js) uploads them,
runs cull.wgsl each frame with the page camera's frustum, and checks the browser's limits per group.
"""

import base64
import dataclasses

import numpy as np

from renderer.gpu.instances import MIN_INSTANCES, batched
from renderer.scene import transforms
from renderer.scene.materials import ShadingModel
from renderer.scene.meshes import Mesh
from renderer.shading import uniforms
from renderer.shading.variants import all_variants, variant
from renderer.wgsl import load_wgsl

# The page's model choices: "scene" (each node's own model), then every node under one model.
CHOICES = ("scene", *(m.value for m in ShadingModel))


def page_draws(v) -> bool:
    """Whether the page draws instanced with variant ``v``: no outputs there, the blocks loaded from
    storage (its script fills no attribute buffer), and ke always carried (its groups do not split on
    HAS_EMISSIVE)."""
    return v.instanced and not (v.outputs or v.attributes or v.shared_material) and v.emissive


def _key(entry: dict, node, choice: str) -> tuple:
    """What the nodes of one of the page's instanced draws share (native: ``Pending.batch_key``)."""
    model = entry["model"] if choice == "scene" else choice
    shader = variant(model, entry["interpolation"], entry["texture"] is not None)
    constants = tuple(sorted(entry["constants"].items()))
    pipeline = (shader.name, entry["cull"], entry["front"], constants)
    return (pipeline, id(node.mesh.content), tuple(entry["meshes"]), entry["texture"])


def _b64(array: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(array).tobytes()).decode("ascii")


def _blocks(members: list[int], drawables, entries: list[dict], meshes: list[Mesh], steps: int) -> dict:
    """The group's Instance blocks per tessellation step (a step whose bytes equal an earlier step's
    points at those): the members' Model and Material as ``pack_model`` / ``pack_material`` give the
    per-node blocks, and each member's bounding sphere of the mesh that step draws (the members share
    it), placed from stacked matrices as frame.py's ``_node_memos`` places a first frame's copies."""
    worlds = np.stack([drawables[i][1] for i in members])
    materials = [drawables[i][0].material for i in members]
    blocks: list[str] = []
    of_step = []
    for step in range(steps):
        centre, radius = meshes[entries[members[0]]["meshes"][step]].bounding_sphere
        centres = np.broadcast_to(np.asarray(centre, dtype=np.float64), (len(members), 3))
        where, radii = transforms.place_spheres(worlds, centres, radius)
        packed = uniforms.pack_instances(worlds, materials, members, where, radii)
        text = _b64(packed)
        if text not in blocks:
            blocks.append(text)
        of_step.append(blocks.index(text))
    return {"members": members, "blocks": blocks, "block_of_step": of_step}


def instancing(drawables, entries: list[dict], meshes: list[Mesh], steps: int, entry_of) -> dict | None:
    """The page data's ``instancing`` entry, or None where no model choice has two nodes to group (the
    page then draws node by node, and its data is what it was before instancing)."""
    groups: list[dict] = []
    index: dict[tuple[int, ...], int] = {}
    draws: dict[str, list[dict]] = {}
    for choice in CHOICES:
        items = []
        key = lambda i, choice=choice: _key(entries[i], drawables[i][0], choice)  # noqa: E731
        for batch in batched(range(len(entries)), key).values():
            if len(batch) < MIN_INSTANCES:
                items += [{"node": i} for i in batch]
                continue
            members = tuple(batch)
            if members not in index:
                index[members] = len(groups)
                groups.append(_blocks(list(members), drawables, entries, meshes, steps))
            items.append({"group": index[members]})
        draws[choice] = items
    if not groups:
        return None
    instanced = [v for v in all_variants() if page_draws(v)]
    blocks = (uniforms.INSTANCE, uniforms.FRUSTUM, uniforms.DRAW_ARGS)
    return {
        "cull_wgsl": load_wgsl("cull"),
        "blocks": {s.name: uniforms.layout(s) for s in blocks},
        # Every instanced variant, as the page's other variants, and the one drawn for each plain one.
        "variants": {v.name: entry_of(v) for v in instanced},
        "instanced_of": {dataclasses.replace(v, instanced=False).name: v.name for v in instanced},
        "groups": groups,
        "draws": draws,
    }
