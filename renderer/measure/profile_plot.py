"""The profile figure, drawn with Pillow: linear luminance along the line for one or more models (one
colour each, same axes), the crossed mesh edges as vertical marks, and under the curves two strips of
stems at each edge — the intensity jump (C0: facets) and the gradient jump (C1: Mach bands)."""

import math

import numpy as np
from PIL import Image, ImageDraw

from renderer.io.text import font
from renderer.measure.plot import COLORS
from renderer.measure.profile import Profile

MARGIN_L, MARGIN_R, MARGIN_T = 60, 12, 20
STRIP_H = 18  # each jump strip
AXIS_H = 16  # the distance axis's labels


def _fmt(v: float) -> str:
    return f"{v:.2g}" if v and (abs(v) < 1e-2 or abs(v) >= 1e3) else f"{v:.2f}"


def profile_plot(
    profiles: dict[str, Profile], size: tuple[int, int], background=(250, 250, 250, 235)
) -> np.ndarray:
    """(H, W, 4) uint8 RGBA of the profiles keyed by model name (flat, gouraud, phong)."""
    w, h = size
    image = Image.new("RGBA", (w, h), background)
    d = ImageDraw.Draw(image)
    small = font(11)
    x0, x1 = MARGIN_L, w - MARGIN_R
    y_top, y_bottom = MARGIN_T, h - AXIS_H - 2 * STRIP_H - 6
    if x1 - x0 < 20 or y_bottom - y_top < 20:
        return np.asarray(image, dtype=np.uint8).copy()
    length = max(float(p.distance[-1]) for p in profiles.values()) or 1.0
    finite = [p.luminance[np.isfinite(p.luminance)] for p in profiles.values()]
    top = max([float(v.max()) for v in finite if v.size] + [1e-6]) * 1.05

    def px(dist: float) -> float:
        return x0 + (x1 - x0) * dist / length

    def py(lum: float) -> float:
        return y_bottom - (y_bottom - y_top) * lum / top

    # Axes and luminance ticks.
    d.rectangle([x0, y_top, x1, y_bottom], outline=(120, 120, 120, 255))
    for v in (0.0, top / 2.05, top / 1.05):
        y = py(v)
        d.line([x0 - 4, y, x0, y], fill=(90, 90, 90, 255))
        d.text((x0 - 6, y), _fmt(v), fill=(40, 40, 40, 255), font=small, anchor="rm")
    d.text((4, 3), "linear luminance along the line", fill=(40, 40, 40, 255), font=small)
    # Crossed edges: where they are the same for every model (same view), marked once.
    marks = sorted({round(c.distance, 3) for p in profiles.values() for c in p.crossings})
    for m in marks:
        d.line([px(m), y_top + 1, px(m), y_bottom - 1], fill=(200, 200, 200, 255))
    _curves(d, profiles, px, py)
    _jump_strips(d, profiles, px, (x0, x1, y_bottom), small)
    # Distance axis and legend.
    ya = h - AXIS_H + 2
    d.text((x0, ya), "0", fill=(40, 40, 40, 255), font=small)
    d.text((x1, ya), f"{length:.0f} px", fill=(40, 40, 40, 255), font=small, anchor="ra")
    lx = x0 + 80
    for name in profiles:
        color = (*COLORS.get(name, (0, 0, 0)), 255)
        d.line([lx, ya + 6, lx + 14, ya + 6], fill=color, width=3)
        d.text((lx + 18, ya), name, fill=(40, 40, 40, 255), font=small)
        lx += 30 + int(d.textlength(name, font=small))
    d.text((lx + 6, ya), f"{len(marks)} edges crossed (grey)", fill=(90, 90, 90, 255), font=small)
    return np.asarray(image, dtype=np.uint8).copy()


def _curves(d, profiles: dict[str, Profile], px, py) -> None:
    """The curves, one colour per model; a break where the line leaves the image."""
    for name, p in profiles.items():
        color = (*COLORS.get(name, (0, 0, 0)), 255)
        run = []
        for dist, lum in zip(p.distance, p.luminance, strict=True):
            if np.isfinite(lum):
                run.append((px(float(dist)), py(float(lum))))
            else:
                if len(run) > 1:
                    d.line(run, fill=color, width=2)
                run = []
        if len(run) > 1:
            d.line(run, fill=color, width=2)


def _jump_strips(d, profiles: dict[str, Profile], px, frame: tuple, small) -> None:
    """The jump strips below the plot (``frame``: its x0, x1 and bottom): one stem per crossing and
    model, scaled to the largest jump of that kind."""
    x0, x1, y_bottom = frame
    names = list(profiles)
    for k, (kind, label) in enumerate((("intensity_jump", "C0 jump"), ("gradient_jump", "C1 jump"))):
        sy0 = y_bottom + 3 + k * STRIP_H
        sy1 = sy0 + STRIP_H - 3
        d.text((x0 - 6, (sy0 + sy1) / 2), label, fill=(40, 40, 40, 255), font=small, anchor="rm")
        d.line([x0, sy1, x1, sy1], fill=(160, 160, 160, 255))
        values = [getattr(c, kind) for p in profiles.values() for c in p.crossings]
        vmax = max([v for v in values if math.isfinite(v)] + [0.0])
        for j, name in enumerate(names):
            color = (*COLORS.get(name, (0, 0, 0)), 255)
            for c in profiles[name].crossings:
                v = getattr(c, kind)
                if not math.isfinite(v) or vmax <= 0:
                    continue
                x = px(c.distance) + (j - (len(names) - 1) / 2) * 3  # side by side, not on top
                d.line([x, sy1, x, sy1 - (sy1 - sy0) * v / vmax], fill=color, width=2)
        d.text((x1, sy0 - 1), f"max {_fmt(vmax)}", fill=(90, 90, 90, 255), font=small, anchor="ra")
