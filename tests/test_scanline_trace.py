"""The stepping view's values are the scanline rasterizer's own: the traced walk of one triangle (the
colour pass of scanline.wgsl with TRACE) equals what the untraced renderer draws for it, follows the
slide's formulas in float32 (the incremental steps exactly, the direct ones within stated bounds), and
the figure shows the walk where it is (cells, span, not-yet-walked rows) — checked on the picture itself.
"""

import itertools
from dataclasses import replace

import numpy as np
import pytest

from renderer.app.stepper import NOT_YET, SCANLINE, Stepper, StepView, cell_colors, picture
from renderer.gpu.offscreen_render import render_array
from renderer.gpu.scanline_trace import ranked, trace, visible
from renderer.io.scene_file import load_default_scene
from renderer.scene.materials import ShadingModel

SIZE = (160, 90)
U = 2.0**-24  # float32's unit roundoff


@pytest.fixture(scope="module")
def scene():
    return load_default_scene()


@pytest.fixture(scope="module")
def walks(scene):
    """(model, mode) → the walk of the biggest triangle wholly in view."""
    out = {}
    for model in ("gouraud", "phong", "flat"):
        for mode in ("incremental", "direct"):
            out[model, mode] = trace(replace(scene, scanline_mode=mode), SIZE, model=model)
    return out


@pytest.mark.parametrize("model", ["gouraud", "phong", "flat"])
@pytest.mark.parametrize("mode", ["incremental", "direct"])
def test_the_traced_pixels_are_the_renderers_pixels(scene, walks, model, mode):
    walk = walks[model, mode]
    assert walk is not None and walk.model == model and walk.mode == mode and walk.corners == 3
    drawn = render_array(replace(scene, rasterizer="scanline", scanline_mode=mode), SIZE, ShadingModel(model))
    # Tracing changes nothing the frame draws: the traced frame is the untraced one, bit for bit.
    np.testing.assert_array_equal(walk.image, drawn)
    shown = np.zeros(SIZE[::-1], bool)
    for row in walk.rows:
        for p in row.pixels:
            if p.color is not None:
                shown[row.y, p.x] = True
                np.testing.assert_array_equal(p.color, drawn[row.y, p.x, :3])  # bound 0: the same float32
                if model == "gouraud":
                    np.testing.assert_array_equal(p.value, p.color)  # Gouraud writes I_M itself
    # The pixels the walk wrote are the ones the triangle owns in the frame, and there are some.
    assert shown.sum() > 10
    np.testing.assert_array_equal(shown, walk.owner == walk.key)


def _bound(*terms) -> np.ndarray:
    """A few roundings of float32 on the magnitudes involved."""
    return 4 * U * sum(np.abs(t) for t in terms) + 1e-30


@pytest.mark.parametrize("model", ["gouraud", "phong"])
def test_the_walk_follows_the_slide_in_float32(walks, model):
    for mode in ("incremental", "direct"):
        walk = walks[model, mode]
        v, y = walk.values.astype(np.float64), walk.xy[:, 1].astype(np.float64)
        # The edge constants from the traced vertices in float64: C12 = (I2 − I1)/(y2 − y1), ...
        for c, (a, b) in ((walk.c12, (0, 1)), (walk.c13, (0, 2)), (walk.c23, (1, 2))):
            if y[b] > y[a]:
                exact = (v[b] - v[a]) / (y[b] - y[a])
                assert (np.abs(c - exact) <= _bound(exact)).all(), (mode, c, exact)
        rows = walk.rows
        assert len(rows) >= 3
        for row, below in itertools.pairwise(rows):
            c = walk.c12 if row.upper else walk.c23
            if mode == "incremental" and row.upper == below.upper:
                # The slide's I_P' = I_P + C12 and I_Q' = I_Q + C13: exactly one float32 addition.
                np.testing.assert_array_equal(below.i_p, row.i_p + c)
                np.testing.assert_array_equal(below.i_q, row.i_q + walk.c13)
        for row in rows:
            exact_c = (row.i_q.astype(np.float64) - row.i_p) / (row.x_q - row.x_p)
            assert (np.abs(row.c_pq - exact_c) <= _bound(exact_c)).all()
            for k, p in enumerate(row.pixels):
                if mode == "incremental" and k:
                    # I_M' = I_M + C_PQ: exactly one float32 addition per pixel.
                    np.testing.assert_array_equal(p.value, row.pixels[k - 1].value + row.c_pq)
                else:  # I_M = I_P + (x_M − x_P)·C_PQ, from the row's own float32 values
                    t = np.float64(p.x + 0.5) - row.x_p
                    exact = row.i_p + t * row.c_pq.astype(np.float64)
                    assert (np.abs(p.value - exact) <= _bound(row.i_p, t * row.c_pq)).all(), (mode, k)


