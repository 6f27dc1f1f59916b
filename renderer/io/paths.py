"""Input paths and the one way an input file is read (``read_input``).

Paths are resolved once, with one-line errors for a NUL byte, a symbolic link loop or an over-long name,
and confined to a folder when asked (``--confine``). Every file shade reads — a scene file, the meshes
and textures it names, a mesh file, the MTL libraries and textures an OBJ names, a glTF's buffers and
images, a batch job file and manifest — is read by ``read_input``: a regular file only (a FIFO, a device,
a folder or a socket is refused from its ``stat``, and the open is non-blocking, so nothing can hang on
it), of bounded size, confined on the open descriptor, and noted with its SHA-256 in every active
``recording()`` (what a batch job's digest is made of, and what an output must never replace).

A scene file (or mesh file) is trusted like a script: without a confinement, the paths it names may
point anywhere the user can read. ``confine`` is for services that render files they did not write:
every path a file names must then resolve (symbolic links followed) inside that folder.
"""

import errno
import hashlib
import os
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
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


class OutsideConfinement(ShadeError):
    """A path that resolves outside the active ``--confine`` folder: always an error, never a note."""


def confinement_root() -> Path | None:
    """The active confinement folder, or None."""
    return _confine.get()


def check_confined(path: Path, text) -> None:
    """Raise when a confinement is active and the resolved ``path`` lies outside it."""
    root = _confine.get()
    if root is not None and not Path(path).is_relative_to(root):
        raise OutsideConfinement(f"{short(text)}: resolves to {short(path)}, outside --confine {short(root)}")


def named_file(folder: Path, name: str, inside: bool = False) -> Path:
    """The file that ``name``, written inside a mesh file (an OBJ's ``mtllib``, an MTL's ``map_Kd``, a
    glTF URI), means: ``folder / name``; when that does not exist, its last component in ``folder``
    (exporters write the absolute paths of the machine they ran on), as trimesh looks for it.

    ``inside`` (a glTF's URIs): the file must resolve, links followed, inside ``folder``; a URI with a
    scheme (``file://``, ``http://``) is refused, and one leading outside is looked for by its last
    component only."""
    text = name.strip()
    if inside and "://" in text:
        raise ShadeError(f"{show(text)}: a URI with a scheme; a glTF's files are read from its own folder")
    first = Path(folder) / text
    if "\0" in text:
        return first  # read_input says what is wrong with it
    last = Path(folder) / Path(text.replace("\\", "/")).name
    try:
        if inside and not _within(first, folder):
            if os.path.lexists(last) and _within(last, folder):
                return last
            raise ShadeError(f"{short(text)}: leads outside the glTF file's folder {short(folder)}")
        if os.path.lexists(first) or not os.path.lexists(last):
            return first
    except (OSError, ValueError, RuntimeError):
        return first
    return last


def _within(path: Path, folder: Path) -> bool:
    return Path(path).resolve().is_relative_to(Path(folder).resolve())


def resolve_input(value, base: Path, confine: Path | None = None, check: bool = True) -> Path:
    """``base / value`` made absolute with links followed; checked against ``confine`` (or, with
    ``check``, the active ``confinement``)."""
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
    elif check:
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


# --- reading: the one way an input file is opened -----------------------------------------------------

MAX_INPUT_BYTES = 2 * 2**30  # a mesh, buffer or scene file; beyond this, refuse rather than fill memory
_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def not_regular(mode: int) -> str | None:
    """What a non-regular file is (for the error line), or None for a regular file."""
    for test, what in _KINDS:
        if test(mode):
            return what
    return None if stat.S_ISREG(mode) else "not a regular file"


@dataclass
class Reads:
    """The files read while a ``recording()`` is active: absolute path → SHA-256 of the bytes read
    (``None``: the file was looked for and did not exist; ``CHANGED``: read twice with different bytes)."""

    files: dict[str, str | None] = field(default_factory=dict)
    identities: set[tuple[int, int]] = field(default_factory=set)  # (st_dev, st_ino) of each one

    def add(self, path: str, digest: str | None, identity: tuple[int, int] | None = None) -> None:
        old = self.files.get(path, digest)
        self.files[path] = digest if old == digest else CHANGED
        if identity is not None:
            self.identities.add(identity)

    def merge(self, other: "Reads") -> None:
        for path, digest in other.files.items():
            self.add(path, digest)
        self.identities |= other.identities


CHANGED = "changed while it was being read"
_recordings: ContextVar[tuple[Reads, ...]] = ContextVar("shade_reads", default=())


@contextmanager
def recording() -> Iterator[Reads]:
    """Record every file ``read_input`` reads (or looks for) while active; nests."""
    reads = Reads()
    token = _recordings.set((*_recordings.get(), reads))
    try:
        yield reads
    finally:
        _recordings.reset(token)


def replay(reads: Reads) -> None:
    """Record ``reads`` again (a cached load that read them earlier)."""
    for active in _recordings.get():
        active.merge(reads)


def inputs_read() -> set[tuple[int, int]]:
    """The (device, inode) of every file the active recordings read: outputs must not replace them."""
    out: set[tuple[int, int]] = set()
    for active in _recordings.get():
        out |= active.identities
    return out


