"""Materials of the local illumination model, and the closed set of shading models."""

from dataclasses import dataclass
from enum import StrEnum

from renderer.errors import ShadeError
from renderer.scene import checks
from renderer.scene.textures import Texture
from renderer.scene.versions import Tracked


class ShadingModel(StrEnum):
    """Where the one lighting equation is evaluated."""

    FLAT = "flat"  # once per triangle: geometric normal, L and V at the centroid
    GOURAUD = "gouraud"  # per vertex, colour interpolated
    PHONG = "phong"  # per fragment, normal interpolated and renormalized

    @property
    def title(self) -> str:
        """The model's name as a label shows it: "Flat", "Gouraud", "Phong"."""
        return self.value.capitalize()

    @property
    def caption(self) -> str:
        """One line of what the model computes where (the labels of the demo and the compare sheet)."""
        return CAPTIONS[self]


CAPTIONS = {
    ShadingModel.FLAT: "per triangle, centroid",
    ShadingModel.GOURAUD: "per vertex, colours interpolated",
    ShadingModel.PHONG: "per fragment, normals interpolated",
}


class Interpolation(StrEnum):
    """How Gouraud's vertex colours are interpolated across a triangle."""

    PERSPECTIVE = "perspective"  # perspective-correct (WebGPU's default)
    LINEAR = "linear"  # screen-space, as the course's incremental scanline algorithm


@dataclass
class Material(Tracked):
    KIND = "material"

    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ke
    ambient: tuple[float, float, float] = (1.0, 1.0, 1.0)  # ka
    diffuse: tuple[float, float, float] = (0.7, 0.3, 0.2)  # kd
    specular: tuple[float, float, float] = (0.5, 0.5, 0.5)  # ks
    shininess: float = 32.0  # n; 0 means max(N·H, 0)^0 = 1 (0⁰ defined as 1)
    # T: multiplies ka and kd (never ke or ks), sampled per fragment; needs the mesh's texture coordinates.
    texture: Texture | None = None


def as_enum(kind, value, what: str):
    """An enum member from itself or its value in any case ("Phong", "FLAT"); None stays None; anything
    else is a one-line ShadeError listing the choices (strings work wherever the enums do)."""
    if value is None or isinstance(value, kind):
        return value
    try:
        return kind(str(value).lower())
    except ValueError:
        raise ShadeError(f"{what}: {checks.not_one_of(value, (m.value for m in kind))}") from None
