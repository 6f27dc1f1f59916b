"""Pipeline-statistics queries (a wgpu-native feature lavapipe has): how many vertex-shader invocations,
clipper invocations and primitives, and fragment-shader invocations a frame really cost. Used by the
tests and benchmarks to prove each skip, by counting rather than timing.
"""

import numpy as np
import wgpu

FEATURE = "pipeline-statistics-query"
NAMES = [
    "vertex-shader-invocations",
    "clipper-invocations",
    "clipper-primitives-out",
    "fragment-shader-invocations",
]


def supported(device) -> bool:
    return FEATURE in device.features


class PipelineStatistics:
    def __init__(self, device):
        from wgpu.backends.wgpu_native import extras

        self.device = device
        self.query_set = extras.create_statistics_query_set(
            device, label="frame statistics", count=1, statistics=NAMES
        )
        self.buffer = device.create_buffer(
            label="frame statistics",
            size=8 * len(NAMES),
            usage=wgpu.BufferUsage.QUERY_RESOLVE | wgpu.BufferUsage.COPY_SRC,
        )

    def begin(self, render_pass) -> None:
        # extras.begin_pipeline_statistics_query() prints its arguments in wgpu-py 0.32; call past it.
        render_pass._begin_pipeline_statistics_query(self.query_set, 0)

    def end(self, render_pass) -> None:
        render_pass._end_pipeline_statistics_query()

    def resolve(self, encoder) -> None:
        encoder.resolve_query_set(self.query_set, 0, 1, self.buffer, 0)

    def read(self) -> dict[str, int]:
        values = np.frombuffer(self.device.queue.read_buffer(self.buffer), dtype=np.uint64)
        return {name: int(v) for name, v in zip(NAMES, values, strict=True)}
