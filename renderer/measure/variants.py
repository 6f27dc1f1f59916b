"""The shading variants the accuracy sweep and the error budget compare: a model with its interpolation
(the shader variant's other axes, texturing and outputs, do not change the colour compared). Tables name
a variant (``gouraud-linear``); this is the one place a name is made or read."""

from dataclasses import dataclass

from renderer.errors import ShadeError
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.shading.variants import MODELS


@dataclass(frozen=True)
class Variant:
    model: ShadingModel
    interpolation: Interpolation = Interpolation.PERSPECTIVE  # only Gouraud's differs

    @property
    def name(self) -> str:
        return self.model.value + ("-linear" if self.interpolation is Interpolation.LINEAR else "")


# Each model with each interpolation it has (renderer/shading/variants.py: only Gouraud has two).
VARIANTS: dict[str, Variant] = {
    v.name: v for v in (Variant(m, i) for m in ShadingModel for i in MODELS[m].interpolations)
}


def variant(name: str) -> Variant:
    """The variant a table names; a one-line error for a name no sweep writes."""
    try:
        return VARIANTS[name]
    except KeyError:
        raise ShadeError(f"unknown variant {name!r}; one of {', '.join(VARIANTS)}") from None
