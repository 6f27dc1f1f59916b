// The scanline rasterizer on the page: the frame of renderer/gpu/scanline.py in JavaScript, with the same
// WGSL (wgsl/scanline.wgsl, embedded in DATA.scanline). The nodes are grouped into batches by pipeline
// (renderer/gpu/scanline_batches.py): per batch one vertex pass (the model's vertex stage) over all its
// nodes' vertices, then the depth, owner and colour passes of the edge walk (one shader, the pass a
// uniform), one dispatch per batch each, then one render pass that copies the covered pixels into the
// target, depth-tested. No shading here: the script sets up buffers, bind groups and dispatches, as
// page.js does for the hardware path.
"use strict";
window.shadeScanline = (device, DATA, { cameraBuffer, lightsBuffer, bytes, materialOf }) => {
  const S = DATA.scanline;
  const COMPUTE = GPUShaderStage.COMPUTE;
  const WORKGROUP = 64;
  const MAX_GROUPS_X = 65535; // WebGPU's per-dimension dispatch limit; larger counts go 2-D
  const CULL = { none: 0, "back/ccw": 1, "back/cw": 2 };

  const layout = (label, types, visibility = COMPUTE) =>
    device.createBindGroupLayout({ label, entries: types.map((type, binding) => ({ binding, visibility, buffer: { type } })) });
  const frameLayout = layout("scanline frame: camera+lights", ["uniform", "uniform"]);
  const nodeLayout = layout("scanline batch: instances+nodes", ["read-only-storage", "uniform"]);
  const meshLayout = layout("scanline mesh: raster+vertices&indices+shaded", ["uniform", "read-only-storage", "storage"]);
  const buffersLayout = layout("scanline buffers: view+depth+owner+colour+extra+trace", ["uniform", "storage", "storage", "storage", "storage", "storage"], COMPUTE | GPUShaderStage.FRAGMENT);
  const emptyLayout = device.createBindGroupLayout({ label: "scanline empty group", entries: [] });
  const empty = device.createBindGroup({ label: "scanline empty group", layout: emptyLayout, entries: [] });
  const computeLayout = device.createPipelineLayout({ label: "scanline compute layout", bindGroupLayouts: [frameLayout, nodeLayout, meshLayout, buffersLayout] });
  const presentLayout = device.createPipelineLayout({ label: "scanline present layout", bindGroupLayouts: [emptyLayout, emptyLayout, emptyLayout, buffersLayout] });
  const module = device.createShaderModule({ label: "scanline.wgsl", code: S.wgsl });
  const frameGroup = device.createBindGroup({
    label: "scanline frame group",
    layout: frameLayout,
    entries: [
      { binding: 0, resource: { buffer: cameraBuffer } },
      { binding: 1, resource: { buffer: lightsBuffer } },
    ],
  });

  const cache = new Map();
  const cached = (key, make) => {
    if (!cache.has(key)) cache.set(key, make());
    return cache.get(key);
  };

  function compute(entryPoint, constants) {
    return cached(JSON.stringify(["compute", entryPoint, constants]), () =>
      device.createComputePipeline({ label: `scanline ${entryPoint}`, layout: computeLayout, compute: { module, entryPoint, constants } }),
    );
  }

  function present(format) {
    // The canvas's 8-bit target gets FINITE_ALPHA, as the native display formats; the float target not.
    const constants = format === "rgba32float" ? {} : { FINITE_ALPHA: 1 };
    return cached(`present/${format}`, () =>
      device.createRenderPipeline({
        label: `scanline present/${format}`,
        layout: presentLayout,
        vertex: { module, entryPoint: "vs_present", buffers: [] },
        primitive: { topology: "triangle-list" },
        // Against what the target holds, as a hardware draw is: reversed Z, strictly nearer wins.
        depthStencil: { format: "depth32float", depthWriteEnabled: true, depthCompare: "greater" },
        fragment: { module, entryPoint: "fs_present", constants, targets: [{ format }] },
      }),
    );
  }

  // A batch's buffers: its nodes' vertices end to end and their indices rebased onto them (the same bytes
  // page.js uploads as vertex buffers), one vertex-pass output per vertex, their Instance blocks (Model +
  // Material), the node table (first vertex, first triangle, first key, cull mode; then the totals) and
  // the totals in u_raster. The mesh buffers are made once per membership; the rest is written per frame.
  function batchBuffers(items) {
    const ident = items.map(({ node, meshIndex, kind }) => `${DATA.nodes.indexOf(node)}/${meshIndex}/${kind}`).join(" ");
    return cached(`batch/${ident}`, () => {
      const parts = items.map(({ meshIndex, kind }) => DATA.meshes[meshIndex][kind]);
      const vertexBytes = parts.map((m) => bytes(m.vertices));
      const indexArrays = parts.map((m) => new Uint32Array(bytes(m.indices).buffer));
      const firsts = [0];
      vertexBytes.forEach((v, i) => firsts.push(firsts[i] + v.byteLength / (4 * S.stride[items[i].kind])));
      // One buffer: the vertex floats' bits, then the indices (scanline.wgsl's `mesh`; u_raster.counts.w).
      const indexWord = vertexBytes.reduce((n, v) => n + v.byteLength, 0) / 4;
      const indexCount = indexArrays.reduce((n, a) => n + a.length, 0);
      const words = new Uint32Array(Math.max(4, indexWord + indexCount));
      let at = 0;
      for (const v of vertexBytes) {
        words.set(new Uint32Array(v.buffer, v.byteOffset, v.byteLength / 4), at);
        at += v.byteLength / 4;
      }
      indexArrays.forEach((a, i) => {
        words.set(a.map((k) => k + firsts[i]), at);
        at += a.length;
      });
      const storage = GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_DST;
      const make = (label, size, usage) => device.createBuffer({ label: `scanline batch ${label}`, size, usage });
      const meshBuffer = make("mesh", words.byteLength, storage);
      device.queue.writeBuffer(meshBuffer, 0, words);
      const vertexCount = firsts[firsts.length - 1];
      const shaded = make("shaded vertices", Math.max(S.shaded_bytes, S.shaded_bytes * vertexCount), GPUBufferUsage.STORAGE);
      const instances = make("instances", items.length * S.blocks.Instance.size, storage);
      const table = make("nodes", S.table_bytes, GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST);
      const raster = make("u_raster", S.blocks.Raster.size, GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST);
      const nodeGroup = device.createBindGroup({
        label: "scanline batch node group",
        layout: nodeLayout,
        entries: [instances, table].map((buffer, binding) => ({ binding, resource: { buffer } })),
      });
      const meshGroup = device.createBindGroup({
        label: "scanline batch mesh group",
        layout: meshLayout,
        entries: [raster, meshBuffer, shaded].map((buffer, binding) => ({ binding, resource: { buffer } })),
      });
      const triangles = parts.map((m) => m.count / 3);
      return { instances, table, raster, nodeGroup, meshGroup, firsts, triangles, vertexCount, indexWord, triangleCount: indexCount / 3 };
    });
  }

  // The batch's blocks for this frame: each node's Instance (its Model block and current Material), the
  // node table with each node's first key in the frame's draw order, and the totals.
  function writeBatch(batch, items) {
    const I = S.blocks.Instance;
    const blocks = new Uint8Array(items.length * I.size);
    const table = new Uint32Array(4 * (items.length + 1));
    let triangle = 0;
    items.forEach(({ node, key }, i) => {
      blocks.set(bytes(node.model_block), i * I.size + I.fields.model.offset);
      blocks.set(materialOf(node), i * I.size + I.fields.material.offset);
      table.set([batch.firsts[i], triangle, key, CULL[node.cull === "none" ? "none" : `${node.cull}/${node.front}`]], 4 * i);
      triangle += batch.triangles[i];
    });
    table.set([batch.vertexCount, triangle, 0, 0], 4 * items.length);
    const totals = new Uint32Array(S.blocks.Raster.size / 4);
    totals.set([items.length, triangle, batch.vertexCount, batch.indexWord], S.blocks.Raster.fields.counts.offset / 4);
    device.queue.writeBuffer(batch.instances, 0, blocks);
    device.queue.writeBuffer(batch.table, 0, table);
    device.queue.writeBuffer(batch.raster, 0, totals);
  }

  // Depth bits, owner, colour (and the unused normal/depth and trace) per pixel of a viewport, and the
  // three passes' groups 3 with their u_view blocks.
  function frameBuffers(viewport) {
    return cached(`buffers/${viewport.join(",")}`, () => {
      const [x, y, w, h] = viewport;
      const usage = GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_DST;
      const make = (label, size) => device.createBuffer({ label: `scanline ${label} ${w}x${h}`, size, usage });
      const depth = make("depth bits", 4 * w * h);
      const owner = make("owner", 4 * w * h);
      const buffers = [depth, owner, make("colour", 16 * w * h), make("normal+depth", 16), make("trace", 16)];
      const V = S.blocks.View;
      const groups = [0, 1, 2].map((index) => {
        const block = new ArrayBuffer(V.size);
        new Float32Array(block, V.fields.viewport.offset, 4).set([x, y, w, h]);
        new Uint32Array(block, V.fields.pass_index.offset, 4).set([index, 0, 0, 0]);
        const view = device.createBuffer({ label: `scanline u_view pass ${index}`, size: V.size, usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST });
        device.queue.writeBuffer(view, 0, block);
        return device.createBindGroup({
          label: `scanline buffers pass ${index}`,
          layout: buffersLayout,
          entries: [view, ...buffers].map((buffer, binding) => ({ binding, resource: { buffer } })),
        });
      });
      return { depth, owner, groups };
    });
  }

  function dispatch(pass, count) {
    const groups = Math.max(1, Math.ceil(count / WORKGROUP));
    pass.dispatchWorkgroups(Math.min(groups, MAX_GROUPS_X), Math.ceil(groups / MAX_GROUPS_X));
  }

  // One frame of `draws` ({node, model, meshIndex, kind}) into the target's viewport, in draw order
  // (each triangle's key is its place in it: the first drawn wins a depth tie, as the hardware's).
  function encode(encoder, { view, depthView, format, viewport, first, background, draws, mode }) {
    // Batches: the draws grouped by pipeline (constants), each keeping the draw order's keys.
    const batches = new Map();
    let key = 0;
    for (const draw of draws) {
      const constants = { ...DATA.frame_constants, ...draw.node.constants, ...S.constants[draw.model] };
      const rasterConstants = { ...constants, INCREMENTAL: mode === "incremental" ? 1 : 0, OUTPUTS: 0 };
      const id = JSON.stringify(Object.entries(rasterConstants).sort());
      if (!batches.has(id)) batches.set(id, { vertex: compute("cs_vertex", constants), raster: compute("cs_raster", rasterConstants), members: [] });
      batches.get(id).members.push({ ...draw, key });
      key += DATA.meshes[draw.meshIndex][draw.kind].count / 3;
    }
    const items = [...batches.values()].map(({ vertex, raster, members }) => {
      const batch = batchBuffers(members);
      writeBatch(batch, members);
      return { vertex, raster, batch };
    });
    const { depth, owner, groups } = frameBuffers(viewport);
    encoder.clearBuffer(depth);
    encoder.clearBuffer(owner);
    const cp = encoder.beginComputePass({ label: "scanline passes" });
    cp.setBindGroup(0, frameGroup);
    cp.setBindGroup(3, groups[0]);
    for (const item of items) {
      cp.setPipeline(item.vertex);
      cp.setBindGroup(1, item.batch.nodeGroup);
      cp.setBindGroup(2, item.batch.meshGroup);
      dispatch(cp, item.batch.vertexCount);
    }
    for (const group of groups) {
      cp.setBindGroup(3, group); // depth, owner, colour: every node's triangles in each
      for (const item of items) {
        cp.setPipeline(item.raster);
        cp.setBindGroup(1, item.batch.nodeGroup);
        cp.setBindGroup(2, item.batch.meshGroup);
        dispatch(cp, item.batch.triangleCount);
      }
    }
    cp.end();
    const [r, g, b] = background;
    const [vx, vy, vw, vh] = viewport;
    const rp = encoder.beginRenderPass({
      label: "scanline present pass",
      colorAttachments: [{ view, clearValue: { r, g, b, a: 0 }, loadOp: first ? "clear" : "load", storeOp: "store" }],
      depthStencilAttachment: { view: depthView, depthClearValue: 0, depthLoadOp: first ? "clear" : "load", depthStoreOp: "store" },
    });
    rp.setViewport(vx, vy, vw, vh, 0, 1);
    rp.setScissorRect(vx, vy, vw, vh);
    rp.setPipeline(present(format));
    [0, 1, 2].forEach((i) => rp.setBindGroup(i, empty));
    rp.setBindGroup(3, groups[2]);
    rp.draw(3);
    rp.end();
  }

  async function errors() {
    const info = await module.getCompilationInfo();
    return info.messages.filter((m) => m.type === "error").map((m) => `${m.lineNum}:${m.linePos} ${m.message}`);
  }

  return { encode, errors };
};
