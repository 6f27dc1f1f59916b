"""The stepping view: one triangle of the scene rasterized by the scanline path, magnified on its pixel
grid and walked scanline by scanline — the course's figure of "Interpolarea liniară a culorilor", live.

The values drawn and printed (P on edge 1–2 or 2–3, Q on edge 1–3, the span, M, C₁₂, C₁₃, C_PQ, I) are
the ones the compute shader computed for that triangle (``renderer/gpu/scanline_trace``): the view only
chooses which of them to show at each step. ``Stepper`` is the state (which row, which pixel) and the
text; ``picture`` draws it as an RGBA image with Pillow (the demo's overlay puts it over the window, the
notebook view the same into its canvas).
"""

from dataclasses import dataclass

import numpy as np

# Colours of the figure (sRGB): P's edges, Q's edge, the scanline and span, what is not walked yet.
P_EDGE, Q_EDGE, SCANLINE = (70, 200, 255), (255, 100, 200), (255, 215, 40)
NOT_YET, BACKGROUND, GRID = (52, 52, 52), (24, 24, 24), (70, 70, 70)
PANEL_FONT = 13
STEP_KEYS = "N/B next/previous scanline · M next pixel · A animate · [ ] triangle · T leave"


def _v(a: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(x):.4g}" for x in a) + ")"


class Stepper:
    """Where the walk of one ``Walk`` is: the current scanline (index into its rows) and the pixel M on
    it (index into its span; the row is filled up to M, the rows above it wholly)."""

    def __init__(self, walk):
        self.walk = walk
        self.row_index = 0
        self.pixel_index = 0

    @property
    def row(self):
        return self.walk.rows[self.row_index] if self.walk.rows else None

    @property
    def pixel(self):
        row = self.row
        if row is None or not row.pixels:
            return None
        return row.pixels[min(self.pixel_index, len(row.pixels) - 1)]

    def next_row(self, step: int = 1) -> None:
        self.row_index = max(0, min(len(self.walk.rows) - 1, self.row_index + step))
        self.pixel_index = 0

    def next_pixel(self) -> None:
        """M one pixel right (I_M' = I_M + C_PQ); past the span's end, the next scanline's first pixel;
        after the last, back to the first scanline."""
        row = self.row
        if row is not None and self.pixel_index + 1 < len(row.pixels):
            self.pixel_index += 1
        elif self.row_index + 1 < len(self.walk.rows):
            self.next_row()
        else:
            self.row_index = self.pixel_index = 0

    @property
    def symbol(self) -> str:
        return "N" if self.walk.model == "phong" else "I"

    def header_lines(self) -> list[str]:
        w, s = self.walk, self.symbol
        name = {"flat": "flat", "gouraud": "Gouraud", "phong": "Phong"}.get(w.model, w.model)
        lines = [f"triangle {w.triangle} of node {w.node[:40]!r} (key {w.key}) · {name}, {w.mode}"]
        if w.corners == 4:
            lines.append("the near plane cuts it: the first of its two parts")
        for k in range(3):
            x, y = w.xy[k]
            lines.append(f"{k + 1}: ({x:.2f}, {y:.2f})  {s}{k + 1} = {_v(w.values[k])}")
        lines += [
            f"C12 = {_v(w.c12)}",
            f"C13 = {_v(w.c13)}",
            f"C23 = {_v(w.c23)}",
        ]
        return lines

    def row_lines(self) -> list[str]:
        row, s = self.row, self.symbol
        if row is None:
            return ["no scanline crosses this triangle's pixel centres"]
        edge = "1-2" if row.upper else "2-3"
        lines = [
            f"scanline y_r = {row.y + 0.5:g} ({self.row_index + 1} of {len(self.walk.rows)}), P on {edge}",
            f"x_P = {row.x_p:.3f}  {s}_P = {_v(row.i_p)}",
            f"x_Q = {row.x_q:.3f}  {s}_Q = {_v(row.i_q)}",
            f"C_PQ = {_v(row.c_pq)}",
        ]
        if row.first >= row.last:
            return [*lines, "span: no pixel centre between P and Q"]
        lines.append(f"span x_M = {row.first + 0.5:g} .. {row.last - 0.5:g} ({row.last - row.first} pixels)")
        m = self.pixel
        how = (
            f"{s}_M = {s}_M(left) + C_PQ" if self.walk.mode == "incremental" else f"{s}_P + (x_M - x_P)·C_PQ"
        )
        lines.append(f"M: x_M = {m.x + 0.5:g}  {s}_M = {_v(m.value)}   ({how})")
        if m.color is None:
            lines.append("M is hidden: a nearer triangle owns this pixel")
        elif self.walk.model == "phong":
            lines.append(f"colour at M (lighting of N_M renormalised) = {_v(m.color)}")
        return lines

    def lines(self) -> list[str]:
        return [*self.header_lines(), "", *self.row_lines(), "", STEP_KEYS]


