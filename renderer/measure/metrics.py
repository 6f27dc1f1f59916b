"""Image error metrics: the one definition of RMSE (and its companions) every report uses.

The convention, everywhere (`shade bench accuracy`, `shade compare`, `render --error-map`, `shade stress`):

- Errors are over linear RGB (alpha is coverage, not colour), in float64, on float readback.
- The pixels compared are a mask. By default: those both images cover (alpha > 0; without MSAA alpha is
  exactly 0 or 1). ``erode=True`` also drops every pixel with an uncovered neighbour, and the image
  border, so silhouette pixels (where two rasterizations disagree on coverage) are left out; coverage
  disagreement is then counted apart (``coverage_mismatch``). A caller may pass its own mask, e.g. the
  reference's coverage alone, so that pixels an image *fails* to cover count as errors.
- RMSE = sqrt(mean over masked pixels and the three channels of (image − reference)²).
- A non-finite value (NaN or ±Inf) in a compared pixel makes its error +Inf: it is as wrong as can be,
  and no mean or maximum can hide it.
- An empty mask gives +Inf too (nothing matched: no report may read that as "no error").
"""

import math

import numpy as np

EMPTY = math.inf  # the value of every metric over an empty mask


def covered(image: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels the image covers at all (alpha > 0)."""
    return image[..., 3] > 0


def erode(mask: np.ndarray) -> np.ndarray:
    """``mask`` less every pixel with a pixel outside it among its 8 neighbours, and less the border."""
    out = mask.copy()
    out[0, :] = out[-1, :] = out[:, 0] = out[:, -1] = False
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            out &= np.roll(np.roll(mask, dy, 0), dx, 1)
    return out


def common_mask(image: np.ndarray, reference: np.ndarray, eroded: bool = False) -> np.ndarray:
    """Pixels both images cover, eroded by one pixel when ``eroded``."""
    both = covered(image) & covered(reference)
    return erode(both) if eroded else both


def differences(
    image: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None, eroded: bool = False
) -> np.ndarray:
    """(n, 3) float64 |image − reference| over the masked pixels; non-finite differences are +Inf."""
    if mask is None:
        mask = common_mask(image, reference, eroded)
    elif eroded:
        mask = erode(mask)
    d = np.abs(image[..., :3].astype(np.float64) - reference[..., :3].astype(np.float64))[mask]
    return np.where(np.isfinite(d), d, np.inf)


def rmse(
    image: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None, eroded: bool = False
) -> float:
    """The RMSE of the module docstring: +Inf over an empty mask or where a compared value is not finite."""
    d = differences(image, reference, mask, eroded)
    return float(np.sqrt(np.mean(d**2))) if d.size else EMPTY


def max_error(
    image: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None, eroded: bool = False
) -> float:
    """The largest per-channel |image − reference| over the mask; +Inf when empty or not finite."""
    d = differences(image, reference, mask, eroded)
    return float(d.max()) if d.size else EMPTY


def everywhere(image: np.ndarray) -> np.ndarray:
    """A mask of every pixel: coverage differences then count as colour errors (background vs surface)."""
    return np.ones(image.shape[:2], dtype=bool)


def error_stats(
    image: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None, eroded: bool = False
) -> dict:
    """rmse, max_error, p99 (of per-channel |difference|), psnr_db (peak 1.0) and the pixel count."""
    d = differences(image, reference, mask, eroded)
    if not d.size:
        return {"rmse": EMPTY, "max_error": EMPTY, "p99": EMPTY, "psnr_db": -EMPTY, "pixels": 0}
    e = float(np.sqrt(np.mean(d**2)))
    return {
        "rmse": e,
        "max_error": float(d.max()),
        "p99": float(np.percentile(d, 99)),
        "psnr_db": 20.0 * math.log10(1.0 / e) if e > 0 else math.inf,
        "pixels": len(d),
    }


def error_map(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(H, W) float64: per pixel the largest |image − reference| over RGB where both cover; NaN elsewhere
    (NaN marks "not compared" in the map; a non-finite compared value shows as +Inf)."""
    d = np.abs(image[..., :3].astype(np.float64) - reference[..., :3]).max(axis=-1)
    return np.where(common_mask(image, reference), np.where(np.isfinite(d), d, np.inf), np.nan)


def nonfinite_pixels(*images: np.ndarray) -> int:
    """How many pixels, over all ``images``, hold a NaN or ±Inf in any channel."""
    return int(sum((~np.isfinite(im)).any(axis=-1).sum() for im in images))
