"""What each output kind of a frame is, in one table: its name and aliases, the array the API returns,
the GPU target it is drawn into and read from, the files it may be written as, and the names the command
line and batch jobs give it. Every part that handles outputs reads this table (the API's names and
array checks, ``shade render``'s options and folder names, a batch job's kinds and default names, the
suffix checks of image_io, the GPU's extra targets and readbacks), so a new kind is a row here, its
value in wgsl/outputs.wgsl, and how a file stores it.

No GPU here (the formats are WebGPU's names, as text): the table sits in ``io/`` so that the GPU side,
the API and the applications all read it.
"""

from dataclasses import dataclass

# 8-bit image formats Pillow writes (renderer/io/image_io.py PIL_FORMATS holds their save options).
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".webp", ".tif", ".tiff", ".bmp")


@dataclass(frozen=True)
class OutputKind:
    """One kind of per-pixel output of a frame."""

    name: str  # the API's name (render(outputs=...), save(kind=...)) and a batch job's
    label: str  # what a file of it is called in help texts: "depth map"
    doc: str  # what the array holds
    ndim: int  # the API array's dimensions: (H, W) or (H, W, channels)
    channels: int | None  # None for (H, W)
    dtype: str  # the API array's dtype
    suffixes: tuple[str, ...]  # file types it may be written as, the default first
    aliases: tuple[str, ...] = ()  # other names the API accepts
    # Drawn in a target of its own beside the colour (WebGPU format, bytes per texel, channels read
    # back, clear value), at pixel centres: no MSAA. None: the colour target itself.
    gpu_format: str | None = None
    texel: int = 0
    read_channels: int = 0
    clear: tuple = (0.0, 0.0, 0.0, 0.0)

    @property
    def pixel_centres(self) -> bool:
        """Values at pixel centres, in a target of its own: drawn with msaa 1 only."""
        return self.gpu_format is not None

    @property
    def array_bytes(self) -> int:
        """Bytes per pixel of the returned array."""
        return (self.channels or 1) * 4

    @property
    def cli_option(self) -> str:
        """``shade render``'s option writing it (``--depth-out``); the colour is ``-o``/``--float-out``."""
        return f"--{self.name}-out"


KINDS = {
    k.name: k
    for k in (
        OutputKind(
            "color",
            "colour image",
            "float32 (H, W, 4), linear RGB before clamping, alpha = coverage",
            3,
            4,
            "float32",
            (".png", ".npy", ".exr", *IMAGE_SUFFIXES[1:]),
            aliases=("colour",),
        ),
        OutputKind(
            "depth",
            "depth map",
            "float32 (H, W), view-space distance along the viewing direction, 0 uncovered",
            2,
            None,
            "float32",
            (".npy", ".exr", ".png"),
            gpu_format="r32float",
            texel=4,
            read_channels=1,
        ),
        OutputKind(
            "normal",
            "normal map",
            "float32 (H, W, 3), the unit world-space normal each model shades with, 0 uncovered",
            3,
            3,
            "float32",
            (".npy", ".exr", ".png"),
            aliases=("normals",),
            gpu_format="rgba32float",
            texel=16,
            read_channels=4,
        ),
        OutputKind(
            "id",
            "node-id map",
            "int32 (H, W), the node's index in the scene's drawable order, -1 uncovered",
            2,
            None,
            "int32",
            (".npy", ".png"),
            aliases=("ids",),
            gpu_format="r32sint",
            texel=4,
            read_channels=1,
            clear=(-1, 0, 0, 0),
        ),
    )
}
NAMES = tuple(KINDS)  # color, depth, normal, id
ALIASES = {alias: k.name for k in KINDS.values() for alias in k.aliases}
# The kinds drawn in targets of their own beside the colour, in their @location order 1, 2, …
EXTRA = tuple(k for k in KINDS.values() if k.pixel_centres)
EXTRA_NAMES = tuple(k.name for k in EXTRA)
# The float colour as a file of its own (--float-out, a batch job's "float"): the colour array unclamped.
FLOAT_SUFFIXES = (".npy", ".exr")


def canonical(name: str) -> str | None:
    """The kind a name (or alias) means, None if none."""
    if not isinstance(name, str):
        return None
    name = ALIASES.get(name, name)
    return name if name in KINDS else None


def pixel_centre_kinds(names) -> list[str]:
    """Of ``names`` (kinds, or --x-out options, as a caller names them), those drawn at pixel centres."""
    out = []
    for n in names:
        kind = canonical(n.removeprefix("--").removesuffix("-out")) if isinstance(n, str) else None
        if kind is not None and KINDS[kind].pixel_centres:
            out.append(n)
    return out
