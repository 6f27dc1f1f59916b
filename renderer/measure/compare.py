"""``shade compare`` and ``shade render --error-map``: contact sheets and error maps.

The reference is Phong on finer tessellations of the scene's built-in shapes (icosphere +2
subdivisions, segment counts ×4: 16× the triangles); meshes from files stay as they are, so for them the
reference is Phong on the same mesh (no denser tessellation of a file exists), and the sheet says
"reference: Phong itself" over the Phong panel instead of an RMSE and a ꟻLIP of 0. Error maps share one
colour scale per sheet, so the panels compare.
Beside the linear error, each model's perceived difference from the reference: the mean ꟻLIP of the two
display images at 67 pixels per degree (renderer.measure.flip) and its map, in the row under the error maps.
"""

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from renderer.io import writer
from renderer.io.image_io import pil_writer, to_8bit
from renderer.measure import metrics, seeing
from renderer.measure.timing import time_frames
from renderer.scene.materials import ShadingModel
from renderer.scene.meshes import retessellated
from renderer.scene.scene import Scene

# Anchors of a dark-to-bright perceptual map (inferno-like), for |error|.
_ANCHORS = np.array([[0, 0, 4], [87, 16, 110], [188, 55, 84], [249, 142, 9], [252, 255, 164]], dtype=float)


def colormap(values: np.ndarray, vmax: float) -> np.ndarray:
    """(H, W) errors → (H, W, 3) uint8; NaN (uncovered) is grey."""
    t = np.clip(np.nan_to_num(values, nan=0.0) / max(vmax, 1e-30), 0.0, 1.0) * (len(_ANCHORS) - 1)
    i = np.minimum(t.astype(int), len(_ANCHORS) - 2)
    f = (t - i)[..., None]
    rgb = _ANCHORS[i] * (1 - f) + _ANCHORS[i + 1] * f
    rgb[np.isnan(values)] = (60, 60, 60)
    return rgb.astype(np.uint8)


def refined(scene: Scene) -> Scene:
    """A copy of the scene with its built-in shapes tessellated 16× finer (the error maps' reference)."""
    fine = scene.copy()
    for node in fine.walk():
        if node.mesh is not None and node.mesh.shape is not None:
            node.mesh = retessellated(node.mesh, 2)
    return fine


def phong_is_the_reference(scene: Scene) -> bool:
    """No built-in shape to refine (a mesh file): the reference is Phong on the same mesh, so Phong's own
    error is 0 by construction, not a measurement; the sheet and the lines say so instead of a number."""
    return not any(node.mesh is not None and node.mesh.shape is not None for node in scene.walk())


def _median_frame_ms(scene, size, model, repeats=5) -> float:
    from renderer.gpu.offscreen_render import render_array

    return time_frames(lambda: render_array(scene, size, model=model), repeats, warmup=0)["median_ms"]


def _against(image: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, float]:
    """The error map and the RMSE (metrics' convention: the pixels both cover, not eroded)."""
    return metrics.error_map(image, reference), metrics.rmse(image, reference)


def panels(scene: Scene, size) -> dict:
    """Per model: image, error map vs the refined Phong reference, RMSE, edge report, frame time."""
    from renderer.gpu.offscreen_render import render_array
    from renderer.measure.flip import flip

    reference = render_array(refined(scene), size, model=ShadingModel.PHONG)
    out = {}
    for model in ShadingModel:
        img = render_array(scene, size, model=model)
        err, rmse = _against(img, reference)
        perceived = flip(to_8bit(reference), to_8bit(img))
        out[model] = {
            "itself": model is ShadingModel.PHONG and phong_is_the_reference(scene),
            "image": img,
            "error": err,
            "rmse": rmse,
            "flip": perceived.mean,
            "flip_map": perceived.magma,
            "edges": seeing.edge_visibility(scene, img),
            "ms": _median_frame_ms(scene, size, model),
        }
    return out


def _scale(err: np.ndarray) -> float:
    """The error maps' colour scale: the 99.5th percentile of the finite errors (a non-finite pixel,
    +Inf in the map, shows at the top of the scale without flattening the rest), 0 when none."""
    finite = err[np.isfinite(err)]
    return float(np.percentile(finite, 99.5)) if finite.size else 0.0


def _font(size):
    return ImageFont.load_default(size=size)


def _scale_bar(width: int, vmax: float) -> Image.Image:
    bar = Image.new("RGB", (width, 34), (255, 255, 255))
    ramp = colormap(np.tile(np.linspace(0, vmax, width - 20), (10, 1)), vmax)
    bar.paste(Image.fromarray(ramp), (10, 4))
    d = ImageDraw.Draw(bar)
    font = _font(11)
    d.text((10, 16), "0", fill=(0, 0, 0), font=font)
    d.text((width - 10, 16), f"{vmax:.2g} (max |error|, linear RGB)", fill=(0, 0, 0), font=font, anchor="ra")
    return bar


