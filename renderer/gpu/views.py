"""Many views of one size, many per submit, several submits in flight.

A batch of views is drawn into the layers of one array texture (one render pass per layer, each view with
its own camera and light blocks, ``Renderer.encode_views``), copied by ONE copy command into one of
``ring`` persistent readback buffers, and submitted once; batch i+1 is encoded and submitted before batch
i is mapped, so Python's encoding of the next batch overlaps the rasterizer's work on this one. Each view
comes out exactly as ``render_array``/``render_display`` would give it alone (the same pipelines and
blocks; tests/test_views.py compares them byte for byte).

Layers were measured against separate targets and an atlas with viewports (``shade bench views
--layouts``): see docs/views.md. ``stream`` yields one array per view, in order; ``Timeline`` records
when each batch was encoded, submitted and mapped.
"""

import time
from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import wgpu

from renderer.errors import ShadeError
from renderer.gpu.frame import Target
from renderer.gpu.offscreen import DISPLAY_FORMATS
from renderer.gpu.pipelines import DEPTH_FORMAT
from renderer.gpu.readback import map_for_read, padded_row, submit_indexed, wait_for_submission
from renderer.io import outputs
from renderer.scene.checks import not_one_of
from renderer.scene.scene import Scene

LAYOUTS = ("layers", "separate", "atlas")
BYTES_PER_PIXEL = {k.name: k.array_bytes for k in outputs.KINDS.values()}  # of each returned array
# Views per submit unless told: enough to spread the fixed cost of a submit and a map (~1 ms) thin,
# and few enough that two batches in flight stay small (16 display views at 256² are 4 MiB).
DEFAULT_BATCH = 16
DEFAULT_RING = 2
MAX_BATCH = 256  # WebGPU's default max-texture-array-layers
# At most this many bytes of views per batch (its layers, and each readback buffer): 16 float views at
# 256² are 16 MiB, while at 1080p one float view is 32 MiB and a batch gets 2.
BATCH_BYTES = 64 << 20


@dataclass
class Timeline:
    """perf_counter seconds per batch: [views, encode start, encoded, submit start, submitted, map start,
    mapped] (the order of the last four depends on the schedule: see ``stream``)."""

    rows: list[list[float]] = field(default_factory=list)

    def start(self, views: int) -> list[float]:
        row = [float(views), time.perf_counter()]
        self.rows.append(row)
        return row


