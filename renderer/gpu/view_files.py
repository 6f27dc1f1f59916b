"""``shade.render(scene, size, views=cameras, out="frames/{i:05d}.png")``: many views streamed to image
files, each the file ``shade render`` writes for that camera, byte for byte.

The frames come from the multi-view path (renderer/gpu/views.py: many views per submit into the 8-bit
display target) and go to a small pool of PNG threads (``image_io.PngWriter``: zlib releases the GIL),
at most two frames per thread waiting, so memory stays flat however many views. Each file is its own
all-or-nothing output through the one writer (renderer/io/writer.py): a run that fails or is
interrupted leaves whole earlier files and no temporaries. Every name is checked before any work when
the views are a sequence (as each camera is taken for an iterator): a pattern without ``{i}``, a field
other than ``i``, a suffix that is no 8-bit image format, a NUL byte, a missing or unwritable folder, a
folder where a file would go, and two views naming one file are one-line ``ShadeError``s.
"""

import os
import string
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

from renderer.errors import ShadeError
from renderer.scene import checks
from renderer.scene.scene import Scene


def check_out(out, views, names: list[str], dtype: str) -> None:
    """What ``out=`` may be combined with, refused in one line before any work."""
    if views is None:
        raise ShadeError(
            "out= writes one file per camera of views=; for one frame: shade.save(path, render(...))"
        )
    if names != ["color"]:
        raise ShadeError(
            "out= writes the colour image; for depth, normals or ids: render(..., views=) and shade.save"
        )
    if dtype != "float32":
        raise ShadeError(
            "out= writes the display image (as shade render's PNG); dtype is for returned arrays"
        )
    if isinstance(out, str | os.PathLike):
        _pattern(out)
    elif not isinstance(out, list | tuple):
        raise ShadeError(
            "out: expected a pattern such as 'frames/{i:05d}.png' or a list of paths, got "
            f"{type(out).__name__}"
        )
    elif isinstance(views, Sequence) and len(out) != len(views):
        raise ShadeError(f"out: {len(out)} path(s) for {len(views)} views: give one path per view")


def _pattern(out) -> str:
    """The pattern's text, checked: only ``{i}`` fields (any integer format), at least one."""
    try:
        text = os.fspath(out)
    except TypeError:  # a PathLike whose __fspath__ returns bytes
        raise ShadeError(f"out: expected a str or pathlib.Path, got {type(out).__name__}") from None
    if not isinstance(text, str):
        raise ShadeError(f"out: expected a str or pathlib.Path, got {type(text).__name__}")
    try:
        fields = [f for _, f, _, _ in string.Formatter().parse(text) if f is not None]
        if not fields:
            raise ShadeError(
                f"out: {checks.short(text)} has no {{i}}: every view would write one file "
                "(e.g. 'frames/{i:05d}.png', or give one path per view)"
            )
        if any(f != "i" for f in fields):
            bad = next(f for f in fields if f != "i")
            raise ShadeError(
                f"out: {checks.short(text)}: the only field is {{i}} (the view's index), got {{{bad}}}"
            )
        text.format(i=0)
    except ShadeError:
        raise
    except (ValueError, TypeError, IndexError, KeyError) as exc:
        raise ShadeError(f"out: {checks.short(text)} is not a pattern for {{i}} ({exc})") from None
    return text


def _names(out) -> Iterator[Path]:
    """The path of view 0, 1, …: the pattern formatted, or the list's entries (each a str or Path)."""
    if isinstance(out, str | os.PathLike):
        text = _pattern(out)
        i = 0
        while True:
            yield Path(text.format(i=i))
            i += 1
    for i, path in enumerate(out):
        if not isinstance(path, str | os.PathLike):
            raise ShadeError(f"out[{i}]: expected a str or pathlib.Path, got {type(path).__name__}")
        yield Path(path)