def _record(path: str, digest: str | None, identity=None) -> None:
    for active in _recordings.get():
        active.add(path, digest, identity)


def _fd_path(fd: int, path: Path) -> Path:
    """Where the open descriptor really is (links resolved by the kernel at open time)."""
    try:
        return Path(os.readlink(f"/proc/self/fd/{fd}"))
    except OSError:  # no /proc: the name resolved now, accepted only if it is still the same file
        real = Path(os.path.realpath(path))
        if not os.path.samestat(os.stat(real), os.fstat(fd)):
            raise ShadeError(f"{short(path)}: changed while it was being opened") from None
        return real


_OUTSIDE = "outside the confinement"


class _Failure(Exception):
    def __init__(self, marker: str | None, message: str):
        super().__init__(message)
        self.marker, self.message = marker, message


def read_input(
    value,
    base: Path | None = None,
    *,
    what: str = "file",
    confined: bool = True,
    limit: int = MAX_INPUT_BYTES,
    empty_ok: bool = False,
) -> bytes:
    """The bytes of an input file: the one way shade opens a file it reads (scene files, meshes, MTLs,
    textures, glTF buffers and images, job files, manifests).

    ``base / value`` must be a regular file (a FIFO, device, socket or folder is refused from its
    ``stat``, before it is opened, and again on the open descriptor, which is opened non-blocking so a
    FIFO swapped in meanwhile cannot hang), not empty, of at most ``limit`` bytes; and, when a
    ``confinement`` is active and ``confined`` (a path a file names, not one the user typed), inside the
    confinement, checked on the open descriptor itself, so a link changed after the check cannot
    redirect it. What was found (the bytes' SHA-256, or why there were none) goes into every active
    ``recording()``, so a batch's digest covers every file a job looked at."""
    text = os.fspath(value)
    path = resolve_input(text, Path.cwd() if base is None else base, check=confined)
    try:
        data, identity = _attempt(path, text, what, limit, confined, empty_ok)
    except _Failure as failure:
        _record(str(path), failure.marker)
        kind = OutsideConfinement if failure.marker == _OUTSIDE else ShadeError
        raise kind(failure.message) from None
    _record(str(path), hashlib.sha256(data).hexdigest(), identity)
    return data


def file_state(path: str, limit: int = MAX_INPUT_BYTES) -> str | None:
    """What ``read_input`` would record for ``path`` now: its SHA-256, None when it does not exist, or a
    marker saying why it cannot be read; never blocks (a FIFO or device is judged by its ``stat``)."""
    try:
        data, _ = _attempt(Path(path), str(path), "file", limit, False, True)
    except _Failure as failure:
        return failure.marker
    return hashlib.sha256(data).hexdigest()


def _attempt(
    path: Path, text: str, what: str, limit: int, confined: bool, empty_ok: bool = False
) -> tuple[bytes, tuple]:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise _Failure(None, f"{short(text)}: no such {what}") from None
    except OSError as exc:
        raise _Failure(
            f"unreadable: {exc.strerror}", f"{short(text)}: cannot read ({exc.strerror or exc})"
        ) from None
    kind = not_regular(st.st_mode)
    if kind:
        raise _Failure(f"not a regular file: {kind}", f"{short(text)}: is {kind}, not a regular file")
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except OSError as exc:
        raise _Failure(
            f"unreadable: {exc.strerror}", f"{short(text)}: cannot read ({exc.strerror or exc})"
        ) from None
    try:
        return _read_open(fd, path, text, what, limit, confined, empty_ok)
    finally:
        os.close(fd)


def _read_open(fd: int, path: Path, text: str, what: str, limit: int, confined: bool, empty_ok: bool):
    st = os.fstat(fd)
    kind = not_regular(st.st_mode)
    if kind:  # swapped for something else between the stat and the open
        raise _Failure(f"not a regular file: {kind}", f"{short(text)}: is {kind}, not a regular file")
    if confined and _confine.get() is not None:
        try:
            check_confined(_fd_path(fd, path), text)
        except ShadeError as exc:
            raise _Failure(_OUTSIDE, str(exc)) from None
    if st.st_size > limit:
        raise _Failure(
            f"too large: {st.st_size}",
            f"{short(text)}: {what} is {st.st_size / 2**20:,.1f} MiB; at most {limit / 2**20:,.0f} MiB "
            "are read",
        )
    chunks, total = [], 0
    try:
        while chunk := os.read(fd, min(1 << 24, limit + 1 - total)):
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise _Failure(
                    "too large", f"{short(text)}: {what} grew past {limit / 2**20:,.0f} MiB while read"
                )
    except OSError as exc:
        raise _Failure(
            f"unreadable: {exc.strerror}", f"{short(text)}: cannot read ({exc.strerror or exc})"
        ) from None
    if not chunks and not empty_ok:
        raise _Failure(hashlib.sha256(b"").hexdigest(), f"{short(text)}: {what} is empty")
    return b"".join(chunks), (st.st_dev, st.st_ino)


def read_text_input(value, base: Path | None = None, **options) -> str:
    """``read_input`` decoded as UTF-8 text, one line when it is not."""
    data = read_input(value, base, **options)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ShadeError(f"{short(os.fspath(value))}: not a UTF-8 text file") from None
