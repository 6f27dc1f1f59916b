// Instanced draws on the page, as renderer/gpu/instances.py and renderer/gpu/cull.py draw them natively.
// The groups, the order they are drawn in and their Instance blocks come from Python
// (renderer/app/web_instances.py: the native grouping and packing), per model choice; this script uploads
// the blocks, runs the same wgsl/cull.wgsl each frame (one workgroup per group: each member's bounding
// sphere against the view's frustum, the visible ones compacted in order, their count written into the
// draw's indirect arguments) and hands page.js one drawIndexedIndirect per group: WebGPU in a browser has
// no multi-draw. A group the browser's limits cannot bind is drawn node by node, and says why.
"use strict";
window.shadeInstancing = (device, DATA, { cameraBuffer, bytes }) => {
  const I = DATA.instancing;
  const B = I.blocks;
  const WORKGROUP = 64; // wgsl/cull.wgsl's @workgroup_size
  const STORAGE_IN_CULL = 3; // instances, members, draw arguments
  const STORAGE_IN_VERTEX = 2; // instances, instance_nodes (wgsl/instance_bindings.wgsl)

  // Why a group of `count` members cannot be drawn instanced under these limits (null: it can).
  function reason(count, limits) {
    const size = count * B.Instance.size;
    if (limits.maxStorageBuffersPerShaderStage < STORAGE_IN_CULL)
      return `the browser allows ${limits.maxStorageBuffersPerShaderStage} storage buffers per shader stage (the cull pass binds ${STORAGE_IN_CULL})`;
    if (limits.maxStorageBuffersInVertexStage !== undefined && limits.maxStorageBuffersInVertexStage < STORAGE_IN_VERTEX)
      return `the browser allows ${limits.maxStorageBuffersInVertexStage} storage buffers in the vertex stage (an instanced draw reads ${STORAGE_IN_VERTEX})`;
    const binding = Math.min(limits.maxStorageBufferBindingSize, limits.maxBufferSize);
    if (size > binding)
      return `its ${count.toLocaleString("en")} Instance blocks are ${size.toLocaleString("en")} bytes, over the browser's largest storage binding (${binding.toLocaleString("en")} bytes)`;
    if (limits.maxComputeWorkgroupSizeX < WORKGROUP || limits.maxComputeInvocationsPerWorkgroup < WORKGROUP)
      return `the browser's compute workgroups are smaller than the cull pass's ${WORKGROUP} invocations`;
    return null;
  }

  const COMPUTE = GPUShaderStage.COMPUTE;
  const entries = (types, visibility) => types.map((type, binding) => ({ binding, visibility, buffer: { type } }));
  // Group 1 of an instanced draw: the blocks and the member list, read by the vertex stage only (the
  // fragment stage gets what it needs of them as flat varyings: renderer/shading/variants.py).
  const layout = device.createBindGroupLayout({ label: "instances: blocks+members", entries: entries(["read-only-storage", "read-only-storage"], GPUShaderStage.VERTEX) });
  const frameLayout = device.createBindGroupLayout({ label: "cull: camera+frustum", entries: entries(["uniform", "uniform"], COMPUTE) });
  const groupLayout = device.createBindGroupLayout({ label: "cull: instances+members+args", entries: entries(["read-only-storage", "storage", "storage"], COMPUTE) });
  const module = device.createShaderModule({ label: "cull.wgsl", code: I.cull_wgsl });
  const cullPipeline = device.createComputePipeline({
    label: "cull",
    layout: device.createPipelineLayout({ label: "cull pipeline layout", bindGroupLayouts: [frameLayout, groupLayout] }),
    compute: { module, entryPoint: "cull" },
  });
  const frustum = device.createBuffer({ label: "u_frustum", size: B.Frustum.size, usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST });
  const frameGroup = device.createBindGroup({
    label: "cull frame bind group",
    layout: frameLayout,
    entries: [cameraBuffer, frustum].map((buffer, binding) => ({ binding, resource: { buffer } })),
  });

  const groups = I.groups.map((g, index) => ({ ...g, index, reason: reason(g.members.length, device.limits), gpu: null }));
  const fallbacks = groups.filter((g) => g.reason !== null).map((g) => ({ group: g.index, nodes: g.members.length, reason: g.reason }));

  // The group's buffers, made when it is first drawn (a group of a model nobody picks costs nothing).
  function gpuOf(group) {
    if (group.gpu) return group.gpu;
    const n = group.members.length;
    const label = `group ${group.index} ×${n}`;
    const usage = GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_DST;
    const blocks = device.createBuffer({ label: `${label} instances`, size: n * B.Instance.size, usage });
    const members = device.createBuffer({ label: `${label} members`, size: n * 4, usage: usage | GPUBufferUsage.COPY_SRC });
    const args = device.createBuffer({ label: `${label} draw arguments`, size: B.DrawArgs.size, usage: usage | GPUBufferUsage.INDIRECT | GPUBufferUsage.COPY_SRC });
    const bindGroup = device.createBindGroup({ label: `${label} instance bind group`, layout, entries: [blocks, members].map((buffer, binding) => ({ binding, resource: { buffer } })) });
    const cullGroup = device.createBindGroup({ label: `${label} cull bind group`, layout: groupLayout, entries: [blocks, members, args].map((buffer, binding) => ({ binding, resource: { buffer } })) });
    group.gpu = { blocks, members, args, bindGroup, cullGroup, written: null, indexCount: null };
    return group.gpu;
  }

  // The blocks of the tessellation step drawn, the shininess slider's n (null: each node's own) written
  // into each member's Material, as page.js does for a node's own block.
  const shininessAt = B.Instance.fields.material.offset + DATA.layouts.Material.fields.specular.offset + 12;
  function writeBlocks(group, step, shininess) {
    const gpu = gpuOf(group);
    const which = `${group.block_of_step[step]}/${shininess}`;
    if (gpu.written === which) return;
    const block = bytes(group.blocks[group.block_of_step[step]]);
    if (shininess !== null) {
      const view = new DataView(block.buffer);
      for (let i = 0; i < group.members.length; i++) view.setFloat32(i * B.Instance.size + shininessAt, shininess, true);
    }
    device.queue.writeBuffer(gpu.blocks, 0, block);
    gpu.written = which;
  }

  // The indirect arguments but the instance count (the cull pass writes it): the mesh's index count.
  function writeArgs(group, indexCount) {
    const gpu = gpuOf(group);
    if (gpu.indexCount === indexCount) return;
    const f = B.DrawArgs.fields;
    const args = new Uint32Array(B.DrawArgs.size / 4);
    args[f.index_count.offset / 4] = indexCount;
    args[f.instance_count.offset / 4] = group.members.length;
    device.queue.writeBuffer(gpu.args, 0, args);
    gpu.indexCount = indexCount;
  }

  // The six inward planes (n, d), |n| = 1, of a reversed-Z clip_from_rel (row-major array of 16), as
  // renderer/gpu/frame.py frustum_planes (Gribb & Hartmann).
  function frustumPlanes(m) {
    const row = (r) => m.slice(r * 4, r * 4 + 4);
    const [r0, r1, r2, r3] = [0, 1, 2, 3].map(row);
    const plus = (a, b) => a.map((x, i) => x + b[i]);
    const minus = (a, b) => a.map((x, i) => x - b[i]);
    return [plus(r3, r0), minus(r3, r0), plus(r3, r1), minus(r3, r1), r2, minus(r3, r2)].map((p) => {
      const n = Math.hypot(p[0], p[1], p[2]);
      return p.map((x) => x / n);
    });
  }

  function frustumBlock(clipFromRel) {
    const out = new Float32Array(B.Frustum.size / 4);
    const f = B.Frustum.fields.planes;
    frustumPlanes(clipFromRel).forEach((p, k) => out.set(p, (f.offset + k * f.stride) / 4));
    return out;
  }

  // What one model choice draws, in order: {group} for an instanced draw, {node: index} otherwise (a
  // node alone, or each member of a group the browser cannot draw instanced).
  function drawList(choice) {
    const out = [];
    for (const item of I.draws[choice]) {
      if (item.node !== undefined) out.push(item);
      else if (groups[item.group].reason === null) out.push({ group: groups[item.group] });
      else out.push(...groups[item.group].members.map((node) => ({ node })));
    }
    return out;
  }

  let lastCulled = [];
  // Before the frame's render pass: the cull pass over the list's groups, with this view's frustum
  // (`clipFromRel`: the camera block's); `indexCount(group)` is the index count of the mesh it draws.
  function cull(encoder, list, clipFromRel, step, shininess, indexCount) {
    const culled = list.filter((item) => item.group).map((item) => item.group);
    lastCulled = culled;
    if (!culled.length) return;
    for (const group of culled) {
      writeBlocks(group, step, shininess);
      writeArgs(group, indexCount(group));
    }
    device.queue.writeBuffer(frustum, 0, frustumBlock(clipFromRel));
    const pass = encoder.beginComputePass({ label: "cull pass" });
    pass.setPipeline(cullPipeline);
    pass.setBindGroup(0, frameGroup);
    for (const group of culled) {
      pass.setBindGroup(1, group.gpu.cullGroup);
      pass.dispatchWorkgroups(1);
    }
    pass.end();
  }

  // How many members the last frame's cull passes kept, per group and in all (read back: it waits for
  // that frame, so only when asked, as Renderer.gpu_visible).
  async function visible() {
    const offset = B.DrawArgs.fields.instance_count.offset;
    const staging = lastCulled.map((group) => {
      const buffer = device.createBuffer({ label: `group ${group.index} visible count`, size: 4, usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ });
      return { group, buffer };
    });
    const encoder = device.createCommandEncoder({ label: "visible count readback" });
    for (const { group, buffer } of staging) encoder.copyBufferToBuffer(group.gpu.args, offset, buffer, 0, 4);
    device.queue.submit([encoder.finish()]);
    const perGroup = [];
    for (const { group, buffer } of staging) {
      await buffer.mapAsync(GPUMapMode.READ);
      perGroup.push({ group: group.index, tested: group.members.length, kept: new Uint32Array(buffer.getMappedRange())[0] });
      buffer.unmap();
      buffer.destroy();
    }
    return { kept: perGroup.reduce((n, g) => n + g.kept, 0), tested: perGroup.reduce((n, g) => n + g.tested, 0), groups: perGroup };
  }

  async function errors() {
    const info = await module.getCompilationInfo();
    return info.messages.filter((m) => m.type === "error").map((m) => `${m.lineNum}:${m.linePos} ${m.message}`);
  }

  return { layout, drawList, cull, visible, errors, fallbacks, reason, frustumBlock };
};
