"""Text and simple boxes rasterised once with Pillow into RGBA images (sRGB, straight alpha): the labels
and help the demo's overlay draws, and the captions of the compare sheet."""

import numpy as np
from PIL import Image, ImageDraw, ImageFont


def font(size: int):
    """Pillow's bundled font (no system fonts needed) at ``size`` pixels."""
    return ImageFont.load_default(size=size)


def text_box(
    lines: list[str],
    size: int = 13,
    color: tuple[int, int, int] = (255, 255, 255),
    background: tuple[int, int, int, int] = (0, 0, 0, 170),
    pad: int = 5,
    colors: list[tuple[int, int, int]] | None = None,
) -> np.ndarray:
    """``lines`` of text on a translucent box: (H, W, 4) uint8. ``colours``: one per line (else
    ``colour``)."""
    f = font(size)
    probe = ImageDraw.Draw(Image.new("RGBA", (1, 1)))
    widths = [probe.textbbox((0, 0), line or " ", font=f)[2] for line in lines]
    step = round(size * 1.3)
    height = step * (len(lines) - 1) + size + 2 * pad + 2
    image = Image.new("RGBA", (max(widths) + 2 * pad, height), background)
    draw = ImageDraw.Draw(image)
    for i, line in enumerate(lines):
        fill = (colors[i] if colors else color) + (255,)
        draw.text((pad, pad + i * step), line, fill=fill, font=f)
    return np.asarray(image, dtype=np.uint8).copy()
