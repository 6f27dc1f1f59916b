"""The one texture-to-NumPy readback: a reusable MAP_READ buffer, WebGPU's 256-byte row padding, and the
view of the mapped bytes as the texture's texel type. The offscreen target and the window use it."""

import numpy as np
import wgpu

from renderer.io.writer import holding_signals

ROW_ALIGNMENT = 256  # WebGPU: bytes_per_row of a texture-to-buffer copy is a multiple of 256


def padded_row(width: int, texel_bytes: int) -> int:
    return (width * texel_bytes + ROW_ALIGNMENT - 1) // ROW_ALIGNMENT * ROW_ALIGNMENT


class Readback:
    """Copies a whole 2-D texture into one MAP_READ buffer (made once, reused every frame) and returns it
    as an (H, W, C) array of ``dtype``; rows come out top first, as WebGPU stores them."""

    def __init__(self, device, size: tuple[int, int], texel_bytes: int, label: str):
        self.device, self.size, self.texel_bytes = device, size, texel_bytes
        self.row = padded_row(size[0], texel_bytes)
        self.buffer = device.create_buffer(
            label=label, size=self.row * size[1], usage=wgpu.BufferUsage.MAP_READ | wgpu.BufferUsage.COPY_DST
        )

    def encode(self, encoder, texture) -> None:
        """Record the copy of ``texture`` into this buffer (into a frame's own encoder: one submit)."""
        w, h = self.size
        encoder.copy_texture_to_buffer(
            {"texture": texture, "mip_level": 0, "origin": (0, 0, 0)},
            {"buffer": self.buffer, "offset": 0, "bytes_per_row": self.row, "rows_per_image": h},
            (w, h, 1),
        )

    def read(self, texture, dtype, channels: int = 4) -> np.ndarray:
        """Copy ``texture`` (one submit of its own) and read it."""
        encoder = self.device.create_command_encoder(label=f"{self.buffer.label} copy")
        self.encode(encoder, texture)
        self.device.queue.submit([encoder.finish()])
        return self.read_copied(dtype, channels)

    def read_copied(self, dtype, channels: int = 4) -> np.ndarray:
        """Map and read what a submitted ``encode`` copied (waits for that submission)."""
        w, h = self.size
        # "READ_NOSYNC" (wgpu-py's own mode for its read_texture/read_buffer): plain READ first submits an
        # empty command buffer, a workaround for wgpu-native #305, where data written through a *mapping*
        # reads back as zeros unless a submit comes between. This buffer is only ever written by the copy
        # just submitted, so that submit is a wasted round trip every frame (tests/test_display.py reads
        # consecutive different frames to show each readback is its own frame).
        map_for_read(self.buffer)
        try:
            data = np.frombuffer(self.buffer.read_mapped(copy=False), dtype=np.uint8).reshape(h, self.row)
            # One copy out of the mapped memory (it is gone after unmap), viewed as the texel type.
            return data[:, : w * self.texel_bytes].copy().view(dtype).reshape(h, w, channels)
        finally:
            self.buffer.unmap()

    def destroy(self) -> None:
        self.buffer.destroy()


def map_for_read(buffer) -> None:
    """Wait for the copy into ``buffer`` and map it, "READ_NOSYNC" (read_copied's comment says why). wgpu-py
    resolves the mapping in a Python callback that wgpu-native calls: a SIGINT/SIGTERM's exception raised
    there would be swallowed by cffi, so the signal waits until the mapping is done.

    One non-blocking poll of our own after the request: wgpu-py 0.32's poll thread is woken *before* the
    map is requested, so its one non-blocking poll can miss it and it then blocks in
    ``wgpuDevicePoll(wait=True)``, which waits for the *latest* submission. Mapping batch i after batch
    i+1 was submitted then waited for i+1 too, although i was long done (measured: 100-140 ms instead of
    0.2, about one time in two; gpu/views.py's submit-ahead schedule maps exactly so)."""
    with holding_signals():
        promise = buffer.map_async("READ_NOSYNC")
        buffer._device._poll(False)  # resolves the map now if its copy is done (the callback runs here)
        promise.sync_wait()


def submit_indexed(queue, command_buffers: list) -> int:
    """``queue.submit(command_buffers)``, returning wgpu-native's index of the submission
    (``wgpuQueueSubmitForIndex``: wgpu-py 0.32's submit is that call without the index)."""
    from wgpu.backends.wgpu_native._api import ffi, libf

    handles = ffi.new("WGPUCommandBuffer[]", [cb._internal for cb in command_buffers])
    return int(libf.wgpuQueueSubmitForIndex(queue._internal, len(command_buffers), handles))


def wait_for_submission(device, index: int) -> None:
    """Block until submission ``index`` is done, and not for any later one: ``wgpuDevicePoll`` with the
    index (wgpu-py's own wait is for every submission). cffi lets go of the GIL meanwhile."""
    from wgpu.backends.wgpu_native._api import ffi, libf

    with holding_signals():
        libf.wgpuDevicePoll(device._internal, True, ffi.new("WGPUSubmissionIndex *", index))