def contact_sheet_image(
    scene: Scene,
    size,
    zoom: tuple[int, int, int, int] | None = None,
    profile: tuple[float, float, float, float] | None = None,
):
    """(the sheet as a Pillow image, the panel data), with each model's ``"profile"`` along ``profile``
    (x0, y0, x1, y1 in panel pixels) when given: the line drawn on each image, the plot under the sheet."""
    data = panels(scene, size)
    w, h = size
    if profile is not None:
        from renderer.measure.profile import luminance_profile
        from renderer.measure.seeing import screen_edges

        edges = screen_edges(scene, size)
        for d in data.values():
            d["profile"] = luminance_profile(scene, d["image"], profile[:2], profile[2:], edges=edges)
    vmax = max(_scale(d["error"]) for d in data.values()) or 1e-6
    title_h, pad = 50, 6
    rows = 4 if zoom else 3
    plot_h = 220 if profile is not None else 0
    sheet = Image.new("RGB", (3 * w + 4 * pad, rows * (h + title_h) + 40 + pad + plot_h), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    font = _font(12)
    for i, (model, d) in enumerate(data.items()):
        x = pad + i * (w + pad)
        e = d["edges"].summary()
        label = f"{model.title}: {model.caption}"
        if d["itself"]:
            title = f"reference: Phong itself, {d['ms']:.1f} ms"
        else:
            title = f"RMSE {d['rmse']:.2e}, FLIP {d['flip']:.3f}, {d['ms']:.1f} ms"
        sub = f"edges: jump {e['intensity_jump']['mean']:.1e}, gradient jump {e['gradient_jump']['mean']:.1e}"
        draw.text((x, 2), label, fill=(0, 0, 0), font=_font(13))
        draw.text((x, 19), title, fill=(0, 0, 0), font=font)
        draw.text((x, 34), sub, fill=(70, 70, 70), font=_font(11))
        image = Image.fromarray(to_8bit(d["image"]))
        if profile is not None:
            line = ImageDraw.Draw(image)
            line.line(list(profile), fill=(0, 0, 0), width=3)
            line.line(list(profile), fill=(255, 230, 40), width=1)
        sheet.paste(image, (x, title_h))
        caption = "the reference (0 everywhere)" if d["itself"] else f"|{model.value} - reference|"
        draw.text((x, title_h + h + 4), caption, fill=(0, 0, 0), font=font)
        sheet.paste(Image.fromarray(colormap(d["error"], vmax)), (x, 2 * title_h + h))
        flip_caption = "the reference (FLIP 0)" if d["itself"] else f"FLIP {model.value} vs reference, 67 ppd"
        draw.text((x, 2 * (title_h + h) + 4), flip_caption, fill=(0, 0, 0), font=font)
        sheet.paste(Image.fromarray(d["flip_map"]), (x, 3 * title_h + 2 * h))
        if zoom:
            zx, zy, zw, zh = zoom
            crop = Image.fromarray(to_8bit(d["image"])).crop((zx, zy, zx + zw, zy + zh))
            k = max(1, min(w // max(zw, 1), h // max(zh, 1)))
            draw.text((x, 3 * (title_h + h) + 4), f"zoom x{k} at {zx},{zy}", fill=(0, 0, 0), font=font)
            sheet.paste(crop.resize((zw * k, zh * k), Image.NEAREST), (x, 4 * title_h + 3 * h))
    sheet.paste(_scale_bar(min(3 * w, 420), vmax), (pad, rows * (h + title_h) + 4))
    if profile is not None:
        from renderer.measure.profile_plot import profile_plot

        plot = profile_plot({m.value: d["profile"] for m, d in data.items()}, (3 * w + 2 * pad, plot_h))
        plot_image = Image.fromarray(plot, "RGBA")
        sheet.paste(plot_image, (pad, rows * (h + title_h) + 40), plot_image)
    return sheet, data


def single_error_map(image: np.ndarray, scene: Scene, size, path: Path, msaa: int = 1) -> float:
    """Write |image − reference| with a scale bar to ``path``; returns the RMSE."""
    out, rmse = error_map_image(image, scene, size, msaa)
    writer.write_file(path, pil_writer(out, path))
    return rmse


def error_map_image(image: np.ndarray, scene: Scene, size, msaa: int = 1):
    """(|image − reference| with a scale bar as a Pillow image, RMSE); the reference is drawn with the
    same MSAA, so edges compare like with like."""
    from renderer.gpu.offscreen_render import render_array

    reference = render_array(refined(scene), size, model=ShadingModel.PHONG, msaa=msaa)
    err, rmse = _against(image, reference)
    vmax = _scale(err) or 1e-6
    w, h = size
    out = Image.new("RGB", (w, h + 34), (255, 255, 255))
    out.paste(Image.fromarray(colormap(err, vmax or 1e-6)), (0, 0))
    out.paste(_scale_bar(w, vmax or 1e-6), (0, h))
    return out, rmse


def format_panels(data: dict) -> list[str]:
    """``shade compare``'s lines: per model the RMSE, mean FLIP, edge visibility and frame time."""
    lines = []
    for model, d in data.items():
        e = d["edges"].summary()
        rmse = (
            "the reference (Phong itself)"
            if d.get("itself")
            else f"RMSE {d['rmse']:.2e}  FLIP {d['flip']:.4f}"
        )
        lines.append(
            f"{model.value:<8} {rmse}  edges {e['edges']:>4}: "
            f"intensity jump mean {e['intensity_jump']['mean']:.2e} p95 {e['intensity_jump']['p95']:.2e}, "
            f"gradient jump mean {e['gradient_jump']['mean']:.2e} p95 {e['gradient_jump']['p95']:.2e}  "
            f"{d['ms']:.1f} ms"
        )
    return lines
