"""Error-versus-time scatter plots on log axes, drawn with Pillow (no plotting dependency).

One panel per surface; one colour per model variant; the Pareto front (nothing both faster and more
accurate) joined by a black line, its points ringed. A first row of panels plots the error in linear RGB
(RMSE) and its front; where the results hold a perceived error (mean ꟻLIP), a second row plots that and
its own front.
"""

import math

from PIL import Image, ImageDraw, ImageFont

COLORS = {
    "flat": (214, 96, 77),
    "gouraud": (67, 147, 195),
    "gouraud-linear": (146, 197, 222),
    "phong": (77, 172, 38),
}
PANEL_W, PANEL_H = 460, 400
MARGIN_L, MARGIN_R, MARGIN_T, MARGIN_B = 62, 14, 30, 48


def _font(size: int):
    return ImageFont.load_default(size=size)


def _decades(lo: float, hi: float) -> list[float]:
    return [10.0**e for e in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)]


def _label(v: float) -> str:
    e = round(math.log10(v))
    return f"{v:g}" if -2 <= e <= 3 else f"1e{e}"


# The error each row of panels plots (log axis), the flag of its Pareto front, and its title.
ROWS = (
    ("rmse", "pareto", "RMSE (linear RGB, log)"),
    ("flip", "pareto_flip", "mean FLIP (log)"),
)


def _panel(
    draw: ImageDraw.ImageDraw,
    origin: tuple[int, int],
    title: str,
    points: list[dict],
    time_key: str,
    row=ROWS[0],
) -> None:
    error_key, front_key, _ = row
    x0, y0 = origin
    font, small = _font(14), _font(11)
    xs = [p[time_key] for p in points]
    ys = [p[error_key] for p in points]
    xlo, xhi = min(xs) / 1.3, max(xs) * 1.3
    ylo, yhi = min(ys) / 1.5, max(ys) * 1.5
    lx0, lx1 = math.log10(xlo), math.log10(xhi)
    ly0, ly1 = math.log10(ylo), math.log10(yhi)
    left, right = x0 + MARGIN_L, x0 + PANEL_W - MARGIN_R
    top, bottom = y0 + MARGIN_T, y0 + PANEL_H - MARGIN_B

    def to_px(x: float, y: float) -> tuple[float, float]:
        u = (math.log10(x) - lx0) / (lx1 - lx0)
        v = (math.log10(y) - ly0) / (ly1 - ly0)
        return left + u * (right - left), bottom - v * (bottom - top)

    draw.rectangle([left, top, right, bottom], outline=(0, 0, 0))
    for d in _decades(xlo, xhi):
        for m in (1, 2, 5):
            x = d * m
            if xlo <= x <= xhi:
                px, _ = to_px(x, ylo)
                draw.line([px, top, px, bottom], fill=(225, 225, 225) if m > 1 else (200, 200, 200))
                if m in (1, 2, 5):
                    draw.text((px, bottom + 4), _label(x), fill=(0, 0, 0), font=small, anchor="ma")
    for d in _decades(ylo, yhi):
        if ylo <= d <= yhi:
            _, py = to_px(xlo, d)
            draw.line([left, py, right, py], fill=(200, 200, 200))
            draw.text((left - 4, py), _label(d), fill=(0, 0, 0), font=small, anchor="rm")
    draw.rectangle([left, top, right, bottom], outline=(0, 0, 0))
    draw.text(((left + right) / 2, y0 + 6), title, fill=(0, 0, 0), font=font, anchor="ma")
    draw.text(
        ((left + right) / 2, y0 + PANEL_H - 18),
        f"{time_key.replace('_ms', '')} time per frame (ms, log)",
        fill=(0, 0, 0),
        font=small,
        anchor="ma",
    )
    _points(draw, points, to_px, (time_key, error_key, front_key))


def _points(draw: ImageDraw.ImageDraw, points: list[dict], to_px, keys: tuple[str, str, str]) -> None:
    """The Pareto front's line, then every point (averaged normals a square, ringed on the front)."""
    time_key, error_key, front_key = keys
    front = sorted((p for p in points if p[front_key]), key=lambda p: p[time_key])
    if len(front) > 1:
        draw.line([to_px(p[time_key], p[error_key]) for p in front], fill=(0, 0, 0), width=2)
    for p in points:
        px, py = to_px(p[time_key], p[error_key])
        color = COLORS.get(p["variant"], (120, 120, 120))
        r = 4 if p["normals"] != "averaged" else 3
        if p["normals"] == "averaged":
            draw.rectangle([px - r, py - r, px + r, py + r], outline=color, width=2)
        else:
            draw.ellipse([px - r, py - r, px + r, py + r], fill=color)
        if p[front_key]:
            draw.ellipse([px - 7, py - 7, px + 7, py + 7], outline=(0, 0, 0))


def pareto_image(
    results: list[dict], time_key: str = "render_ms", note: str = "", flip_ppd: float | None = None
) -> Image.Image:
    """The plot of ``results`` (dicts as in accuracy.Result): a row of panels by RMSE, and one by mean
    ꟻLIP when the results hold it (points without a positive value are left out of that row), measured
    at ``flip_ppd`` pixels per degree when given."""
    surfaces = list(dict.fromkeys(r["surface"] for r in results))
    rows = [ROWS[0]]
    if any((r.get("flip") or 0) > 0 for r in results):
        rows.append(ROWS[1])
    legend_h = 46
    plots_h = PANEL_H * len(rows)
    img = Image.new("RGB", (PANEL_W * len(surfaces), plots_h + legend_h), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    for j, row in enumerate(rows):
        for i, surface in enumerate(surfaces):
            points = [r for r in results if r["surface"] == surface and (r.get(row[0]) or 0) > 0]
            if points:
                label = (
                    row[2] if row is ROWS[0] or flip_ppd is None else f"mean FLIP at {flip_ppd:.0f} ppd (log)"
                )
                title = f"{surface}: {label} vs time"
                _panel(draw, (i * PANEL_W, j * PANEL_H), title, points, time_key, row)
    font = _font(12)
    x, y = 12, plots_h + 6
    for name, color in COLORS.items():
        draw.ellipse([x, y + 2, x + 9, y + 11], fill=color)
        draw.text((x + 14, y), name, fill=(0, 0, 0), font=font)
        x += 24 + int(draw.textlength(name, font=font))
    draw.rectangle([x, y + 2, x + 8, y + 10], outline=(90, 90, 90), width=2)
    draw.text((x + 14, y), "averaged normals (dots: analytic or face)", fill=(0, 0, 0), font=font)
    x += 290
    draw.ellipse([x, y - 1, x + 14, y + 13], outline=(0, 0, 0))
    draw.text((x + 20, y), "Pareto front", fill=(0, 0, 0), font=font)
    if note:
        draw.text((12, plots_h + 26), note, fill=(80, 80, 80), font=font)
    return img