class ViewTargets:
    """``batch`` colour targets of one size and format with one depth texture (each pass clears it) and
    ``ring`` readback buffers that each hold a whole batch."""

    def __init__(
        self,
        device,
        size: tuple[int, int],
        batch: int,
        display: bool,
        srgb: bool = True,
        ring: int = DEFAULT_RING,
        layout: str = "layers",
    ):
        if layout not in LAYOUTS:
            raise ShadeError(f"layout: {not_one_of(layout, LAYOUTS)}")
        self.device, self.size, self.batch, self.layout = device, size, batch, layout
        self.display = display
        self.format = DISPLAY_FORMATS[srgb] if display else "rgba32float"
        self.texel = 4 if display else 16
        w, h = size
        usage = wgpu.TextureUsage.RENDER_ATTACHMENT
        cols = rows = 1
        if layout == "atlas":
            cols = min(batch, max(1, device.limits["max-texture-dimension-2d"] // w))
            rows = -(-batch // cols)
        self.grid = (cols, rows)
        layers = batch if layout == "layers" else 1
        textures = batch if layout == "separate" else 1
        extent = (w * cols, h * rows, layers)
        self.textures = [
            device.create_texture(
                label=f"views colour {w}x{h} {layout} {i}",
                size=extent,
                format=self.format,
                usage=usage | wgpu.TextureUsage.COPY_SRC,
            )
            for i in range(textures)
        ]
        self.depth = device.create_texture(
            label=f"views depth {extent[0]}x{extent[1]}", size=(extent[0], extent[1], 1),
            format=DEPTH_FORMAT, usage=usage,
        )  # fmt: skip
        depth_view = self.depth.create_view()
        if layout == "layers":
            views = [
                self.textures[0].create_view(dimension="2d", base_array_layer=i, array_layer_count=1)
                for i in range(batch)
            ]
        else:
            views = [t.create_view() for t in self.textures] * (batch if layout == "atlas" else 1)
        target_size = (w * cols, h * rows)
        self.targets = [Target(v, depth_view, self.format, target_size) for v in views]
        self.viewports = [((i % cols) * w, (i // cols) * h, w, h) for i in range(batch)]
        self.row = padded_row(w * cols, self.texel)
        self.image_bytes = self.row * h * rows
        self.buffers = [
            device.create_buffer(
                label=f"views readback {i}",
                size=self.image_bytes * textures * layers,
                usage=wgpu.BufferUsage.MAP_READ | wgpu.BufferUsage.COPY_DST,
            )
            for i in range(ring)
        ]

    def encode_copy(self, encoder, slot: int, count: int) -> None:
        """Copy the first ``count`` views into readback buffer ``slot``: one copy command for layers or an
        atlas, one per texture for separate targets."""
        w, h = self.size
        buffer = self.buffers[slot]
        if self.layout == "separate":
            for i in range(count):
                self._copy(encoder, self.textures[i], buffer, i * self.image_bytes, (w, h, 1))
        elif self.layout == "layers":
            self._copy(encoder, self.textures[0], buffer, 0, (w, h, count))
        else:
            cols, rows = self.grid
            self._copy(encoder, self.textures[0], buffer, 0, (w * cols, h * rows, 1))

    def _copy(self, encoder, texture, buffer, offset: int, extent) -> None:
        encoder.copy_texture_to_buffer(
            {"texture": texture, "mip_level": 0, "origin": (0, 0, 0)},
            {"buffer": buffer, "offset": offset, "bytes_per_row": self.row, "rows_per_image": extent[1]},
            extent,
        )

    def read(self, slot: int, count: int) -> np.ndarray:
        """Map buffer ``slot`` (waits for its submission) and copy out ``count`` views: (count, H, W, 4)
        uint8 for a display target, float32 otherwise, row 0 at the top."""
        self.map(slot)
        return self.take(slot, count)

    def map(self, slot: int) -> None:
        """Wait for the copy into buffer ``slot`` and map it. READ_NOSYNC: the buffer is only ever written
        by the copy already submitted (readback.py says why plain READ would cost an extra submit)."""
        map_for_read(self.buffers[slot])

    def take(self, slot: int, count: int, out: np.ndarray | None = None) -> np.ndarray:
        """The ``count`` views of mapped buffer ``slot``, copied out (into ``out``, (count, H, W, 4) of
        the views' type, when given: the API's stack, one copy instead of two); the buffer is unmapped."""
        w, h = self.size
        buffer = self.buffers[slot]
        try:
            data = np.frombuffer(buffer.read_mapped(copy=False), dtype=np.uint8)
            if self.layout == "atlas":
                cols, rows = self.grid
                grid = data.reshape(rows, h, self.row)[:, :, : w * cols * self.texel]
                grid = grid.reshape(rows, h, cols, w * self.texel).transpose(0, 2, 1, 3)
                views = grid.reshape(rows * cols, h, w * self.texel)[:count]
            else:
                views = data.reshape(-1, h, self.row)[:count, :, : w * self.texel]
            if out is None:
                out = np.empty((count, h, w, 4), np.uint8 if self.display else np.float32)
            np.copyto(out.reshape(count, h, w * 4).view(np.uint8), views)
        finally:
            buffer.unmap()
        return out

    def destroy(self) -> None:
        for obj in (*self.textures, self.depth, *self.buffers):
            obj.destroy()


def batches(scenes: Iterable[Scene], batch: int) -> Iterator[list[Scene]]:
    chunk: list[Scene] = []
    for scene in scenes:
        chunk.append(scene)
        if len(chunk) == batch:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


def stream(
    renderer,
    targets: ViewTargets,
    scenes: Iterable[Scene],
    model=None,
    interpolation=None,
    timeline: Timeline | None = None,
    submit_ahead: bool = True,
    out: np.ndarray | None = None,
) -> Iterator[np.ndarray]:
    """Each scene's frame (a (H, W, 4) array, in order), ``targets.batch`` views per submit. Every scene
    must be of ``targets.size``; with ``out`` (N, H, W, 4), frame k is copied into ``out[k]`` and yielded
    from there (the scenes must then be at most N).

    Batch i+1 is always encoded while batch i is being drawn. By default (``submit_ahead``) it is
    submitted before batch i is mapped, so up to ``len(targets.buffers)`` batches are in flight. On
    lavapipe a submit returns only once the batch before it has been drawn (an empty submit too), so
    this keeps one batch in the rasterizer and hands it the next the moment it is done, from inside the
    driver; batch i, already drawn, then maps at once (readback.map_for_read says why that needed a
    poll of our own). ``submit_ahead=False`` maps batch i first, then submits i+1, then copies i out:
    the rasterizer idles from the end of batch i until Python has woken to the map and submitted
    (docs/views.md has the timelines and the paired figures that chose the default)."""
    ring = len(targets.buffers)
    if not submit_ahead and ring < 2:
        raise ShadeError("mapping first needs two readback buffers (ring=2)")
    pending: deque = deque()  # submitted, not yet read: (slot, views, timeline row, first view, submission)
    first = 0
    for k, chunk in enumerate(batches(scenes, targets.batch)):
        slot = k % ring
        if submit_ahead and len(pending) == ring:  # the oldest batch holds the buffer this one needs
            yield from _read(targets, *pending.popleft(), out=out)
        command, row = _encode(renderer, targets, chunk, slot, model, interpolation, timeline)
        mapped = None
        if not submit_ahead and pending:
            mapped = pending.popleft()
            _stamp(mapped[2], _map, targets, mapped)
        index = _stamp(row, submit_indexed, renderer.device.queue, [command])
        pending.append((slot, len(chunk), row, first, index))
        first += len(chunk)
        if mapped is not None:  # copied out while the rasterizer works on the batch just submitted
            yield from _take(targets, mapped, out)
    while pending:
        yield from _read(targets, *pending.popleft(), out=out)


def _encode(renderer, targets: ViewTargets, chunk, slot: int, model, interpolation, timeline):
    row = timeline.start(len(chunk)) if timeline is not None else None
    n = len(chunk)

    def copy(encoder):
        targets.encode_copy(encoder, slot, n)

    viewports = targets.viewports if targets.layout == "atlas" else None
    command = renderer.encode_views(chunk, targets.targets[:n], model, interpolation, copy, viewports)
    if row is not None:
        row.append(time.perf_counter())
    return command, row


def _stamp(row, fn, *args):
    """``fn(*args)``, with its start and end appended to the timeline ``row`` (if any)."""
    if row is not None:
        row.append(time.perf_counter())
    value = fn(*args)
    if row is not None:
        row.append(time.perf_counter())
    return value


def _map(targets: ViewTargets, batch) -> None:
    """Wait for this batch's own submission, then map its buffer: a wait for every submission (wgpu-py's)
    would also wait for the batch submitted after it."""
    slot, _count, _row, _first, index = batch
    wait_for_submission(targets.device, index)
    targets.map(slot)


def _take(targets: ViewTargets, batch, out) -> np.ndarray:
    slot, count, _row, first, _index = batch
    return targets.take(slot, count, None if out is None else out[first : first + count])


def _read(targets: ViewTargets, *batch, out) -> Iterator[np.ndarray]:
    _stamp(batch[2], _map, targets, batch)
    yield from _take(targets, batch, out)


def views_memory(device, size: tuple[int, int], batch: int, display: bool, ring: int) -> dict[str, int]:
    """What ``ViewTargets`` allocate, by part, in bytes (textures count where they live in host memory)."""
    w, h = size
    texel = 4 if display else 16
    parts = {
        "readback buffers": ring * batch * padded_row(w, texel) * h,
        "view arrays": ring * batch * texel * w * h,  # the batches copied out and not yet consumed
    }
    if device.adapter.info.get("adapter_type") == "CPU":
        parts["render targets"] = (batch * texel + 4) * w * h  # the layers + one depth32float
    return parts


_targets: dict = {}


def view_targets(renderer, size, batch: int, display: bool, srgb: bool = True, ring: int = DEFAULT_RING):
    """The process's ViewTargets for these settings, kept for the next call (the last one only: a batch
    of 16 float views at 1080p is 0.5 GiB), refused with the numbers when they cannot fit."""
    from renderer.gpu.device import gpu_reason
    from renderer.scene import memory

    key = (size, batch, display, srgb, ring)
    if key not in _targets:
        for old in list(_targets):
            _targets.pop(old).destroy()
        w, h = size
        parts = views_memory(renderer.device, size, batch, display, ring)
        memory.check_fits(f"{batch} views of {w}x{h} per submit", parts, "use a smaller size")
        try:
            _targets[key] = ViewTargets(renderer.device, size, batch, display, srgb, ring)
        except MemoryError:
            raise ShadeError(f"out of memory making {batch} {w}x{h} view targets") from None
        except wgpu.GPUError as exc:
            reason = gpu_reason(exc)
            raise ShadeError(f"the GPU could not allocate {batch} {w}x{h} views ({reason})") from None
    return _targets[key]


def render_views(
    scenes: Iterable[Scene],
    size: tuple[int, int],
    model=None,
    interpolation=None,
    display: bool = False,
    srgb: bool = True,
    batch: int = DEFAULT_BATCH,
    ring: int = DEFAULT_RING,
    timeline: Timeline | None = None,
    submit_ahead: bool = True,
    out: np.ndarray | None = None,
) -> Iterator[np.ndarray]:
    """Each scene drawn at ``size`` as ``render_array`` (float32) or, with ``display``, as
    ``render_display(check=False)`` (uint8) would draw it alone, byte for byte, in order; ``batch`` views
    per submit, ``ring`` submits in flight; ``out``: see ``stream``."""
    from renderer.gpu.offscreen_render import _one_line_failures, get_renderer

    if not 1 <= batch <= MAX_BATCH:
        raise ShadeError(f"views per submit must be 1..{MAX_BATCH}, got {batch}")
    w, h = size
    batch = max(1, min(batch, BATCH_BYTES // ((4 if display else 16) * w * h)))  # large views: fewer
    renderer = get_renderer()
    targets = view_targets(renderer, size, batch, display, srgb, ring)
    with _one_line_failures(size):
        yield from stream(renderer, targets, scenes, model, interpolation, timeline, submit_ahead, out)


def _scenes_for(scene: Scene, views) -> Iterator[Scene]:
    """One shallow copy of ``scene`` per camera of ``views`` (nodes and their GPU caches shared), each
    camera checked first, its problem named with its index."""
    from dataclasses import replace

    from renderer.scene.camera import Camera

    for i, camera in enumerate(views):
        if not isinstance(camera, Camera):
            raise ShadeError(f"views[{i}]: expected a shade.Camera, got {type(camera).__name__}")
        try:
            camera.validate()
        except ShadeError as exc:
            raise ShadeError(f"views[{i}]: {exc}") from None
        yield replace(scene, camera=camera)


def check_views(views) -> None:
    """``views`` must be a sequence or iterator of cameras, not a camera, a string or a mapping."""
    from renderer.scene.camera import Camera

    if isinstance(views, Camera):
        raise ShadeError("views takes a sequence of cameras; for one camera use camera=")
    if isinstance(views, str | bytes | dict) or not hasattr(views, "__iter__"):
        raise ShadeError(f"views must be a sequence or iterator of shade.Camera, got {type(views).__name__}")


def render_stacked(scene: Scene, size, views, names, model, interpolation, msaa: int) -> tuple:
    """``shade.render(..., views=...)``: for each name of ``names`` one array with a leading view axis,
    every frame as the one-view path draws it. Colour alone goes many views per submit; depth, normals,
    ids and MSAA frame by frame through the one-view path (the same bytes by construction)."""
    from renderer.gpu.offscreen_render import render_array, render_outputs
    from renderer.scene import memory

    check_views(views)
    w, h = size
    per_view = sum(BYTES_PER_PIXEL[n] for n in names) * w * h
    known = len(views) if isinstance(views, Sequence) else None
    if known == 0:
        raise ShadeError("views is empty: give at least one camera")
    if known is not None:  # filled in place: the arrays are the memory
        memory.check_fits(f"{known} views of {w}x{h}", {"arrays": known * per_view}, "use fewer views")
    scenes = _scenes_for(scene, views)
    many = scene.rasterizer == "hardware"  # the scanline path draws one view per submit
    if names == ["color"] and msaa == 1 and many and known is not None:
        stack = np.empty((known, h, w, 4), np.float32)  # each batch copied out straight into it
        deque(render_views(scenes, size, model, interpolation, out=stack), maxlen=0)
        return (stack,)
    if names == ["color"] and msaa == 1 and many:
        # An iterator: each batch taken into its own array, then stacked (two copies of a view, where a
        # list has one). Growing one stack in place instead (ndarray.resize) cost more here: realloc
        # copied, and the new half is zeroed (0.84 against 0.34 ms of CPU a 256² float view).
        frames = ({"color": f} for f in render_views(scenes, size, model, interpolation))
    elif names == ["color"]:
        frames = ({"color": render_array(s, size, model, interpolation, msaa)} for s in scenes)
    else:
        frames = (render_outputs(s, size, model, interpolation) for s in scenes)
    stacks: dict = {n: [] for n in names}
    for count, frame in enumerate(frames, 1):
        if known is None and count % DEFAULT_BATCH == 1:  # an iterator: checked as it grows
            need = {"arrays": (2 * count + DEFAULT_BATCH) * per_view}  # and the final stack's copy
            memory.check_fits(f"{count + DEFAULT_BATCH} views of {w}x{h}", need, "use fewer views")
        for n in names:
            if known is not None and count == 1:
                stacks[n] = np.empty((known, *frame[n].shape), frame[n].dtype)
            if known is not None:
                stacks[n][count - 1] = frame[n]
            else:
                stacks[n].append(frame[n])
    if known is None and not stacks[names[0]]:
        raise ShadeError("views is empty: give at least one camera")
    return tuple(stacks[n] if known is not None else np.stack(stacks[n]) for n in names)
