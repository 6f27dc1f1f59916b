"""The cull pass's kept count a frame later, without waiting: each frame that culls on the GPU copies its
draws' instance counts (the ``instance_count`` of their indirect arguments) into a small MAP_READ buffer
inside its own command buffer and asks for the buffer to be mapped once that is submitted; a later
frame takes whatever mappings have completed by then (wgpu-py resolves them while the device is polled:
by its poll thread, or by any readback's wait) and never waits for one that has not. A frame whose
buffers are all still in flight (the GPU more than ``DEPTH`` frames behind) copies nothing: its count is
skipped, not waited for. ``Renderer.gpu_visible()`` reads the current frame's count on request instead
(and waits for it).
"""

from dataclasses import dataclass

import numpy as np
import wgpu

from renderer.shading import uniforms

DEPTH = 3  # count buffers in flight at most: a frame's count is dropped when the GPU is further behind
_COUNT_OFFSET = uniforms.DRAW_ARGS.offsets["instance_count"]


@dataclass
class _Flight:
    """One count buffer: which frame it holds, how many draws' counts, and its pending mapping."""

    buffer: object
    frame: int = 0
    draws: int = 0
    mapping: object | None = None  # the GPUPromise of map_async, None while the buffer is free


class LaterCounts:
    """The kept counts of earlier frames, read back without stalling."""

    def __init__(self, device):
        self.device = device
        self._flights: list[_Flight] = []
        self._frame = 0  # frames that recorded a count (their number, from 1)
        self._recorded: _Flight | None = None  # copied in the frame being encoded, mapped after its submit
        self.latest: tuple[int, int] | None = None  # (frame number, kept count) of the newest one back

    def record(self, encoder, groups: list) -> None:
        """Copy the instance count of each GPU-culled draw of this frame (``groups``: gpu/instances.Group,
        with ``args``) into a free count buffer, in this frame's ``encoder``."""
        self._frame += 1
        self._recorded = None
        if not groups:
            self.latest = (self._frame, 0)  # nothing culled on the GPU: known now
            return
        flight = self._free(4 * len(groups))
        if flight is None:
            return  # every buffer still in flight: this frame's count is skipped, never waited for
        for i, group in enumerate(groups):
            encoder.copy_buffer_to_buffer(group.args, _COUNT_OFFSET, flight.buffer, 4 * i, 4)
        flight.frame, flight.draws = self._frame, len(groups)
        self._recorded = flight

    def submitted(self) -> None:
        """Ask for the mapping of the buffer this frame copied into (after its submit: a buffer being
        mapped cannot be used by a submission)."""
        if self._recorded is not None:
            self._recorded.mapping = self._recorded.buffer.map_async("READ_NOSYNC")
            self._recorded = None

    def collect(self) -> tuple[int, int] | None:
        """(frame number, kept count) of the newest frame whose count has come back, taking every
        mapping that has completed and waiting for none."""
        for flight in sorted(self._flights, key=lambda f: f.frame):
            if flight.mapping is None or not _done(flight.mapping):
                continue
            flight.mapping.sync_wait()  # resolved already: this only runs its handler (marks it mapped)
            counts = np.frombuffer(flight.buffer.read_mapped(0, 4 * flight.draws, copy=True), np.uint32)
            flight.buffer.unmap()
            flight.mapping = None
            if self.latest is None or flight.frame > self.latest[0]:
                self.latest = (flight.frame, int(counts.sum()))
        return self.latest

    @property
    def frame(self) -> int:
        return self._frame

    def _free(self, size: int) -> _Flight | None:
        free = [f for f in self._flights if f.mapping is None and f.buffer.size >= size]
        if free:
            return free[0]
        if len(self._flights) >= DEPTH:
            idle = next((f for f in self._flights if f.mapping is None), None)
            if idle is None:
                return None
            idle.buffer.destroy()  # too small for this frame's draws
            self._flights.remove(idle)
        usage = wgpu.BufferUsage.MAP_READ | wgpu.BufferUsage.COPY_DST
        buffer = self.device.create_buffer(label="cull counts readback", size=max(size, 16), usage=usage)
        self._flights.append(_Flight(buffer))
        return self._flights[-1]


def _done(promise) -> bool:
    """Whether a GPUPromise has its result (wgpu-py 0.32 has no public query; ``sync_wait`` would
    block): its state leaves "pending" once the device poll has run the mapping's callback."""
    return getattr(promise, "_state", "pending") != "pending"
