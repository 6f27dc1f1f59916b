// The scanline rasterizer on the page: the frame of renderer/gpu/scanline.py in JavaScript, with the same
// WGSL (wgsl/scanline.wgsl, embedded in DATA.scanline). Per node a vertex pass (the model's vertex stage),
// then over all nodes the depth, owner and colour passes of the edge walk (one shader, the pass a uniform),
// then one render pass that copies the covered pixels into the target, depth-tested. No shading here: the
// script sets up buffers, bind groups and dispatches, as page.js does for the hardware path.
"use strict";
window.shadeScanline = (device, DATA, { cameraBuffer, lightsBuffer, upload }) => {
  const S = DATA.scanline;
  const COMPUTE = GPUShaderStage.COMPUTE;
  const WORKGROUP = 64;
  const MAX_GROUPS_X = 65535; // WebGPU's per-dimension dispatch limit; larger counts go 2-D
  const CULL = { none: 0, "back/ccw": 1, "back/cw": 2 };

  const layout = (label, types, visibility = COMPUTE) =>
    device.createBindGroupLayout({ label, entries: types.map((type, binding) => ({ binding, visibility, buffer: { type } })) });
  const frameLayout = layout("scanline frame: camera+lights", ["uniform", "uniform"]);
  const nodeLayout = layout("scanline node: model+material", ["uniform", "uniform"]);
  const meshLayout = layout("scanline mesh: raster+vertices+indices+shaded", ["uniform", "read-only-storage", "read-only-storage", "storage"]);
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

  // A node's storage copies of its mesh (the same bytes page.js uploads as vertex buffers), its own
  // vertex-pass output and u_raster block, per tessellation step and vertex layout.
  function nodeMesh(node, meshIndex, kind, key) {
    const entry = cached(`mesh/${node.name}/${meshIndex}/${kind}`, () => {
      const m = DATA.meshes[meshIndex][kind];
      const usage = GPUBufferUsage.STORAGE;
      const vertices = upload(`${node.name} scanline vertices`, m.vertices, usage);
      const indices = upload(`${node.name} scanline indices`, m.indices, usage);
      const vertexCount = vertices.size / (4 * S.stride[kind]);
      const shaded = device.createBuffer({ label: `${node.name} scanline shaded vertices`, size: Math.max(64, S.shaded_bytes * vertexCount), usage });
      const raster = device.createBuffer({ label: `${node.name} u_raster`, size: S.blocks.Raster.size, usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST });
      const group = device.createBindGroup({
        label: `${node.name} scanline mesh group`,
        layout: meshLayout,
        entries: [raster, vertices, indices, shaded].map((buffer, binding) => ({ binding, resource: { buffer } })),
      });
      return { raster, group, vertexCount, triangles: m.count / 3, written: "" };
    });
    const counts = new Uint32Array(S.blocks.Raster.size / 4);
    counts.set([key, entry.triangles, CULL[node.cull === "none" ? "none" : `${node.cull}/${node.front}`], 0], S.blocks.Raster.fields.counts.offset / 4);
    const text = counts.join(",");
    if (entry.written !== text) {
      device.queue.writeBuffer(entry.raster, 0, counts);
      entry.written = text;
    }
    return entry;
  }

  function nodeGroup(node) {
    return cached(`node/${node.name}/${DATA.nodes.indexOf(node)}`, () =>
      device.createBindGroup({
        label: `${node.name} scanline node group`,
        layout: nodeLayout,
        entries: [
          { binding: 0, resource: { buffer: node.modelBuffer } },
          { binding: 1, resource: { buffer: node.materialBuffer } },
        ],
      }),
    );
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
    let key = 0;
    const items = draws.map(({ node, model, meshIndex, kind }) => {
      const constants = { ...DATA.frame_constants, ...node.constants, ...S.constants[model] };
      const mesh = nodeMesh(node, meshIndex, kind, key);
      key += mesh.triangles;
      const raster = compute("cs_raster", { ...constants, INCREMENTAL: mode === "incremental" ? 1 : 0, OUTPUTS: 0 });
      return { vertex: compute("cs_vertex", constants), raster, mesh, group: nodeGroup(node) };
    });
    const { depth, owner, groups } = frameBuffers(viewport);
    encoder.clearBuffer(depth);
    encoder.clearBuffer(owner);
    const cp = encoder.beginComputePass({ label: "scanline passes" });
    cp.setBindGroup(0, frameGroup);
    cp.setBindGroup(3, groups[0]);
    for (const item of items) {
      cp.setPipeline(item.vertex);
      cp.setBindGroup(1, item.group);
      cp.setBindGroup(2, item.mesh.group);
      dispatch(cp, item.mesh.vertexCount);
    }
    for (const group of groups) {
      cp.setBindGroup(3, group); // depth, owner, colour: every node's triangles in each
      for (const item of items) {
        cp.setPipeline(item.raster);
        cp.setBindGroup(1, item.group);
        cp.setBindGroup(2, item.mesh.group);
        dispatch(cp, item.mesh.triangles);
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