@dataclass
class Layout:
    """Where the magnified pixel grid lies in the picture: frame pixel (x, y) is the cell of ``cell``
    picture pixels with its top-left corner at origin + ((x, y) − crop's corner)·cell."""

    origin: tuple[int, int]
    cell: int
    crop: tuple[int, int, int, int]  # x0, y0, x1, y1 in frame pixels (x1, y1 excluded)

    def point(self, x: float, y: float) -> tuple[float, float]:
        """A frame position (pixels, y down) in picture pixels."""
        return self.origin[0] + (x - self.crop[0]) * self.cell, self.origin[1] + (
            y - self.crop[1]
        ) * self.cell

    def box(self, x: int, y: int) -> tuple[int, int, int, int]:
        """Frame pixel (x, y)'s cell: left, top, right, bottom (inclusive) in picture pixels."""
        left, top = (round(v) for v in self.point(x, y))
        return left, top, left + self.cell - 1, top + self.cell - 1


def _crop(walk, margin: int = 1) -> tuple[int, int, int, int]:
    w, h = walk.size
    xs = [p.x for row in walk.rows for p in row.pixels] + list(np.clip(walk.xy[:, 0], 0, w - 1))
    ys = [row.y for row in walk.rows] + list(np.clip(walk.xy[:, 1], 0, h - 1))
    x0, x1 = int(np.floor(min(xs))) - margin, int(np.ceil(max(xs))) + 1 + margin
    y0, y1 = int(np.floor(min(ys))) - margin, int(np.ceil(max(ys))) + 1 + margin
    return max(0, x0), max(0, y0), min(w, x1), min(h, y1)


