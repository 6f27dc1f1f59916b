"""``shade bench nodes``' workload: the grid is what the figures say it is (every sphere in view, the
off-screen ones culled and changing no pixel), the static frame writes nothing, and the command prints
its table (tests/test_cli.py). Speed itself is printed by the command, never asserted."""

import numpy as np
import pytest

from renderer.measure import nodes_bench as nb

SIZE = (64, 64)


def test_the_grid_is_all_in_view_and_the_extra_nodes_are_off_screen():
    visible, with_hidden = nb._Case("9", 9, 0, SIZE), nb._Case("9+6", 9, 6, SIZE)
    assert visible.scene.camera == with_hidden.scene.camera
    first, image = visible.frame()
    assert (first.draws, first.culled, first.draw_calls) == (9, 0, 1)
    # Each sphere covers pixels of its own: nine separate blobs of lit pixels on a 3 x 3 grid.
    lit = image[..., :3].max(axis=2) > 0
    rows, cols = np.flatnonzero(lit.any(axis=1)), np.flatnonzero(lit.any(axis=0))
    assert len(np.split(rows, np.flatnonzero(np.diff(rows) > 1) + 1)) == 3
    assert len(np.split(cols, np.flatnonzero(np.diff(cols) > 1) + 1)) == 3
    stats, hidden_image = with_hidden.frame()
    # One instanced draw of all 15 (one mesh, one key); the cull pass keeps the 9 in view.
    assert (stats.draws, stats.draw_calls, stats.gpu_tested, stats.culled) == (15, 1, 15, 0)
    assert with_hidden.renderer.gpu_visible() == 9
    assert np.array_equal(hidden_image, image)  # the six off-screen nodes change no pixel
    static, again = visible.frame()
    assert static.uniform_writes == 0 and np.array_equal(again, image)


def test_the_off_screen_case_is_timed_right_after_the_visible_one_it_is_paired_with():
    class Case:
        def __init__(self, label):
            self.label = label

    made = [Case(nb.ALONE), Case("10,000 visible"), Case(nb.OFFSCREEN)]
    assert [c.label for c in nb._timed_order(made)] == [nb.ALONE, nb.OFFSCREEN, "10,000 visible"]
    alone = [Case("10 visible"), Case(nb.OFFSCREEN)]  # no 1,000 case to pair with: the table's order
    assert nb._timed_order(alone) == alone


def test_the_off_screen_ratio_pairs_each_round_with_the_same_round_of_the_visible_alone():
    # A load spike in round 2 of the off-screen case and round 3 of the visible alone: the ratio of the
    # medians (44 / 12 ms) takes the two spikes for the difference; two of the three rounds pair clean.
    alone = [(10e-3, 8e-3), (12e-3, 9e-3), (40e-3, 10e-3)]
    off = [(11e-3, 8.8e-3), (50e-3, 9.9e-3), (44e-3, 13e-3)]
    assert nb.paired(off, alone) == pytest.approx((1.1, 1.1))

    def row(label, rounds):
        walls = sorted(w for w, _ in rounds)
        return {"label": label, "median_ms": 1e3 * walls[1], "rounds": rounds, "peers": {}}

    lines = nb._offscreen_lines(row(nb.OFFSCREEN, off), row(nb.ALONE, alone), [])
    assert lines[0].endswith("same camera: shade 3.67x")  # 44 / 12 ms: the medians
    assert lines[1].endswith("wall · CPU: shade 1.10 · 1.10")
