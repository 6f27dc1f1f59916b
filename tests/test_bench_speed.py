"""``shade bench speed``'s method without a GPU: sides interleaved in a new order every round, ratios taken
round by round, every side given the same workloads, and the workload identical for every side."""

import numpy as np

from renderer.measure import bench_speed, workload


class FakeSide:
    """Takes ``ms`` per frame, and a slow round when the shared machine is busy (``busy`` rounds)."""

    def __init__(self, name, ms, log, busy=()):
        self.name, self.ms, self.log, self.busy, self.round = name, ms, log, set(busy), -1
        self.specs = []

    def setup(self, spec):
        self.specs.append(spec)
        self.round = -1

    def times(self, frames):
        """Wall ms per frame, and CPU ms: a tenth of the wall time, unmoved by a busy round (the CPU a
        side itself spends does not grow when other jobs take the cores)."""
        self.round += 1
        self.log.append(self.name)
        slow = 3.0 if self.round in self.busy else 1.0
        return [self.ms * slow] * frames, [self.ms / 10] * frames

    def image(self):
        return np.zeros((4, 4, 4), np.uint8)


def test_rounds_are_shuffled_and_ratios_taken_round_by_round():
    log = []
    # The machine is busy in round 2 for both sides: a per-round ratio is unaffected by it.
    sides = {
        "shade": FakeSide("shade", 2.0, log, busy={2}),
        "moderngl": FakeSide("moderngl", 4.0, log, busy={2}),
    }
    spec = {
        "mesh": "icosphere",
        "subdivisions": 1,
        "model": "phong",
        "size": [512, 512],
        "readback": "display",
    }
    r = bench_speed.measure(spec, sides, rounds=8, frames=2, rng=np.random.default_rng(3))
    m = r["sides"]["moderngl"]
    assert m["round_ratios"] == [0.5] * 8 and m["ratio"] == 0.5
    assert r["sides"]["shade"]["round_ms"][2] == 6.0
    # CPU time is timed and paired apart from the wall time, with the same rounds.
    assert r["sides"]["shade"]["cpu_round_ms"] == [0.2] * 8 and r["sides"]["shade"]["cpu_median_ms"] == 0.2
    assert m["cpu_round_ratios"] == [0.5] * 8 and m["cpu_ratio"] == 0.5
    assert m["same_picture"] == 1.0
    orders = [tuple(log[i : i + 2]) for i in range(0, len(log), 2)]
    assert len(orders) == 8 and len(set(orders)) == 2  # both orders occur: shuffled, not fixed


def test_pygfx_only_joins_the_workloads_it_can_draw():
    log = []
    sides = {n: FakeSide(n, 1.0, log) for n in ("shade", "moderngl", "pygfx")}
    for model in ("flat", "phong"):
        for readback in ("display", "float"):
            spec = {**bench_speed.FIXED, "model": model, "readback": readback}
            bench_speed.measure(spec, sides, rounds=1, frames=1, rng=np.random.default_rng(0))
    assert len(sides["shade"].specs) == len(sides["moderngl"].specs) == 4
    assert [(s["model"], s["readback"]) for s in sides["pygfx"].specs] == [("phong", "display")]


def test_every_configuration_of_the_issue_is_measured_in_both_readbacks():
    configs = [(s, size) for size in bench_speed.SIZES for s in bench_speed.SUBDIVISIONS]
    specs = bench_speed.specs(["flat", "gouraud", "phong"], configs, bench_speed.READBACKS)
    icospheres = [s for s in specs if s["mesh"] == "icosphere"]
    assert len(icospheres) == 3 * 3 * 2 * 2 and len(specs) - len(icospheres) == 3 * 2
    assert {workload.buffers({**s, "subdivisions": 3}).closed for s in icospheres[:1]} == {True}


def test_the_workload_is_the_scene_shade_draws():
    spec = {"mesh": "icosphere", "subdivisions": 2, "model": "gouraud", "size": [64, 64], "readback": "float"}
    scene = bench_speed.workload_scene(spec)
    mesh = scene.roots[0].mesh
    b = workload.buffers(spec)
    np.testing.assert_array_equal(b.vertices[:, :3], mesh.positions.astype(np.float32))
    np.testing.assert_array_equal(b.indices, mesh.faces)
    assert scene.camera.eye == workload.EYE and scene.lights[0].position == workload.LIGHT_POSITION
    assert not workload.buffers({**bench_speed.FIXED, "model": "flat", "readback": "float"}).closed


def test_cpu_ratios_are_paired_round_by_round_and_their_median_reported():
    """A side whose CPU time drifts from round to round: each round's ratio pairs shade's round with the
    peer's same round, and the figure is their median (not the ratio of the two sides' medians)."""

    class Drifting:
        def __init__(self, cpu):
            self.cpu, self.round = cpu, -1

        def setup(self, spec):
            pass

        def times(self, frames):
            self.round += 1
            return [1.0] * frames, [self.cpu[self.round]] * frames

        def image(self):
            return np.zeros((4, 4, 4), np.uint8)

    spec = {**bench_speed.FIXED, "model": "phong", "readback": "display"}
    sides = {"shade": Drifting([1.0, 4.0, 9.0]), "wgpu floor": Drifting([2.0, 2.0, 10.0])}
    r = bench_speed.measure(spec, sides, rounds=3, frames=2, rng=np.random.default_rng(0))
    floor = r["sides"]["wgpu floor"]
    assert floor["cpu_round_ratios"] == [0.5, 2.0, 0.9] and floor["cpu_ratio"] == 0.9
    assert r["sides"]["shade"]["cpu_median_ms"] == 4.0 and floor["cpu_median_ms"] == 2.0  # 4/2 ≠ 0.9
    line = bench_speed.table({"sides": {"shade": 0, "wgpu floor": 0}, "warm": [r]})[1]
    assert line.split()[-4:] == ["4.00", "1.00", "1.00", "0.90"]  # shade cpu ms; the floor: ms, ratios
