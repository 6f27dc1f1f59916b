"""Light sources and the scene's ambient term, as plain data."""

from dataclasses import dataclass


@dataclass
class PointLight:
    position: tuple[float, float, float]
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)  # Is
    # fatt = min(1, 1 / (c0 + c1·d + c2·d²)), Foley's attenuation.
    attenuation: tuple[float, float, float] = (1.0, 0.0, 0.0)


@dataclass
class DirectionalLight:
    direction: tuple[float, float, float]  # the direction light travels in; L = −normalize(direction)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)


Light = PointLight | DirectionalLight

# The GPU uniform block holds this many lights; a scene with more is rejected at load.
MAX_LIGHTS = 8
