// The script of a `shade web` page. It sets up WebGPU, buffers, uniforms and input, and nothing else:
// the shading is the WGSL of shade's shader variants embedded below, the mesh buffers and the Model and
// Material blocks were packed by shade's Python code, and the Camera and Lights blocks are filled at the
// byte offsets that renderer/shading/uniforms.py declares (carried in DATA.layouts).
//
// Query parameters: ?model=flat|gouraud|phong|compare (or scene), ?ui=0 (only the canvas, at the scene's
// size, top-left, no margins), ?rasterizer=scanline (the course's scanline algorithm in WebGPU compute,
// page/scanline.js; default: the scene's, else the browser's rasterizer) and ?scanline_mode=direct,
// ?instancing=0 (every node drawn alone, as Renderer(instancing=False); default: nodes that share a mesh
// and a pipeline drawn instanced and culled on the GPU, page/instancing.js). <body data-ready> is set
// once the first frame is on screen; <body data-error> says why nothing can be drawn.
"use strict";
(() => {
  const DATA = JSON.parse(document.getElementById("shade-data").textContent);
  const params = new URLSearchParams(location.search);
  const body = document.body;
  const canvas = document.getElementById("canvas");
  const message = document.getElementById("message");
  const MODELS = Object.keys(DATA.variant_of); // the shading models, in the Python enum's order

  const bare = params.get("ui") === "0";
  if (bare) body.classList.add("bare");
  const [width, height] = DATA.size;
  canvas.width = width;
  canvas.height = height;
  // One canvas pixel per device pixel with ?ui=0 (screenshots compare pixel for pixel); otherwise the
  // scene's size in CSS pixels.
  const ratio = bare ? window.devicePixelRatio || 1 : 1;
  canvas.style.width = `${width / ratio}px`;
  canvas.style.height = `${height / ratio}px`;

  function fail(kind, text) {
    message.textContent = text;
    message.hidden = false;
    canvas.hidden = true;
    document.getElementById("controls").hidden = true; // nothing to control
    body.dataset.error = kind;
    console.error(`shade: ${text}`);
  }

  // --- float64 matrix arithmetic (row-major arrays of 16), as renderer/scene/transforms.py ----------

  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
  const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => Math.hypot(a[0], a[1], a[2]);
  const radians = (d) => (d * Math.PI) / 180;

  function matmul(a, b) {
    const m = new Array(16).fill(0);
    for (let r = 0; r < 4; r++)
      for (let c = 0; c < 4; c++) {
        let s = 0;
        for (let k = 0; k < 4; k++) s += a[r * 4 + k] * b[k * 4 + c];
        m[r * 4 + c] = s;
      }
    return m;
  }

  function lookAt(eye, target, up) {
    let forward = sub(target, eye);
    forward = mul(forward, 1 / norm(forward));
    let right = cross(forward, up);
    right = mul(right, 1 / norm(right));
    const trueUp = cross(right, forward);
    const rows = [right, trueUp, mul(forward, -1)];
    const m = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1];
    rows.forEach((row, r) => {
      m[r * 4] = row[0];
      m[r * 4 + 1] = row[1];
      m[r * 4 + 2] = row[2];
      m[r * 4 + 3] = -dot(row, eye);
    });
    return m;
  }

  function perspectiveReversedZ(fovY, aspect, near, far) {
    const f = 1 / Math.tan(radians(fovY) / 2);
    const m = new Array(16).fill(0);
    m[0] = f / aspect;
    m[5] = f;
    m[10] = near / (far - near);
    m[11] = (near * far) / (far - near);
    m[14] = -1;
    return m;
  }

  function orthographicReversedZ(h, aspect, near, far) {
    const m = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
    m[0] = 2 / (h * aspect);
    m[5] = 2 / h;
    m[10] = 1 / (far - near);
    m[11] = far / (far - near);
    return m;
  }

  // OpenCV intrinsics (pixels of an image `intrinsics_size`, scaled to the viewport's `size`).
  function intrinsicsReversedZ(cam, size) {
    const [w, h] = size;
    const [w0, h0] = cam.intrinsics_size || size;
    const sx = w / w0;
    const sy = h / h0;
    const [fx, fy, cx, cy] = [cam.fx * sx, cam.fy * sy, (cam.cx + 0.5) * sx - 0.5, (cam.cy + 0.5) * sy - 0.5];
    const m = perspectiveReversedZ(40, 1, cam.near, cam.far); // depth rows only
    m[0] = (2 * fx) / w;
    m[2] = 1 - (2 * (cx + 0.5)) / w;
    m[5] = (2 * fy) / h;
    m[6] = -(1 - (2 * (cy + 0.5)) / h);
    return m;
  }

  // Camera.clip_from_view for a viewport of `size` pixels.
  function clipFromView(cam, size) {
    const aspect = size[0] / size[1];
    if (cam.fx !== null && cam.fx !== undefined) return intrinsicsReversedZ(cam, size);
    if (cam.projection === "orthographic") return orthographicReversedZ(cam.ortho_height, aspect, cam.near, cam.far);
    return perspectiveReversedZ(cam.fov_y, aspect, cam.near, cam.far);
  }

  const translate = (t) => [1, 0, 0, t[0], 0, 1, 0, t[1], 0, 0, 1, t[2], 0, 0, 0, 1];

  // Camera.clip_from_rel: the projection of eye-relative world space.
  function clipFromRel(cam, size) {
    const viewFromRel = matmul(lookAt(cam.eye, cam.target, cam.up), translate(cam.eye));
    return matmul(clipFromView(cam, size), viewFromRel);
  }

  // --- the orbit camera, as renderer/scene/orbit.py ------------------------------------------------

  function rotate(v, axis, degrees) {
    const a = radians(degrees);
    const c = Math.cos(a);
    const s = Math.sin(a);
    return add(add(mul(v, c), mul(cross(axis, v), s)), mul(axis, dot(axis, v) * (1 - c)));
  }

  function orbit(cam, yaw, pitch) {
    const up = mul(cam.up, 1 / norm(cam.up));
    let d = rotate(sub(cam.eye, cam.target), up, yaw);
    const r = norm(d);
    const elevation = (Math.asin(Math.max(-1, Math.min(1, dot(d, up) / r))) * 180) / Math.PI;
    pitch = Math.max(-89 - elevation, Math.min(89 - elevation, pitch));
    const right = cross(d, up);
    if (norm(right) > 1e-12) d = rotate(d, mul(right, 1 / norm(right)), pitch);
    return { ...cam, eye: add(cam.target, d) };
  }

  function zoom(cam, factor) {
    factor = Math.max(1e-3, factor);
    // An orthographic view zooms by its height (moving a parallel camera changes nothing on screen).
    return {
      ...cam,
      eye: add(cam.target, mul(sub(cam.eye, cam.target), factor)),
      near: cam.near * factor,
      far: cam.far * factor,
      ortho_height: cam.ortho_height * factor,
    };
  }

  function pan(cam, dx, dy) {
    const view = lookAt(cam.eye, cam.target, cam.up);
    const right = view.slice(0, 3);
    const up = view.slice(4, 7);
    const height = 2 * norm(sub(cam.eye, cam.target)) * Math.tan(radians(cam.fov_y) / 2);
    const shift = mul(add(mul(right, -dx), mul(up, dy)), height);
    return { ...cam, eye: add(cam.eye, shift), target: add(cam.target, shift) };
  }

  // --- uniform blocks at the offsets of renderer/shading/uniforms.py ------------------------------

  const L = DATA.layouts;

  function putMat(f32, byteOffset, m) {
    // WGSL mat4x4f is column-major: element (r, c) at column c, row r.
    for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) f32[byteOffset / 4 + c * 4 + r] = m[r * 4 + c];
  }

  function putVec(f32, byteOffset, v) {
    v.forEach((x, i) => (f32[byteOffset / 4 + i] = x));
  }

  // float64 → float32 high + low parts, as uniforms.split.
  const split = (v) => {
    const high = v.map(Math.fround);
    return [high, v.map((x, i) => Math.fround(x - high[i]))];
  };

  // `size`: the viewport in pixels (intrinsics need it; the others its aspect).
  function cameraBlock(cam, size) {
    const f = L.Camera.fields;
    const out = new Float32Array(L.Camera.size / 4);
    putMat(out, f.clip_from_rel.offset, clipFromRel(cam, size));
    putVec(out, f.eye.offset, [0, 0, 0, 1]); // camera-relative: the eye is the shader's origin
    const [high, low] = split(cam.eye);
    putVec(out, f.eye_high.offset, [...high, 0]);
    putVec(out, f.eye_low.offset, [...low, 0]);
    const view = lookAt(cam.eye, cam.target, cam.up);
    putVec(out, f.forward.offset, [-view[8], -view[9], -view[10], 0]); // view −Z in world space
    return out;
  }

  // A camera-space vector (x right, y up, +z back) in world space: Rᵀ·v, R the view's rotation.
  function fromCamera(cam, v) {
    const m = lookAt(cam.eye, cam.target, cam.up);
    return [0, 1, 2].map((k) => m[k] * v[0] + m[4 + k] * v[1] + m[8 + k] * v[2]);
  }

  // Camera-space lights are placed for `cam` here, as renderer/scene/lights.py in_world does natively.
  function lightsBlock(lights, cam) {
    const f = L.Lights.fields;
    const slot = f.lights.struct.fields;
    const out = new Float32Array(L.Lights.size / 4);
    putVec(out, f.ambient.offset, [...DATA.ambient, lights.length]);
    lights.forEach((light, i) => {
      const base = f.lights.offset + i * f.lights.stride;
      const onCamera = light.space === "camera";
      if (light.type === "point") {
        // Eye-relative: a camera-space position is already relative to the eye, only turned.
        const rel = onCamera ? fromCamera(cam, light.position) : sub(light.position, cam.eye);
        putVec(out, base + slot.position_or_direction.offset, [...rel, 1]);
        putVec(out, base + slot.attenuation.offset, [...light.attenuation, 0]);
      } else {
        const direction = onCamera ? fromCamera(cam, light.direction) : light.direction;
        putVec(out, base + slot.position_or_direction.offset, [...direction, 0]);
      }
      putVec(out, base + slot.color.offset, [...light.color, 0]);
    });
    return out;
  }

  const bytes = (b64) => Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));

  // --- side by side: each panel's camera, as renderer/scene/camera.py widened and fitted ------------

  function widened(cam, fromAspect, toAspect) {
    const k = fromAspect / toAspect;
    if (k <= 1 || cam.fx !== null) return cam;
    if (cam.projection === "orthographic") return { ...cam, ortho_height: cam.ortho_height * k };
    return { ...cam, eye: add(cam.target, mul(sub(cam.eye, cam.target), k)), far: cam.far * k };
  }

  // The factor the eye's distance (an orthographic height) may be scaled by with the sphere (radius 0:
  // a point) inside `margin` of a view of `aspect` (camera.py _extent_k).
  function extentK(cam, centre, radius, aspect, margin) {
    const v = lookAt(cam.eye, cam.target, cam.up);
    const d = sub(centre, cam.eye);
    const [x, y, z] = [0, 1, 2].map((r) => v[r * 4] * d[0] + v[r * 4 + 1] * d[1] + v[r * 4 + 2] * d[2]);
    if (cam.projection === "orthographic") {
      const h = (cam.ortho_height / 2) * margin;
      return Math.max((Math.abs(x) + radius) / (h * aspect), (Math.abs(y) + radius) / h);
    }
    const t = Math.tan(radians(cam.fov_y) / 2);
    const [tx, ty] = [t * aspect * margin, t * margin];
    const needed = Math.max((Math.abs(x) + radius * Math.sqrt(1 + tx * tx)) / tx, (Math.abs(y) + radius * Math.sqrt(1 + ty * ty)) / ty);
    return 1 + (needed + z) / norm(sub(cam.eye, cam.target));
  }

  // A node's k for the tighter of its two bounds: its sphere, its box's eight corners (_volume_k).
  const volumeK = (cam, [c, r, corners], aspect, margin) =>
    Math.min(extentK(cam, c, r, aspect, margin), Math.max(...corners.map((p) => extentK(cam, p, 0, aspect, margin))));

  function fitted(cam, volumes, fromAspect, toAspect, margin = 0.92) {
    const wide = widened(cam, fromAspect, toAspect);
    const whole = volumes.filter((v) => volumeK(cam, v, fromAspect, 1) <= 1);
    if (cam.fx !== null || whole.length === 0) return wide;
    const k = Math.max(...whole.map((v) => volumeK(cam, v, toAspect, margin)));
    if (cam.projection === "orthographic") return { ...cam, ortho_height: cam.ortho_height * Math.min(Math.max(k, 0.25), wide.ortho_height / cam.ortho_height) };
    const kk = Math.min(Math.max(k, 0.25), norm(sub(wide.eye, cam.target)) / norm(sub(cam.eye, cam.target)));
    const moved = { ...cam, eye: add(cam.target, mul(sub(cam.eye, cam.target), kk)), far: cam.far * Math.max(kk, 1) };
    const v = lookAt(moved.eye, moved.target, moved.up);
    const forward = [-v[8], -v[9], -v[10]];
    const nearest = Math.min(...whole.map(([c, r]) => dot(sub(c, moved.eye), forward) - r));
    return { ...moved, near: Math.min(cam.near, Math.max(nearest * 0.5, cam.near * 1e-3)) };
  }

  // Byte offsets in the Model block (renderer/shading/uniforms.py MODEL; the page data carries only the
  // blocks the script fills, and tests/test_web.py checks these against the Python layout).
  const MODEL_OFFSETS = { linear_from_model: 0, translation_high: 128, translation_low: 144 };

  // Each node's two bounds in world space (Scene.bounding_volumes): its own mesh's bounding sphere (box
  // centre, farthest vertex) and box corners, through the node's Model block (linear part, translation).
  function boundingVolumes() {
    const step = DATA.steps.indexOf(0);
    return DATA.nodes.map((node) => {
      const v = new Float32Array(bytes(DATA.meshes[node.meshes[step]].smooth.vertices).buffer);
      const lo = [Infinity, Infinity, Infinity];
      const hi = [-Infinity, -Infinity, -Infinity];
      for (let i = 0; i < v.length; i += 6)
        for (let k = 0; k < 3; k++) {
          lo[k] = Math.min(lo[k], v[i + k]);
          hi[k] = Math.max(hi[k], v[i + k]);
        }
      const c = mul(add(lo, hi), 0.5);
      let r = 0;
      for (let i = 0; i < v.length; i += 6) r = Math.max(r, norm(sub([v[i], v[i + 1], v[i + 2]], c)));
      const m = new Float32Array(bytes(node.model_block).buffer);
      const at = (field, k) => m[MODEL_OFFSETS[field] / 4 + k];
      // column-major: element (row, col) of linear_from_model at col * 4 + row
      const a = [0, 1, 2].map((row) => [0, 1, 2].map((col) => at("linear_from_model", col * 4 + row)));
      const world = (p) => [0, 1, 2].map((row) => dot(a[row], p) + at("translation_high", row) + at("translation_low", row));
      const corners = [...Array(8).keys()].map((i) => world([0, 1, 2].map((k) => ((i >> k) & 1 ? hi : lo)[k])));
      return [world(c), r * spectralNorm(a), corners];
    });
  }

  // The largest singular value of a 3×3 (the largest stretch), by power iteration on AᵀA.
  function spectralNorm(a) {
    const ata = [0, 1, 2].map((i) => [0, 1, 2].map((j) => a[0][i] * a[0][j] + a[1][i] * a[1][j] + a[2][i] * a[2][j]));
    let x = [1, 0.7, 0.3];
    let s = 0;
    for (let it = 0; it < 60; it++) {
      const y = ata.map((row) => dot(row, x));
      s = norm(y);
      if (s === 0) return 0;
      x = mul(y, 1 / s);
    }
    return Math.sqrt(s);
  }

  // --- state -------------------------------------------------------------------------------------

  const initialModel = params.get("model") || DATA.model || "scene";
  const state = {
    model: [...MODELS, "compare", "scene"].includes(initialModel) ? initialModel : "scene",
    camera: structuredClone(DATA.camera),
    lights: structuredClone(DATA.lights),
    animate: false,
    lightAngle: 0,
    shininess: null, // null: each node's own
    step: DATA.steps.indexOf(0),
    rasterizer: params.get("rasterizer") || DATA.rasterizer,
    scanlineMode: params.get("scanline_mode") || DATA.scanline_mode,
    instancing: Boolean(DATA.instancing) && params.get("instancing") !== "0",
  };

  // --- WebGPU ------------------------------------------------------------------------------------

  async function start() {
    if (!navigator.gpu) {
      fail("no-webgpu", NO_WEBGPU);
      return;
    }
    const adapter = await navigator.gpu.requestAdapter();
    if (!adapter) {
      fail("no-webgpu", NO_WEBGPU);
      return;
    }
    const device = await adapter.requestDevice({ label: "shade web device" });
    device.lost.then((info) => {
      if (info.reason !== "destroyed") fail("device-lost", `The WebGPU device was lost: ${info.message}`);
    });
    device.addEventListener("uncapturederror", (e) => fail("gpu-error", `WebGPU error: ${e.error.message}`));

    const context = canvas.getContext("webgpu");
    const format = navigator.gpu.getPreferredCanvasFormat();
    // The canvas holds plain 8-bit values; drawing through an -srgb view encodes linear colour to
    // sRGB in hardware, as the native window and the PNGs of shade render do.
    const viewFormat = `${format}-srgb`;
    context.configure({ device, format, viewFormats: [viewFormat], alphaMode: "opaque" });

    const visibility = GPUShaderStage.VERTEX | GPUShaderStage.FRAGMENT;
    const entries = [0, 1].map((binding) => ({ binding, visibility, buffer: { type: "uniform" } }));
    const frameLayout = device.createBindGroupLayout({ label: "frame: camera+lights", entries });
    const nodeLayout = device.createBindGroupLayout({ label: "node: model+material", entries });
    const pipelineLayout = device.createPipelineLayout({ label: "shade pipeline layout", bindGroupLayouts: [frameLayout, nodeLayout] });
    // Textured pipelines read the base colour and its sampler in group 2 (renderer/gpu/pipelines.py).
    const textureLayout = device.createBindGroupLayout({
      label: "texture: base colour+sampler",
      entries: [
        { binding: 0, visibility: GPUShaderStage.FRAGMENT, texture: { sampleType: "float", viewDimension: "2d" } },
        { binding: 1, visibility: GPUShaderStage.FRAGMENT, sampler: { type: "filtering" } },
      ],
    });
    const texturedLayout = device.createPipelineLayout({ label: "shade textured pipeline layout", bindGroupLayouts: [frameLayout, nodeLayout, textureLayout] });

    // sRGB RGBA8 textures with the mip chain shade built on the CPU (WebGPU makes no mipmaps), sampled
    // trilinearly with the texture's wrap modes, as renderer/gpu/textures.py.
    const textureGroups = DATA.textures.map((t) => {
      const [w, h] = t.size;
      const texture = device.createTexture({
        label: `texture ${t.name} ${w}x${h}`,
        size: [w, h],
        format: "rgba8unorm-srgb",
        usage: GPUTextureUsage.TEXTURE_BINDING | GPUTextureUsage.COPY_DST,
        mipLevelCount: t.mips.length,
      });
      t.mips.forEach((level, i) => {
        const lw = Math.max(1, w >> i);
        const lh = Math.max(1, h >> i);
        device.queue.writeTexture({ texture, mipLevel: i }, bytes(level), { bytesPerRow: lw * 4, rowsPerImage: lh }, [lw, lh]);
      });
      const sampler = device.createSampler({
        label: `sampler ${t.name} ${t.wrap[0]}/${t.wrap[1]} trilinear`,
        addressModeU: t.wrap[0],
        addressModeV: t.wrap[1],
        magFilter: "linear",
        minFilter: "linear",
        mipmapFilter: "linear",
      });
      return device.createBindGroup({
        label: `texture ${t.name} bind group`,
        layout: textureLayout,
        entries: [
          { binding: 0, resource: texture.createView({ label: `texture ${t.name} view` }) },
          { binding: 1, resource: sampler },
        ],
      });
    });

    const uniform = GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST;
    const cameraBuffer = device.createBuffer({ label: "u_camera", size: L.Camera.size, usage: uniform });
    const lightsBuffer = device.createBuffer({ label: "u_lights", size: L.Lights.size, usage: uniform });
    const frameGroup = device.createBindGroup({
      label: "frame bind group",
      layout: frameLayout,
      entries: [
        { binding: 0, resource: { buffer: cameraBuffer } },
        { binding: 1, resource: { buffer: lightsBuffer } },
      ],
    });

    // Instanced draws (page/instancing.js): their own group 1, the instanced variants' modules.
    const instancing = state.instancing && state.rasterizer !== "scanline" ? window.shadeInstancing(device, DATA, { cameraBuffer, bytes }) : null;
    const variants = instancing ? { ...DATA.variants, ...DATA.instancing.variants } : DATA.variants;
    const instancedLayouts = instancing && {
      plain: device.createPipelineLayout({ label: "shade instanced pipeline layout", bindGroupLayouts: [frameLayout, instancing.layout] }),
      textured: device.createPipelineLayout({ label: "shade instanced textured pipeline layout", bindGroupLayouts: [frameLayout, instancing.layout, textureLayout] }),
    };
    if (instancing) {
      const errors = await instancing.errors();
      if (errors.length) {
        fail("wgsl", `cull.wgsl does not compile here: ${errors.join("; ")}`);
        return;
      }
    }

    // One module per shader variant (renderer/shading/variants.py), all compiled before the first frame.
    const modules = {};
    for (const [name, variant] of Object.entries(variants)) {
      modules[name] = device.createShaderModule({ label: `${name}.wgsl`, code: variant.wgsl });
      const info = await modules[name].getCompilationInfo();
      const errors = info.messages.filter((m) => m.type === "error");
      if (errors.length) {
        fail("wgsl", `${name}.wgsl does not compile here: ${errors.map((m) => `${m.lineNum}:${m.linePos} ${m.message}`).join("; ")}`);
        return;
      }
    }

    function upload(label, b64, usage) {
      const data = bytes(b64);
      const buffer = device.createBuffer({ label, size: Math.max(4, Math.ceil(data.byteLength / 4) * 4), usage: usage | GPUBufferUsage.COPY_DST });
      device.queue.writeBuffer(buffer, 0, data);
      return buffer;
    }

    // Meshes are uploaded when first drawn (a tessellation step nobody looks at costs nothing).
    const gpuMeshes = new Map();
    function gpuMesh(index, kind) {
      const key = `${index}/${kind}`;
      if (!gpuMeshes.has(key)) {
        const m = DATA.meshes[index][kind];
        gpuMeshes.set(key, {
          vertices: upload(`mesh ${index} ${kind} vertices`, m.vertices, GPUBufferUsage.VERTEX),
          indices: upload(`mesh ${index} ${kind} indices`, m.indices, GPUBufferUsage.INDEX),
          count: m.count,
        });
      }
      return gpuMeshes.get(key);
    }

    const nodes = DATA.nodes.map((node) => ({ ...node, materialBytes: bytes(node.material_block), uniforms: null }));
    // A node's own Model and Material buffers and bind group, made when it is first drawn alone (a
    // member of an instanced group reads its Instance block instead).
    function nodeGroup(node) {
      if (!node.uniforms) {
        const modelBuffer = upload(`${node.name} u_model`, node.model_block, GPUBufferUsage.UNIFORM);
        const materialBuffer = device.createBuffer({ label: `${node.name} u_material`, size: node.materialBytes.byteLength, usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST });
        device.queue.writeBuffer(materialBuffer, 0, node.currentMaterial || node.materialBytes);
        const group = device.createBindGroup({
          label: `${node.name} bind group`,
          layout: nodeLayout,
          entries: [
            { binding: 0, resource: { buffer: modelBuffer } },
            { binding: 1, resource: { buffer: materialBuffer } },
          ],
        });
        node.uniforms = { modelBuffer, materialBuffer, group };
      }
      return node.uniforms.group;
    }
    const volumes = boundingVolumes();

    // The variant a node's draw uses under a model: the models' rules are in the table, not here.
    const variantOf = (node, model) => DATA.variant_of[model][node.interpolation][node.texture !== null ? "textured" : "plain"];

    const pipelines = new Map();
    // `instanced`: the variant's instanced twin, for a group whose first node is `node`.
    function pipeline(node, model, targetFormat, instanced = false) {
      const plain = variantOf(node, model);
      const name = instanced ? DATA.instancing.instanced_of[plain] : plain;
      const variant = variants[name];
      const fixed = variant.constants[targetFormat === "rgba32float" ? "float" : "display"];
      const constants = { ...DATA.frame_constants, ...node.constants, ...fixed };
      const textured = node.texture !== null;
      const key = JSON.stringify([name, node.cull, node.front, constants, targetFormat]);
      if (!pipelines.has(key)) {
        const [vs, fs] = variant.entry_points;
        const module = modules[name];
        const layout = DATA.vertex_layouts[variant.layout];
        pipelines.set(
          key,
          device.createRenderPipeline({
            label: `${name}/${targetFormat}/cull-${node.cull}`,
            layout: instanced ? instancedLayouts[textured ? "textured" : "plain"] : textured ? texturedLayout : pipelineLayout,
            // The same override values go to both stages, as the native renderer does.
            vertex: {
              module,
              entryPoint: vs,
              constants,
              buffers: [{ arrayStride: layout.array_stride, stepMode: layout.step_mode, attributes: layout.attributes.map((a) => ({ shaderLocation: a.shader_location, offset: a.offset, format: a.format })) }],
            },
            primitive: { topology: "triangle-list", cullMode: node.cull, frontFace: node.front },
            depthStencil: { format: "depth32float", depthWriteEnabled: true, depthCompare: "greater" },
            fragment: { module, entryPoint: fs, constants, targets: [{ format: targetFormat }] },
          }),
        );
      }
      return pipelines.get(key);
    }

    // The scanline rasterizer (compute), made when first asked for.
    let scanline = null;
    if (state.rasterizer === "scanline") {
      if (nodes.some((node) => node.texture !== null)) {
        fail("scanline", "The scanline rasterizer draws untextured meshes only (a node here has a texture or vertex colours): open the page with ?rasterizer=hardware.");
        return;
      }
      const materialOf = (node) => node.currentMaterial || node.materialBytes;
      scanline = window.shadeScanline(device, DATA, { cameraBuffer, lightsBuffer, bytes, materialOf });
      const errors = await scanline.errors();
      if (errors.length) {
        fail("wgsl", `scanline.wgsl does not compile here: ${errors.join("; ")}`);
        return;
      }
    }

    const depth = device.createTexture({ label: `page depth ${width}x${height}`, size: [width, height], format: "depth32float", usage: GPUTextureUsage.RENDER_ATTACHMENT });
    const depthView = depth.createView();

    function writeMaterials() {
      const field = L.Material.fields.specular.offset + 12; // specular.w: the shininess n
      for (const node of nodes) {
        const block = new Uint8Array(node.materialBytes);
        if (state.shininess !== null) new DataView(block.buffer).setFloat32(field, state.shininess, true);
        if (node.uniforms) device.queue.writeBuffer(node.uniforms.materialBuffer, 0, block);
        node.currentMaterial = block; // the scanline path's Instance blocks and nodeGroup read it
      }
    }

    // Draws into the canvas, or into another target of the canvas's size (readFloat).
    function draw(target) {
      const view = target ? target.view : context.getCurrentTexture().createView({ format: viewFormat, label: "canvas view" });
      const targetFormat = target ? target.format : viewFormat;
      const [r, g, b] = DATA.background;
      const panels = state.model === "compare" ? MODELS.map((m, i) => [m, i]) : [[state.model === "scene" ? null : state.model, 0]];
      const third = Math.floor(width / 3);
      device.queue.writeBuffer(lightsBuffer, 0, lightsBlock(state.lights, state.camera));
      panels.forEach(([model, i]) => {
        const [vx, vw] = state.model === "compare" ? [i * third, third] : [0, width];
        // One pass per panel, each with its own aspect: the camera block is written before each submit.
        const cam = state.model === "compare" ? fitted(state.camera, volumes, width / height, vw / height) : state.camera;
        device.queue.writeBuffer(cameraBuffer, 0, cameraBlock(cam, [vw, height]));
        const encoder = device.createCommandEncoder({ label: "frame encoder" });
        if (scanline) {
          const draws = nodes.map((node) => {
            const nodeModel = model || node.model;
            return { node, model: nodeModel, meshIndex: node.meshes[state.step], kind: DATA.scanline.layout[nodeModel] };
          });
          const viewport = [vx, 0, vw, height];
          scanline.encode(encoder, { view, depthView, format: targetFormat, viewport, first: i === 0, background: DATA.background, draws, mode: state.scanlineMode });
          device.queue.submit([encoder.finish()]);
          return;
        }
        // The native draw order (each batch at its first node); the instanced groups culled on the GPU first.
        const list = instancing ? instancing.drawList(model || "scene") : nodes.map((node, index) => ({ node: index }));
        const layoutOf = (node) => DATA.variants[variantOf(node, model || node.model)].layout;
        if (instancing) {
          const indexCount = (group) => DATA.meshes[nodes[group.members[0]].meshes[state.step]][layoutOf(nodes[group.members[0]])].count;
          instancing.cull(encoder, list, clipFromRel(cam, [vw, height]), state.step, state.shininess, indexCount);
        }
        const pass = encoder.beginRenderPass({
          label: "frame pass",
          // Alpha 0 where nothing is drawn, as the native target: alpha = coverage (the canvas is opaque).
          colorAttachments: [{ view, clearValue: { r, g, b, a: 0 }, loadOp: i === 0 ? "clear" : "load", storeOp: "store" }],
          depthStencilAttachment: { view: depthView, depthClearValue: 0, depthLoadOp: i === 0 ? "clear" : "load", depthStoreOp: "store" },
        });
        pass.setViewport(vx, 0, vw, height, 0, 1);
        pass.setScissorRect(vx, 0, vw, height);
        pass.setBindGroup(0, frameGroup);
        for (const item of list) {
          const group = item.group;
          const node = nodes[group ? group.members[0] : item.node];
          const nodeModel = model || node.model;
          const mesh = gpuMesh(node.meshes[state.step], layoutOf(node));
          pass.setPipeline(pipeline(node, nodeModel, targetFormat, Boolean(group)));
          pass.setBindGroup(1, group ? group.gpu.bindGroup : nodeGroup(node));
          if (node.texture !== null) pass.setBindGroup(2, textureGroups[node.texture]);
          pass.setVertexBuffer(0, mesh.vertices);
          pass.setIndexBuffer(mesh.indices, "uint32");
          if (group) pass.drawIndexedIndirect(group.gpu.args, 0);
          else pass.drawIndexed(mesh.count);
        }
        pass.end();
        device.queue.submit([encoder.finish()]);
      });
    }

    // --- controls and input --------------------------------------------------------------------

    let dirty = true;
    let last = performance.now();
    const redraw = () => (dirty = true);

    const radios = [...document.querySelectorAll("input[name=model]")];
    const shininess = document.getElementById("shininess");
    const shininessValue = document.getElementById("shininess-value");
    const tessellation = document.getElementById("tessellation");
    const tessellationValue = document.getElementById("tessellation-value");
    const animate = document.getElementById("animate");
    const statusLine = document.getElementById("status");
    const captions = document.getElementById("captions");

    // Side by side: a label per panel and a divider between panels, over the canvas (as the demo's).
    const panelBox = document.getElementById("panels");
    function showPanels() {
      const compare = state.model === "compare";
      panelBox.hidden = !compare;
      const third = Math.floor(width / 3);
      [...panelBox.children].forEach((panel, i) => {
        panel.style.left = `${(i * third) / ratio}px`;
        panel.style.width = `${third / ratio}px`;
      });
    }

    function showState() {
      showPanels();
      radios.forEach((radio) => (radio.checked = radio.value === state.model));
      animate.checked = state.animate;
      tessellation.value = state.step;
      const triangles = nodes.reduce((n, node) => n + DATA.meshes[node.meshes[state.step]].triangles, 0);
      const step = DATA.steps[state.step];
      tessellationValue.textContent = `step ${step > 0 ? "+" : step < 0 ? "−" : "±"}${Math.abs(step)} · ${triangles.toLocaleString("en")} triangles`;
      shininessValue.textContent = state.shininess === null ? "the scene's" : state.shininess.toFixed(state.shininess < 10 ? 1 : 0);
      const shown = state.model === "compare" ? MODELS : state.model === "scene" ? [...new Set(nodes.map((n) => n.model))] : [state.model];
      captions.replaceChildren(
        ...shown.map((m) => {
          const p = document.createElement("p");
          p.textContent = DATA.captions[m];
          return p;
        }),
      );
      statusLine.textContent = `${width}×${height} · ${nodes.length} node${nodes.length === 1 ? "" : "s"} · WebGPU on ${adapterName}`;
      if (scanline) statusLine.textContent += ` · scanline rasterizer (compute, ${state.scanlineMode})`;
      else if (instancing) statusLine.textContent += ` · ${instancedLine()}`;
      if (DATA.notes.length) statusLine.textContent += ` · note: ${DATA.notes.join("; ")}`;
    }

    const adapterName = (adapter.info && [adapter.info.vendor, adapter.info.architecture, adapter.info.description].filter(Boolean).join(" ")) || "this browser";
    document.getElementById("tessellation-row").hidden = DATA.steps.length < 2;
    tessellation.min = 0;
    tessellation.max = DATA.steps.length - 1;
    const firstShininess = nodes.length ? nodes[0].shininess : 32;
    shininess.value = Math.log2(Math.max(1, firstShininess));
    animate.disabled = DATA.light_orbit === null;
    if (animate.disabled) animate.parentElement.title = "the scene has no point light to move";

    // What the status line says of the instanced draws of the model shown (side by side: the scene's).
    function instancedLine() {
      const list = instancing.drawList(MODELS.includes(state.model) ? state.model : "scene");
      const drawn = list.filter((item) => item.group);
      const members = drawn.reduce((n, item) => n + item.group.members.length, 0);
      let line = `${drawn.length} instanced draw${drawn.length === 1 ? "" : "s"} of ${members} nodes, culled on the GPU`;
      for (const f of instancing.fallbacks) line += ` · ${f.nodes} nodes drawn one by one: ${f.reason}`;
      return line;
    }

    function setModel(model) {
      state.model = model;
      showState();
      redraw();
    }

    function setStep(step) {
      state.step = Math.max(0, Math.min(DATA.steps.length - 1, step));
      showState();
      redraw();
    }

    function toggleAnimation() {
      if (DATA.light_orbit === null) return;
      state.animate = !state.animate;
      last = performance.now();
      showState();
      redraw();
    }

    radios.forEach((radio) => radio.addEventListener("change", () => setModel(radio.value)));
    animate.addEventListener("change", toggleAnimation);
    tessellation.addEventListener("input", () => setStep(Number(tessellation.value)));
    shininess.addEventListener("input", () => {
      state.shininess = 2 ** Number(shininess.value); // 1 … 1024, evenly in log n
      writeMaterials();
      showState();
      redraw();
    });

    function save() {
      draw(); // the canvas keeps a frame only until it is presented: draw and read in one task
      const link = document.createElement("a");
      link.download = `shade-${state.model}.png`;
      link.href = canvas.toDataURL("image/png");
      link.click();
    }

    document.addEventListener("keydown", (e) => {
      if (e.ctrlKey || e.metaKey || e.altKey) return; // the browser's own shortcuts
      const k = e.key.toLowerCase();
      if (e.key in { 1: 0, 2: 0, 3: 0 }) setModel(MODELS[Number(e.key) - 1]);
      else if (k === "c") setModel(state.model === "compare" ? "scene" : "compare");
      else if (k === "l") toggleAnimation();
      else if (e.key === "+" || e.key === "=") setStep(state.step + 1);
      else if (e.key === "-" || e.key === "_") setStep(state.step - 1);
      else if (k === "s") save();
      else if (k === "r") {
        state.camera = structuredClone(DATA.camera);
        redraw();
      } else return;
      e.preventDefault();
    });

    let drag = null;
    canvas.addEventListener("contextmenu", (e) => e.preventDefault());
    canvas.addEventListener("pointerdown", (e) => {
      drag = { kind: e.button === 2 || e.shiftKey ? "pan" : "orbit", x: e.clientX, y: e.clientY };
      canvas.setPointerCapture(e.pointerId);
    });
    canvas.addEventListener("pointerup", () => (drag = null));
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x;
      const dy = e.clientY - drag.y;
      drag.x = e.clientX;
      drag.y = e.clientY;
      const h = canvas.clientHeight || height;
      // The demo's rates: 0.4° per pixel of drag, pan in units of the view height.
      if (drag.kind === "orbit") state.camera = orbit(state.camera, -dx * 0.4, dy * 0.4);
      else state.camera = pan(state.camera, dx / h, dy / h);
      redraw();
    });
    canvas.addEventListener(
      "wheel",
      (e) => {
        e.preventDefault();
        const notches = Math.max(-5, Math.min(5, -e.deltaY / (e.deltaMode === 0 ? 100 : 3)));
        state.camera = zoom(state.camera, 0.9 ** notches);
        redraw();
      },
      { passive: false },
    );

    function animateLight(dt) {
      const o = DATA.light_orbit;
      state.lightAngle += dt * 60; // degrees per second, as the demo
      const a = radians(state.lightAngle);
      state.lights[o.light] = { ...state.lights[o.light], position: add(o.centre, mul([Math.cos(a), 0.8, Math.sin(a)], o.radius)) };
    }

    function frame(now) {
      if (state.animate) {
        animateLight((now - last) / 1000);
        dirty = true;
      }
      last = now;
      if (dirty) {
        dirty = false;
        draw();
      }
      requestAnimationFrame(frame);
    }

    // The current view drawn once more into an rgba32float texture and read back: the linear colour
    // before any 8-bit encoding, to measure against shade render's --float-out (base64 of H×W×4 float32).
    async function readFloat() {
      const texture = device.createTexture({ label: "float readback target", size: [width, height], format: "rgba32float", usage: GPUTextureUsage.RENDER_ATTACHMENT | GPUTextureUsage.COPY_SRC });
      const bytesPerRow = Math.ceil((width * 16) / 256) * 256;
      const buffer = device.createBuffer({ label: "float readback", size: bytesPerRow * height, usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ });
      draw({ view: texture.createView(), format: "rgba32float" });
      const encoder = device.createCommandEncoder({ label: "readback encoder" });
      encoder.copyTextureToBuffer({ texture }, { buffer, bytesPerRow }, [width, height]);
      device.queue.submit([encoder.finish()]);
      await buffer.mapAsync(GPUMapMode.READ);
      const rows = new Uint8Array(buffer.getMappedRange());
      const packed = new Uint8Array(width * 16 * height);
      for (let y = 0; y < height; y++) packed.set(rows.subarray(y * bytesPerRow, y * bytesPerRow + width * 16), y * width * 16);
      buffer.unmap();
      buffer.destroy();
      texture.destroy();
      let text = "";
      for (let i = 0; i < packed.length; i += 0x8000) text += String.fromCharCode(...packed.subarray(i, i + 0x8000));
      return btoa(text);
    }

    // For tests and for reproducing a view from the console.
    window.shade = { state, setModel, setStep, redraw, readFloat, cameraBlock, lightsBlock, clipFromRel, orbit, zoom, pan, fitted, boundingVolumes, MODEL_OFFSETS, data: DATA, instancing };

    showState();
    writeMaterials();
    draw();
    dirty = false;
    await device.queue.onSubmittedWorkDone();
    // Two animation frames later the first frame has been composited: on screen, not just submitted.
    requestAnimationFrame(() =>
      requestAnimationFrame(() => {
        if (!body.dataset.error) body.dataset.ready = "1";
        requestAnimationFrame(frame);
      }),
    );
  }

  const NO_WEBGPU =
    "This page draws with WebGPU, which this browser does not offer (or has switched off): open it in a " +
    "current Chrome or Edge, or Firefox or Safari with WebGPU on — or render the same scene natively with shade render.";

  start().catch((err) => fail("exception", `The page could not start WebGPU: ${err.message || err}`));
})();
