"""Runs the ꟻLIP compute passes of wgsl/flip.wgsl on a pair of images and reads back the error map, its
sum, maximum and histogram, the magma-coloured map and (HDR) the exposure map.

The metric's numbers — filter weights, radii, colour-difference scale, exposures, tone curve — come in a
``FlipPlan`` made by ``renderer.measure.flip``; this module only allocates, dispatches and reads. Every
stage runs on the GPU: one command buffer for the whole evaluation, or (``timed=True``, for ``shade bench
flip``) one submission per stage with a wait after each, so each stage's time can be told apart.
"""

import time
from dataclasses import dataclass, field

import numpy as np
import wgpu

from renderer.errors import ShadeError
from renderer.scene.memory import check_fits
from renderer.wgsl import load_wgsl

HISTOGRAM_BINS = 100
REDUCE_SPAN = 256 * 16  # error values one reduce_main workgroup sums (REDUCE_GROUP · REDUCE_PER_THREAD)
TILE = 8  # the 2-D passes' workgroup side
WEIGHT_SLOTS = 4096  # the uniform array of filter weights (64 KiB): spatial and feature taps together
MAX_FILTER_RADIUS = (WEIGHT_SLOTS // 2 - 3) // 2  # both filters fit: 2 · (2r + 3) ≤ WEIGHT_SLOTS
# Bytes per pixel on the device: the input, YCxCz and the two x-filtered images (2-layer rgba32float
# textures: 32 B each), error, exposure and magma maps, and the readback copies of those three.
DEVICE_BYTES_PER_PIXEL = 4 * 32 + 3 * 4 + 3 * 4

# The resources each entry point uses (its layout is derived from the shader: "auto").
BINDINGS = {
    "prepare_main": (0, 1, 3),
    "filter_x_main": (0, 2, 4, 5, 6),
    "filter_y_main": (0, 2, 7, 8, 9, 10),
    "reduce_main": (0, 9, 11, 12),
    "reduce_final_main": (11, 12),
    "magma_main": (0, 9, 13, 14),
    "luminance_high_main": (0, 1, 15, 16),
    "luminance_low_main": (0, 1, 15, 17),
}
# Which texture each texture binding views: (name, written by the pass).
TEXTURE_BINDINGS = {
    1: ("input", False),
    3: ("YCxCz", True),
    4: ("YCxCz", False),
    5: ("spatial x", True),
    6: ("feature x", True),
    7: ("spatial x", False),
    8: ("feature x", False),
}
KEY_BINS = 65536  # the luminance key's 16-bit halves
# Binding numbers of the buffers read back.
ERROR, EXPOSURE, STATS, MAGMA_OUT = 9, 10, 12, 13


@dataclass(frozen=True)
class FlipPlan:
    """One evaluation's parameters, as the reference computes them (renderer.measure.flip.plan)."""

    size: tuple[int, int]  # width, height
    spatial_weights: np.ndarray  # (2·r + 1, 4) float32: Y, Cx, Cz₁, Cz₂
    feature_weights: np.ndarray  # (2·r + 1, 4) float32: G, G', G'', 0
    cmax: float
    pccmax: float
    srgb_input: bool
    tone_mapper: int  # 0: none (LDR), 1: Reinhard, 2: rational curve (tone_num / tone_den)
    tone_num: tuple[float, float, float]
    tone_den: tuple[float, float, float]
    exposure_scales: tuple[float, ...]  # 2^exposure for each exposure; (1.0,) for LDR-FLIP
    magma: np.ndarray  # (256, 3) float32
    want_magma: bool = True

    @property
    def constants(self) -> dict:
        return {
            "SPATIAL_RADIUS": len(self.spatial_weights) // 2,
            "FEATURE_RADIUS": len(self.feature_weights) // 2,
            "FILTER_RADIUS": max(len(self.spatial_weights), len(self.feature_weights)) // 2,
            "CMAX": self.cmax,
            "PCCMAX": self.pccmax,
            "SRGB_INPUT": self.srgb_input,
            "TONE_MAPPER": self.tone_mapper,
        }


@dataclass
class FlipMaps:
    error: np.ndarray  # (H, W) float32, the per-pixel ꟻLIP values
    total: float  # the errors' sum (float32 tree sum on the GPU)
    maximum: float
    histogram: np.ndarray  # (100,) pixel counts over [0, 1]
    magma: np.ndarray | None = None  # (H, W, 4) uint8
    exposure: np.ndarray | None = None  # (H, W) float32, HDR: i / (n − 1) of the worst exposure
    stages: dict[str, float] = field(default_factory=dict)  # seconds per stage (timed runs)


_modules: dict = {}
_pipelines: dict = {}


def _pipeline(device, entry: str, constants: dict):
    key = (id(device), entry, tuple(sorted(constants.items())))
    if key not in _pipelines:
        if id(device) not in _modules:
            _modules[id(device)] = device.create_shader_module(label="flip", code=load_wgsl("flip"))
        _pipelines[key] = device.create_compute_pipeline(
            label=f"flip {entry}",
            layout="auto",
            compute={"module": _modules[id(device)], "entry_point": entry, "constants": constants},
        )
    return _pipelines[key]


def check_size(device, size: tuple[int, int]) -> None:
    """Refuse, before allocating, an image the device's textures and buffers or this machine's memory
    cannot hold."""
    w, h = size
    n = w * h
    side = device.limits["max-texture-dimension-2d"]
    if max(w, h) > side:
        raise ShadeError(
            f"{w}x{h} is too large for FLIP on this device: its images are at most {side} pixels a side"
        )
    limit = min(device.limits["max-storage-buffer-binding-size"], device.limits["max-buffer-size"])
    if n * 4 > limit:
        raise ShadeError(
            f"{w}x{h} is too large for FLIP on this device: its buffers hold at most {limit // 4:,} pixels"
        )
    check_fits(
        f"FLIP of a {w}x{h} pair",
        {"device buffers": n * DEVICE_BYTES_PER_PIXEL, "host copies": n * 48},
        "compare smaller images (or crops)",
    )


def _image_texture(device, label: str, size: tuple[int, int], layers: int, written: bool):
    usage = wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.COPY_DST
    if written:
        usage |= wgpu.TextureUsage.STORAGE_BINDING
    return device.create_texture(
        label=f"flip {label}", size=(size[0], size[1], layers), format="rgba32float", usage=usage
    )


def _upload(device, texture, layers: list[np.ndarray]) -> None:
    """(H, W, 3|4) float32 images into the layers of an rgba32float texture."""
    h, w = layers[0].shape[:2]
    for i, image in enumerate(layers):
        device.queue.write_texture(
            {"texture": texture, "origin": (0, 0, i)},
            _texels(image),
            {"bytes_per_row": w * 16, "rows_per_image": h},
            (w, h, 1),
        )


def _entries(resources: dict, views: dict, entry: str) -> list[dict]:
    out = []
    for b in BINDINGS[entry]:
        resource = views[b] if b in views else {"buffer": resources[b]}
        out.append({"binding": b, "resource": resource})
    return out


class _Run:
    """The textures, buffers and bind groups of one evaluation."""

    def __init__(self, device, plan: FlipPlan, reference: np.ndarray, test: np.ndarray):
        self.device, self.plan = device, plan
        w, h = plan.size
        n = w * h
        s, copy = wgpu.BufferUsage.STORAGE, wgpu.BufferUsage.COPY_SRC | wgpu.BufferUsage.COPY_DST
        self.groups_2d = ((w + TILE - 1) // TILE, (h + TILE - 1) // TILE)
        # The filter passes compute two pixels per invocation: along x, and along y.
        self.groups_x = ((w + 2 * TILE - 1) // (2 * TILE), (h + TILE - 1) // TILE)
        self.groups_y = ((w + TILE - 1) // TILE, (h + 2 * TILE - 1) // (2 * TILE))
        self.reduce_groups = (n + REDUCE_SPAN - 1) // REDUCE_SPAN

        def data(label, array, usage=s):
            return device.create_buffer_with_data(label=f"flip {label}", data=array, usage=usage)

        def empty(label, nbytes, usage=s):
            return device.create_buffer(label=f"flip {label}", size=max(4, nbytes), usage=usage)

        textures = {
            name: _image_texture(device, name, plan.size, 2, name != "input")
            for name in ("input", "YCxCz", "spatial x", "feature x")
        }
        _upload(device, textures["input"], [reference, test])
        self.textures = textures
        self.views = {
            b: textures[name].create_view(label=f"flip {name}", dimension="2d-array")
            for b, (name, _written) in TEXTURE_BINDINGS.items()
        }
        self.buffers = {
            2: data("weights", _weights(plan), wgpu.BufferUsage.UNIFORM),
            ERROR: empty("error", n * 4, s | copy),
            EXPOSURE: empty("exposure", n * 4, s | copy),
            11: empty("partial sums", self.reduce_groups * 4),
            STATS: empty("stats", (2 + HISTOGRAM_BINS) * 4, s | copy),
            MAGMA_OUT: empty("magma", n * 4, s | copy),
            14: data("magma table", _magma_table(plan.magma), wgpu.BufferUsage.UNIFORM),
        }
        # One small uniform buffer per exposure: the passes of exposure i bind the i-th.
        count = len(plan.exposure_scales)
        self.params = [
            data(f"params {i}", _params(plan, scale, i / max(1, count - 1)), wgpu.BufferUsage.UNIFORM)
            for i, scale in enumerate(plan.exposure_scales)
        ]

    def bind_group(self, pipeline, entry: str, params):
        return self.device.create_bind_group(
            label=f"flip {entry}",
            layout=pipeline.get_bind_group_layout(0),
            entries=_entries({**self.buffers, 0: params}, self.views, entry),
        )

    def dispatch(self, encoder, entry: str, groups, params=None) -> None:
        pipeline = _pipeline(self.device, entry, self.plan.constants)
        p = encoder.begin_compute_pass(label=f"flip {entry}")
        p.set_pipeline(pipeline)
        p.set_bind_group(0, self.bind_group(pipeline, entry, params or self.params[0]))
        p.dispatch_workgroups(*groups)
        p.end()

    def stage_list(self):
        """(stage name, encode function) in order; the per-exposure passes come once per exposure."""
        stages = [("clear", lambda e: [e.clear_buffer(self.buffers[b]) for b in (ERROR, EXPOSURE, STATS)])]
        for i, params in enumerate(self.params):
            suffix = f" {i}" if len(self.params) > 1 else ""
            stages.append(("colour" + suffix, self._pass("prepare_main", self.groups_2d, params)))
            stages.append(("filter x" + suffix, self._pass("filter_x_main", self.groups_x, params)))
            stages.append(("filter y + error" + suffix, self._pass("filter_y_main", self.groups_y, params)))
        stages.append(("mean, max, histogram", self._reduce))
        if self.plan.want_magma:
            stages.append(("magma", self._pass("magma_main", self.groups_2d)))
        return stages

    def _pass(self, entry, groups, params=None):
        return lambda e: self.dispatch(e, entry, groups, params)

    def _reduce(self, encoder) -> None:
        self.dispatch(encoder, "reduce_main", (self.reduce_groups, 1))
        self.dispatch(encoder, "reduce_final_main", (1, 1))


def _weights(plan: FlipPlan) -> np.ndarray:
    """The uniform array of wgsl/flip.wgsl's ``weights``: the spatial taps, then the feature taps, each
    centred in a block of 2·r + 3 slots for the larger radius r (zeros around)."""
    table = np.zeros((WEIGHT_SLOTS, 4), np.float32)
    spatial, feature = plan.spatial_weights, plan.feature_weights
    block = max(len(spatial), len(feature)) + 2
    for start, weights in ((0, spatial), (block, feature)):
        pad = (block - len(weights)) // 2
        table[start + pad : start + pad + len(weights)] = weights
    return table


def _texels(image: np.ndarray) -> np.ndarray:
    """(H, W, 3|4) float32 → contiguous (H·W, 4) float32 (the shader reads RGB, ignores the 4th)."""
    h, w, c = image.shape
    if c == 4 and image.dtype == np.float32 and image.flags.c_contiguous:
        return image.reshape(h * w, 4)
    out = np.zeros((h * w, 4), np.float32)
    out[:, :3] = image[..., :3].reshape(h * w, 3)
    return out


def _magma_table(magma: np.ndarray) -> np.ndarray:
    table = np.zeros((256, 4), np.float32)
    table[:, :3] = magma
    return table


def _params(plan: FlipPlan, scale: float, index: float) -> np.ndarray:
    w, h = plan.size
    head = np.array([w, h], np.uint32).tobytes() + np.array([scale, index], np.float32).tobytes()
    tone = np.array([*plan.tone_num, 0.0, *plan.tone_den, 0.0], np.float32).tobytes()
    return np.frombuffer(head + tone, np.uint8)


def run_flip(device, plan: FlipPlan, reference: np.ndarray, test: np.ndarray, timed: bool = False):
    """The ꟻLIP maps of one (H, W, 3|4) float32 pair, shaped as ``plan.size``."""
    check_size(device, plan.size)
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    run = _Run(device, plan, reference, test)
    if timed:
        _wait(device, run)
        times["upload"] = time.perf_counter() - t0
    encoder = device.create_command_encoder(label="flip")
    for name, encode in run.stage_list():
        if timed:
            t = time.perf_counter()
            encoder = device.create_command_encoder(label=f"flip {name}")
            encode(encoder)
            device.queue.submit([encoder.finish()])
            _wait(device, run)
            times[name] = time.perf_counter() - t
        else:
            encode(encoder)
    if not timed:
        device.queue.submit([encoder.finish()])
    t = time.perf_counter()
    maps = _read(device, run)
    times["readback"] = time.perf_counter() - t
    maps.stages = times if timed else {}
    return maps


def _from_key(key: int) -> float:
    """The float whose order_key (wgsl/flip.wgsl) is ``key``."""
    bits = key & 0x7FFFFFFF if key & 0x80000000 else ~key & 0xFFFFFFFF
    return float(np.array([bits], np.uint32).view(np.float32)[0])


def _key_pass(device, entry: str, resources: dict, views: dict, groups, histogram) -> np.ndarray:
    pipeline = _pipeline(device, entry, {})
    group = device.create_bind_group(
        label=f"flip {entry}",
        layout=pipeline.get_bind_group_layout(0),
        entries=_entries(resources, views, entry),
    )
    encoder = device.create_command_encoder(label=f"flip {entry}")
    encoder.clear_buffer(histogram)
    p = encoder.begin_compute_pass(label=f"flip {entry}")
    p.set_pipeline(pipeline)
    p.set_bind_group(0, group)
    p.dispatch_workgroups(*groups)
    p.end()
    device.queue.submit([encoder.finish()])
    return np.frombuffer(device.queue.read_buffer(histogram), np.uint32).astype(np.int64)


def luminance_max_median(device, reference: np.ndarray) -> tuple[float, float]:
    """The largest luminance of a linear (H, W, 3|4) float32 image and its median — element n // 2 in
    order, as the reference's nth_element — selected exactly on the GPU by two histogram passes over the
    luminance's 32-bit order key (the host finds the median's bin between them)."""
    h, w = reference.shape[:2]
    check_size(device, (w, h))
    usage = wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_SRC | wgpu.BufferUsage.COPY_DST
    params = np.array([w, h, 0, 0] + [0] * 8, np.uint32)  # FlipParams: only the size is read

    def buffer(label, data, use=usage):
        return device.create_buffer_with_data(label=f"flip luminance {label}", data=data, usage=use)

    texture = _image_texture(device, "luminance reference", (w, h), 1, False)
    _upload(device, texture, [reference])
    views = {1: texture.create_view(label="flip luminance reference", dimension="2d-array")}
    resources = {
        0: buffer("params", params, wgpu.BufferUsage.UNIFORM),
        15: device.create_buffer(label="flip luminance histogram", size=KEY_BINS * 4, usage=usage),
        16: buffer("max", np.zeros(1, np.uint32)),
    }
    groups = ((w + TILE - 1) // TILE, (h + TILE - 1) // TILE)
    rank = (w * h) // 2
    high = np.cumsum(_key_pass(device, "luminance_high_main", resources, views, groups, resources[15]))
    top = int(np.searchsorted(high, rank, side="right"))
    before = int(high[top - 1]) if top else 0
    resources[17] = buffer("bin", np.array([top, 0, 0, 0], np.uint32), wgpu.BufferUsage.UNIFORM)
    low = np.cumsum(_key_pass(device, "luminance_low_main", resources, views, groups, resources[15]))
    median_key = (top << 16) | int(np.searchsorted(low, rank - before, side="right"))
    max_key = int(np.frombuffer(device.queue.read_buffer(resources[16]), np.uint32)[0])
    return _from_key(max_key), _from_key(median_key)


def _wait(device, run: _Run) -> None:
    # A mapped read waits for the work submitted before it (on_submitted_work_done_sync does not).
    device.queue.read_buffer(run.buffers[STATS], 0, 4)


def _read(device, run: _Run) -> FlipMaps:
    w, h = run.plan.size
    stats = np.frombuffer(device.queue.read_buffer(run.buffers[STATS]), np.uint32)
    error = np.frombuffer(device.queue.read_buffer(run.buffers[ERROR]), np.float32)[: w * h].reshape(h, w)
    maps = FlipMaps(
        error=error,
        total=float(stats[:1].view(np.float32)[0]),
        maximum=float(stats[1:2].view(np.float32)[0]),
        histogram=stats[2:].astype(np.int64),
    )
    if run.plan.want_magma:
        raw = np.frombuffer(device.queue.read_buffer(run.buffers[MAGMA_OUT]), np.uint8)[: w * h * 4]
        maps.magma = raw.reshape(h, w, 4)
    if len(run.plan.exposure_scales) > 1:
        maps.exposure = np.frombuffer(device.queue.read_buffer(run.buffers[EXPOSURE]), np.float32)[: w * h]
        maps.exposure = maps.exposure.reshape(h, w)
    return maps