def test_flat_has_one_colour_and_no_increments(walks):
    walk = walks["flat", "incremental"]
    colours = {tuple(p.color) for row in walk.rows for p in row.pixels if p.color is not None}
    assert len(colours) == 1


def test_stepping_goes_row_by_row_and_pixel_by_pixel(walks):
    walk = walks["gouraud", "incremental"]
    s = Stepper(walk)
    s.next_row(-1)
    assert (s.row_index, s.pixel_index) == (0, 0)  # B on the first scanline stays there
    for _ in range(len(walk.rows[0].pixels) - 1):
        s.next_pixel()
    assert s.pixel is walk.rows[0].pixels[-1]
    s.next_pixel()  # past the span's end: the next scanline's first pixel
    assert (s.row_index, s.pixel_index) == (1, 0)
    s.next_row(len(walk.rows))
    assert s.row_index == len(walk.rows) - 1
    s.pixel_index = len(s.row.pixels) - 1
    s.next_pixel()  # after the last pixel of the last scanline: back to the start
    assert (s.row_index, s.pixel_index) == (0, 0)
    text = "\n".join(s.lines())
    for name in ("C12 = (", "C13 = (", "C23 = (", "x_P = ", "x_Q = ", "C_PQ = (", "I_M = ("):
        assert name in text


def test_the_view_keys_choose_other_triangles(scene):
    printed = []
    view = StepView(printed.append)
    view.refresh(scene, ShadingModel.GOURAUD, (4 * SIZE[0], 4 * SIZE[1]))
    first = view.stepper.walk.key
    assert first == ranked(visible(scene, SIZE, "gouraud"))[0]
    assert any(line.startswith("C12 = ") for line in printed)
    assert view.press("]") and view.press("n") and view.press("m")
    view.refresh(scene, ShadingModel.GOURAUD, (4 * SIZE[0], 4 * SIZE[1]))
    assert view.stepper.walk.key == view.ranking[1] != first
    assert not view.press("x")  # not the view's: the demo's own keys go on


def _inside(walk, x: float, y: float) -> bool:
    """Point (x, y) strictly inside the triangle's projected edges (float64)."""
    a, b, c = walk.xy.astype(np.float64)
    d = [(q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0]) for p, q in ((a, b), (b, c), (c, a))]
    return all(v > 0 for v in d) or all(v < 0 for v in d)


def test_the_picture_shows_the_walk_where_it_is(walks):
    walk = walks["gouraud", "incremental"]
    s = Stepper(walk)
    s.next_row(len(walk.rows) // 2)
    s.next_pixel()
    image, lay = picture(s, (800, 450))
    assert image.shape == (450, 800, 4)
    colours = cell_colors(s)
    checked = {"walked": 0, "not yet": 0}
    for (x, y), colour in colours.items():
        corners = [(x + dx, y + dy) for dx in (0.02, 0.98) for dy in (0.02, 0.98)]
        if not all(_inside(walk, cx, cy) for cx, cy in corners) or y == s.row.y:
            continue  # an edge line or the scanline may cross this cell
        left, top, right, bottom = lay.box(x, y)
        centre = image[(top + bottom) // 2, (left + right) // 2, :3]
        np.testing.assert_array_equal(centre, colour)
        if y < s.row.y:
            assert colour != NOT_YET and colour == tuple(np.round(_srgb(walk, x, y)).astype(int))
            checked["walked"] += 1
        else:
            assert colour == NOT_YET
            checked["not yet"] += 1
    assert checked["walked"] >= 2 and checked["not yet"] >= 2, checked
    # The current span is outlined: its box's top edge is the scanline colour over the span's cells.
    a, b = lay.box(s.row.first, s.row.y), lay.box(s.row.last - 1, s.row.y)
    top_edge = image[a[1], a[0] + 1 : b[2], :3]
    assert (top_edge == SCANLINE).all(axis=1).mean() > 0.9
    # and nothing else on the figure is outlined so: the row above has no such edge.
    above = image[a[1] - lay.cell, a[0] + 1 : b[2], :3]
    assert (above == SCANLINE).all(axis=1).mean() < 0.2


def _srgb(walk, x: int, y: int) -> np.ndarray:
    from renderer.io.image_io import srgb_encode

    return srgb_encode(walk.image[y, x, :3].astype(np.float64)) * 255
