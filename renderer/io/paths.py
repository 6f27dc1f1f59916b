"""Input paths a scene file names (meshes, and textures later): resolved once, with one-line errors for
a NUL byte, a symbolic link loop or an over-long name, and confined to a folder when asked (``--confine``).

A scene file is trusted like a script: without a confinement, the paths it names may point anywhere the
user can read. ``confine`` is for services that render scene files they did not write: every path must
then resolve (symbolic links followed) inside that folder.
"""

import errno
import os
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

from renderer.errors import ShadeError


def show(value, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters, for error lines that echo what they were given."""
    text = repr(value) if not isinstance(value, str | os.PathLike) else repr(os.fspath(value))
    return text if len(text) <= limit else f"{text[: limit - 12]}…({len(text):,} chars)"


def short(path, limit: int = 120) -> str:
    """A path as text for an error line, cut in the middle when longer than ``limit``."""
    text = os.fspath(path) if isinstance(path, os.PathLike) else str(path)
    return text if len(text) <= limit else f"{text[: limit - 40]}…{text[-30:]}"


# The --confine folder while an input loads, so paths found inside files (an MTL's textures) obey it too.
_confine: ContextVar[Path | None] = ContextVar("shade_confine", default=None)


@contextmanager
def confinement(root: Path | None) -> Iterator[None]:
    """Every path resolved while this is active must lie inside ``root`` (None: no confinement)."""
    token = _confine.set(root)
    try:
        yield
    finally:
        _confine.reset(token)


def check_confined(path: Path, text) -> None:
    """Raise when a confinement is active and the resolved ``path`` lies outside it."""
    root = _confine.get()
    if root is not None and not Path(path).is_relative_to(root):
        raise ShadeError(f"{short(text)}: resolves to {short(path)}, outside --confine {short(root)}")


def resolve_input(value, base: Path, confine: Path | None = None) -> Path:
    """``base / value`` made absolute with links followed; checked against ``confine`` (or the active
    ``confinement``) when given."""
    text = os.fspath(value)
    if "\0" in text:
        raise ShadeError(f"{show(text)}: a path cannot contain a NUL byte")
    try:
        path = (Path(base) / text).resolve()
    except RuntimeError:  # Python 3.11 reports a link loop this way
        raise ShadeError(f"{short(text)}: symbolic link loop") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ShadeError(f"{short(text)}: symbolic link loop") from None
        raise ShadeError(f"{short(text)}: {exc.strerror or exc}") from None
    if confine is not None:
        with confinement(confined_root(confine)):
            check_confined(path, text)
    else:
        check_confined(path, text)
    return path


def confined_root(confine: Path) -> Path:
    root = Path(confine)
    if "\0" in os.fspath(root):
        raise ShadeError("--confine: a path cannot contain a NUL byte")
    try:
        root = root.resolve(strict=True)
    except (OSError, RuntimeError):
        raise ShadeError(f"--confine {short(confine)}: no such folder") from None
    if not root.is_dir():
        raise ShadeError(f"--confine {short(confine)}: not a folder")
    return root