class _Checker:
    """Each destination checked once before its frame is drawn: the writer's checks (folder there and
    writable), a NUL byte, an 8-bit image suffix, no folder at the name, no two views on one file."""

    def __init__(self):
        self.seen: dict[str, int] = {}

    def __call__(self, i: int, path: Path) -> Path:
        from renderer.io import image_io, writer
        from renderer.io.paths import show

        text = os.fspath(path)
        if "\0" in text:
            raise ShadeError(f"out: view {i}: {show(text)}: a path cannot contain a NUL byte")
        suffix = image_io.suffix_of(path)
        if suffix not in image_io.PIL_FORMATS:
            raise ShadeError(
                f"{checks.short(text)}: view {i} is written as an 8-bit image: "
                f"{', '.join(image_io.PIL_FORMATS)} (for float arrays: render(..., views=) and shade.save)"
            )
        folder = os.path.dirname(os.path.abspath(text)) or "/"
        try:
            writer.check_output(path)  # its folder, and a name the file system takes
            if os.path.isdir(text):
                raise ShadeError(f"{checks.short(text)}: view {i}: is a folder, not a file name")
            key = os.path.join(os.path.realpath(folder), os.path.basename(text))
        except (OSError, ValueError) as exc:  # a name too long for the file system, say
            raise ShadeError(f"{checks.short(text)}: view {i}: {checks.short(exc)}") from None
        if key in self.seen:
            raise ShadeError(f"out: views {self.seen[key]} and {i} both write {checks.short(text)}")
        self.seen[key] = i
        return path


def _paired(scene: Scene, views, out) -> Iterator[tuple[Scene, Path]]:
    """(scene for each camera, its path), lazily; for a sequence of views every path is checked first."""
    from renderer.gpu.views import _scenes_for

    check = _Checker()
    known = len(views) if isinstance(views, Sequence) else None
    if known == 0:
        raise ShadeError("views is empty: give at least one camera")
    names = _names(out)
    if known is not None:
        paths = [check(i, p) for i, p in zip(range(known), names, strict=False)]  # a pattern never ends
        return zip(_scenes_for(scene, views), paths, strict=True)

    def lazily():
        taken = 0
        for taken, s in enumerate(_scenes_for(scene, views), 1):
            path = next(names, None)
            if path is None:
                raise ShadeError(f"out: {len(out)} path(s), but views has more cameras")
            yield s, check(taken - 1, path)
        if taken == 0:
            raise ShadeError("views is empty: give at least one camera")
        if not isinstance(out, str | os.PathLike) and taken != len(out):
            raise ShadeError(f"out: {len(out)} path(s) for {taken} views: give one path per view")

    return lazily()


def render_files(
    scene: Scene, size: tuple[int, int], views, out, model, interpolation, msaa: int
) -> list[Path]:
    """Draw each camera of ``views`` and write it to its path (``out``); returns the paths in order.
    Many views per submit on the hardware path without MSAA; otherwise view by view through the one-view
    display path (the same bytes by construction)."""
    from renderer.gpu.offscreen import non_finite_pixels
    from renderer.gpu.offscreen_render import render_display
    from renderer.gpu.views import render_views
    from renderer.io import writer
    from renderer.io.image_io import PNG_WORKERS, PngWriter

    pairs = _paired(scene, views, out)
    written: list[Path] = []

    def scenes() -> Iterator[Scene]:
        for s, path in pairs:
            written.append(path)  # in step with the frames: the generator runs one batch ahead at most
            yield s

    if msaa == 1 and scene.rasterizer == "hardware":
        frames: Iterable = render_views(scenes(), size, model, interpolation, display=True)
    else:
        frames = (render_display(s, size, model, interpolation, msaa, check=False) for s in scenes())
    with writer.signal_cleanup(), PngWriter(True, PNG_WORKERS) as pool:
        for i, image in enumerate(frames):
            if bad := non_finite_pixels(image):
                raise ShadeError(f"view {i}: the rendered image has {bad} non-finite pixels; not written")
            pool.write(written[i], image)
    return written
