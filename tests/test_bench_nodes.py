"""``shade bench nodes``' workload: the grid is what the figures say it is (every sphere in view, the
off-screen ones culled and changing no pixel), the static frame writes nothing, and the command prints
its table (tests/test_cli.py). Speed itself is printed by the command, never asserted."""

import numpy as np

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