def layout(walk, area: tuple[int, int]) -> Layout:
    """The largest whole-pixel magnification of the triangle's neighbourhood that fits ``area``."""
    x0, y0, x1, y1 = _crop(walk)
    cell = max(1, min((area[0] - 16) // max(1, x1 - x0), (area[1] - 16) // max(1, y1 - y0)))
    ox = (area[0] - cell * (x1 - x0)) // 2
    oy = (area[1] - cell * (y1 - y0)) // 2
    return Layout((ox, oy), cell, (x0, y0, x1, y1))


def _srgb8(linear: np.ndarray) -> np.ndarray:
    from renderer.io.image_io import srgb_encode

    return np.round(srgb_encode(np.asarray(linear, np.float64)) * 255).astype(np.uint8)


def cell_colors(stepper: Stepper) -> dict[tuple[int, int], tuple[int, int, int]]:
    """The traced triangle's cells by (x, y): the colour shown where the walk has been (the colour the
    pixel got, or the interpolated value where a nearer triangle hides it), NOT_YET where it has not."""
    out = {}
    walk = stepper.walk
    for i, row in enumerate(walk.rows):
        for j, p in enumerate(row.pixels):
            walked = i < stepper.row_index or (i == stepper.row_index and j <= stepper.pixel_index)
            if not walked:
                out[(p.x, row.y)] = NOT_YET
            elif p.color is not None:
                out[(p.x, row.y)] = tuple(int(c) for c in _srgb8(p.color))
            else:
                grey = walk.model == "phong"  # a hidden normal is not a colour
                out[(p.x, row.y)] = (128, 128, 128) if grey else tuple(int(c) for c in _srgb8(p.value) // 2)
    return out


def picture(stepper: Stepper, size: tuple[int, int]) -> tuple[np.ndarray, Layout]:
    """The figure (H, W, 4) uint8 opaque: the magnified grid on the left, the values on the right."""
    from PIL import Image, ImageDraw

    from renderer.io.text import text_box

    w, h = size
    for font_size in (PANEL_FONT, 11, 9):  # the largest that fits half the width
        panel = text_box(stepper.lines(), size=font_size, background=(0, 0, 0, 255), pad=6)
        if panel.shape[1] <= w // 2:
            break
    panel = panel[:h, : max(1, w // 2)]
    area = (max(1, w - panel.shape[1]), h)
    lay = layout(stepper.walk, area)
    image = Image.new("RGB", size, BACKGROUND)
    draw = ImageDraw.Draw(image)
    _cells(draw, stepper, lay)
    _figure(draw, stepper, lay)
    out = np.asarray(image.convert("RGBA")).copy()
    out[: panel.shape[0], area[0] : area[0] + panel.shape[1]] = panel
    return out, lay


def _cells(draw, stepper: Stepper, lay: Layout) -> None:
    walk = stepper.walk
    frame = _srgb8(walk.image[..., :3])
    colors = cell_colors(stepper)
    x0, y0, x1, y1 = lay.crop
    for y in range(y0, y1):
        for x in range(x0, x1):
            color = colors.get((x, y))
            if color is None:  # the rest of the scene, dimmed
                color = tuple(int(c) for c in 0.35 * frame[y, x] + 0.65 * np.array(BACKGROUND))
            left, top, right, bottom = lay.box(x, y)
            draw.rectangle([left, top, right, bottom], fill=color, outline=GRID if lay.cell >= 6 else None)


def _figure(draw, stepper: Stepper, lay: Layout) -> None:
    """Edges 1–2, 2–3 (P's) and 1–3 (Q's), the vertices' numbers, the scanline, P, Q, the span, M."""
    from renderer.io.text import font

    walk, f = stepper.walk, font(PANEL_FONT)
    v = [lay.point(x, y) for x, y in walk.xy]
    width = max(1, lay.cell // 8)
    draw.line([v[0], v[1], v[2]], fill=P_EDGE, width=width)
    draw.line([v[0], v[2]], fill=Q_EDGE, width=width)
    for k, (x, y) in enumerate(v):
        draw.text(
            (x + 4, y - 16), str(k + 1), fill=(255, 255, 255), font=f, stroke_width=2, stroke_fill=(0, 0, 0)
        )
    row = stepper.row
    if row is None:
        return
    yr = lay.point(0, row.y + 0.5)[1]
    left, right = lay.point(lay.crop[0], 0)[0], lay.point(lay.crop[2], 0)[0]
    draw.line([(left, yr), (right, yr)], fill=SCANLINE, width=1)
    if row.first < row.last:  # the span's cells, outlined
        a, b = lay.box(row.first, row.y), lay.box(row.last - 1, row.y)
        draw.rectangle([a[0], a[1], b[2], b[3]], outline=SCANLINE, width=max(2, lay.cell // 10))
    r = max(3, lay.cell // 6)
    for name, x, color in (("P", row.x_p, P_EDGE), ("Q", row.x_q, Q_EDGE)):
        px, _ = lay.point(x, 0)
        draw.ellipse([px - r, yr - r, px + r, yr + r], fill=color, outline=(0, 0, 0))
        draw.text((px - 4, yr - r - 17), name, fill=color, font=f, stroke_width=2, stroke_fill=(0, 0, 0))
    m = stepper.pixel
    if m is not None:
        mx, _ = lay.point(m.x + 0.5, 0)
        draw.ellipse([mx - r, yr - r, mx + r, yr + r], outline=(255, 255, 255), width=2)
        draw.text(
            (mx - 5, yr + r + 2), "M", fill=(255, 255, 255), font=f, stroke_width=2, stroke_fill=(0, 0, 0)
        )


# The traced frame is the view's size divided by this: its pixels are the cells the figure magnifies.
FRAME_DIVISOR = 4
STEP_SECONDS = 0.12  # animation: one pixel M per step


class StepView:
    """The demo's stepping view (key T): which triangle is traced, where the walk is, what is printed.
    ``refresh`` traces again when what the frame shows changed (camera, lights, model, size, triangle);
    ``press`` takes the view's keys; ``image`` is the figure at the window's size."""

    def __init__(self, out=print):
        self.out = out
        self.stepper: Stepper | None = None
        self.message = ""  # why there is no figure (nothing visible, a scene the scanline path refuses)
        self.animate = False
        self.ranking: list[int] = []  # visible triangles' keys, the order [ and ] go through
        self.chosen: int | None = None  # the traced triangle's key (None: the first ranked)
        self._traced_for = None

    def refresh(self, scene, model, view_size: tuple[int, int]) -> None:
        from renderer.errors import ShadeError
        from renderer.gpu.scanline_trace import ranked, trace, visible

        size = (max(8, view_size[0] // FRAME_DIVISOR), max(8, view_size[1] // FRAME_DIVISOR))
        lights = [(type(light).__name__, vars(light).copy()) for light in scene.lights]
        tris = sum(n.mesh.triangle_count for n, _ in scene.drawables())
        key = (repr(scene.camera), repr(lights), tris, model, size, self.chosen, scene.scanline_mode)
        if key == self._traced_for:
            return
        self._traced_for = key
        try:
            walk = trace(scene, size, self.chosen, model) if self.chosen is not None else None
            if walk is None:  # nothing chosen yet, or the chosen triangle is out of view now
                self.ranking = ranked(visible(scene, size, model))
                walk = trace(scene, size, self.ranking[0], model) if self.ranking else None
            else:
                self.ranking = ranked(walk.owner)
        except ShadeError as exc:
            walk, self.message = None, f"the stepping view draws with the scanline rasterizer: {exc}"
        if walk is None:
            self.stepper, self.message = None, self.message or "no triangle of the scene is visible"
            self.out(self.message)
            return
        same = self.stepper is not None and self.stepper.walk.key == walk.key
        old = self.stepper
        self.stepper, self.chosen, self.message = Stepper(walk), walk.key, ""
        if same and walk.rows:
            self.stepper.row_index = min(old.row_index, len(walk.rows) - 1)
            self.stepper.pixel_index = old.pixel_index
        if not same:
            for line in self.stepper.header_lines():
                self.out(line)
            self._print_row()

    def press(self, key: str) -> bool:
        """The view's keys; False for any other (the demo's own then)."""
        k = key.lower()
        if k == "a":
            self.animate = not self.animate
            return True
        if key in "[]" and key:
            if self.ranking:
                i = self.ranking.index(self.chosen) if self.chosen in self.ranking else -1
                self.chosen = self.ranking[(i + (1 if key == "]" else -1)) % len(self.ranking)]
            return True
        if k not in ("n", "b", "m") or self.stepper is None:
            return k in ("n", "b", "m")
        if k == "m":
            self.stepper.next_pixel()
        else:
            self.stepper.next_row(1 if k == "n" else -1)
        self._print_row()
        return True

    def tick(self) -> None:
        """One animation step: M one pixel on."""
        if self.stepper is not None:
            self.stepper.next_pixel()
            self._print_row()

    def _print_row(self) -> None:
        for line in self.stepper.row_lines():
            self.out(line)

    def image(self, size: tuple[int, int]) -> np.ndarray:
        if self.stepper is not None:
            return picture(self.stepper, size)[0]
        from renderer.io.text import text_box

        out = np.zeros((size[1], size[0], 4), np.uint8)
        out[..., 3] = 255
        box = text_box(
            [self.message, "T leaves the stepping view"], size=PANEL_FONT, background=(0, 0, 0, 255)
        )
        box = box[: size[1], : size[0]]
        out[: box.shape[0], : box.shape[1]] = box
        return out
