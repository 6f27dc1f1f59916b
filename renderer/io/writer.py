"""The one way shade writes a file: every output of every command goes through here.

Use it like this (a command with several outputs writes all of them or none)::

    from renderer.io.writer import OutputSet

    with OutputSet() as out:
        out.claim(args.output, "-o")               # optional: check a destination before long work
        ...                                        # render
        out.add(args.output, png_bytes, "-o")      # bytes, or a function that writes to a binary file
        out.add(args.float_out, lambda f: np.save(f, image), "--float-out")
    # leaving the block without an exception commits; an exception (or SIGINT/SIGTERM) leaves every
    # destination as it was and removes the temporary files

``write_file(path, content)`` is the one-output shorthand and ``check_output(path)`` the early check.
Inside ``with out.collect():`` every ``write_file`` (from any helper, e.g. ``image_io.save_color``) joins
the set ``out`` instead of committing on its own, so existing save functions become all-or-nothing.
``ByName(fn)`` is content for a library that insists on opening the file itself: ``fn(name)``.

What happens to a destination depends on what it is *now* (looked at again when writing):

- a regular file, or nothing yet: the content goes to a temporary file ``.NAME.XXXXXXXX.tmp`` in the
  destination's own folder, is flushed to disk (fsync), and is renamed over the name. A new file gets the
  mode a plain ``open()`` would give it (0666 less the umask); a replaced file keeps its mode (and, as root,
  its owner). All temporaries of a set are written before the first rename, so a failure while writing
  (disk full, an encoder error, a signal) changes no destination.
- a symbolic link: the link itself is replaced by the new file, in the link's folder; its target is never
  written to, and no file is made outside the folder the name is in (as ``sed -i`` and ``rsync`` do).
- a character device or a FIFO (``/dev/null``, a named pipe), and any name under ``/dev`` or ``/proc``
  (``/dev/stdout``, ``/dev/fd/3``): written to directly, in place, after the regular files' temporaries;
  never replaced, never created. ``/dev/stdout``, ``/dev/stderr`` and ``/dev/fd/N`` write to the process's
  own descriptor (so ``>>`` appends and a pipe gets the bytes). A FIFO nobody reads is an error, not a hang.
- a folder, a block device or a socket: refused, in one line.

Naming one file twice in a set is refused. Errors are ``ShadeError`` lines naming the destination (never
the temporary). While a set is open in the main thread (and for the whole of a ``shade`` command, which
wraps itself in ``signal_cleanup()``), SIGINT and SIGTERM remove the temporary files and end the process
with status 130 / 143; a signal arriving while a set renames is held until the renames are done.
"""

import _weakrefset
import errno
import io
import os
import signal
import stat
import sys
import tempfile
import threading
import weakref
from collections.abc import Callable
from contextlib import contextmanager, suppress
from contextvars import ContextVar
from pathlib import Path
from typing import BinaryIO

from renderer.errors import ShadeError


class ByName:
    """Content written by ``fn(file_name)`` (OpenEXR opens the file itself)."""

    def __init__(self, fn: Callable[[str], None]):
        self.fn = fn


Content = bytes | bytearray | memoryview | Callable[[BinaryIO], None] | ByName
_collecting: ContextVar["OutputSet | None"] = ContextVar("shade_output_set", default=None)

# Names under these folders are never replaced or created, only written to.
_SPECIAL_ROOTS = ("/dev/", "/proc/")
_FD_NAMES = {"/dev/stdout": 1, "/dev/stderr": 2}

_live: set[str] = set()  # temporary files not yet renamed or removed, for the signal handler
_lock = threading.Lock()


class Terminated(BaseException):
    """SIGTERM (or SIGHUP: the terminal went away) arrived: raised in the main thread so ``with`` blocks
    clean up; ``shade`` exits 128 + the signal's number (143, 129)."""

    @property
    def signum(self) -> int:
        return self.args[0] if self.args else signal.SIGTERM


def _short(path) -> str:
    text = str(path)
    return text if len(text) <= 120 else text[:80] + "…" + text[-30:]


def _oserror(path, exc: OSError, doing: str = "cannot write") -> ShadeError:
    reason = exc.strerror or str(exc)
    if exc.errno is None and _disk_full(path):  # numpy's fwrite says only "N requested and M written"
        reason = f"No space left on device: {reason}"
    return ShadeError(f"{_short(path)}: {doing} ({reason})")


def _disk_full(path) -> bool:
    try:
        st = os.statvfs(_folder(os.fspath(path)))
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < 1 << 20


# --- what a destination is --------------------------------------------------------------------------


def _fd_of(path: str) -> int | None:
    """The descriptor a /dev/stdout-like name stands for, or None."""
    absolute = os.path.abspath(path)
    if absolute in _FD_NAMES:
        return _FD_NAMES[absolute]
    for prefix in ("/dev/fd/", "/proc/self/fd/", f"/proc/{os.getpid()}/fd/"):
        if absolute.startswith(prefix) and absolute[len(prefix) :].isdigit():
            return int(absolute[len(prefix) :])
    return None


def kind_of(path) -> str:
    """'file' (replace or create by rename), 'direct' (write in place) or a ShadeError for the rest."""
    path = os.fspath(path)
    if "\0" in path:
        raise ShadeError(f"{_short(path)!r}: a file name cannot contain a NUL byte")
    if not path:
        raise ShadeError("empty output file name")
    absolute = os.path.abspath(path)
    special = absolute.startswith(_SPECIAL_ROOTS) or _fd_of(path) is not None
    try:
        st = os.stat(path)  # follows links: what would be written to
    except FileNotFoundError:
        if special:
            raise ShadeError(f"{_short(path)}: does not exist (nothing is made in /dev, /proc)") from None
        return "file"  # nothing there, or a dangling link (replaced by the file)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ShadeError(f"{_short(path)}: symbolic link loop") from None
        raise _oserror(path, exc, "cannot use as output") from None
    mode = st.st_mode
    if stat.S_ISDIR(mode):
        raise ShadeError(f"{_short(path)}: is a folder, not a file name")
    if stat.S_ISBLK(mode):
        raise ShadeError(f"{_short(path)}: is a block device; shade does not write to disks")
    if stat.S_ISSOCK(mode):
        raise ShadeError(f"{_short(path)}: is a socket; not a file shade can write")
    if special or stat.S_ISCHR(mode) or stat.S_ISFIFO(mode):
        return "direct"
    return "file"


def _folder(path: str) -> str:
    # The folder the *name* is in: a symbolic link is replaced where it is, never followed elsewhere.
    return os.path.dirname(os.path.abspath(path)) or "/"


def check_output(path) -> Path:
    """Fail now (before long work) if ``path`` cannot be written; returns it as a Path."""
    path = Path(path)
    _checked_kind(path)
    return path


def _checked_kind(path) -> str:
    """``check_output``'s checks; returns what ``kind_of`` says the destination is."""
    kind = kind_of(path)
    if kind == "file":
        folder = _folder(os.fspath(path))
        if not os.path.isdir(folder):
            raise ShadeError(f"{_short(path)}: output folder {_short(folder)} does not exist")
        if not os.access(folder, os.W_OK):
            raise ShadeError(f"{_short(path)}: output folder {_short(folder)} is not writable")
    return kind


def _refuse_input(path, what: str | None) -> None:
    """An output never replaces a file this command read (``paths.recording``: its INPUT, a mesh, a
    texture, an MTL named inside it)."""
    from renderer.io.paths import inputs_read

    inputs = inputs_read()
    if not inputs:
        return
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return
    if (st.st_dev, st.st_ino) in inputs and stat.S_ISREG(st.st_mode):
        option = f"{what} " if what else ""
        raise ShadeError(f"{option}{_short(path)}: is an input of this render; an output never replaces one")


def _identity(path: str) -> tuple:
    """Equal for two names of one file (an existing file by device and inode)."""
    if _fd_of(path) is not None:
        return ("fd", _fd_of(path))
    try:
        st = os.stat(path)
        return ("inode", st.st_dev, st.st_ino)
    except OSError:
        return ("name", os.path.join(os.path.realpath(_folder(path)), os.path.basename(path)))


# --- permissions --------------------------------------------------------------------------------------


def _umask() -> int:
    try:  # Linux says it without changing it (os.umask would, briefly, for every thread)
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    with _lock:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def _settle_mode(fd: int, path: str) -> None:
    """What ``open()`` would leave: an existing file's mode (and owner, as root), else 0666 & ~umask."""
    try:
        old = os.lstat(path)
    except OSError:
        old = None
    if old is not None and stat.S_ISREG(old.st_mode):
        os.fchmod(fd, stat.S_IMODE(old.st_mode) & 0o777)
        if os.geteuid() == 0 and (old.st_uid, old.st_gid) != (0, 0):
            with suppress(OSError):
                os.fchown(fd, old.st_uid, old.st_gid)
    else:
        os.fchmod(fd, 0o666 & ~_umask())


# --- signals ------------------------------------------------------------------------------------------


class _SignalState:
    def __init__(self):
        self.depth = 0
        self.previous: dict = {}
        self.holding = 0  # > 0 while a set renames: a signal then waits until the renames are done
        self.pending: int | None = None
        self.received = 0  # signals handled so far, and the last one: guarded() re-raises a swallowed one
        self.last: int | None = None
        self.start = 0  # ``received`` when the outermost signal_cleanup() block began
        self.raised: BaseException | None = None  # the exception _raise_for raised last
        self.unraisable_hook = None  # sys.unraisablehook before the outermost block put _on_unraisable


_signals = _SignalState()


def _remove_live() -> None:
    for tmp in list(_live):
        with suppress(OSError):
            os.unlink(tmp)
        _live.discard(tmp)


def _raise_for(signum: int):
    _remove_live()
    _signals.raised = KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)
    raise _signals.raised


# Python that native code calls back into, by module or package name: cffi prints an exception raised
# there ("From cffi callback") and goes on. wgpu-native runs wgpu-py's callbacks (a mapping, the work-done
# signal, an error, its logger) inside a submit, a poll or a map the main thread made.
NATIVE_CALLBACK_MODULES = ["wgpu"]
RESEND_S = 0.02  # a signal deferred out of a callback is sent again this much later


def _callback_sources() -> list[str]:
    found = []
    for name in NATIVE_CALLBACK_MODULES:
        module = sys.modules.get(name)  # never imported here: not loaded means no callback of it can run
        where = getattr(module, "__file__", None)
        if where:
            found.append(os.path.dirname(where) + os.sep if hasattr(module, "__path__") else where)
    return found


# Python drops an exception raised in a weakref callback too ("Exception ignored in: <function
# WeakKeyDictionary.__init__.<locals>.remove>": seen with a SIGTERM that then changed nothing, exit 0):
# the standard library's weak containers run theirs whenever a key or value dies, anywhere.
WEAKREF_SOURCES = (weakref.__file__, _weakrefset.__file__)


def _exception_would_be_lost(frame) -> bool:
    """Whether the handler interrupted code whose exceptions Python or a library drops: a finalizer
    (``__del__``: wgpu-py releases every object in one, whenever the main thread drops it; Python prints
    "Exception ignored in" and goes on), or a callback that native code made (a function named
    ``*callback`` of ``NATIVE_CALLBACK_MODULES``; a Python function called from C has the caller of that C
    function as its ``f_back``, so the interrupted frame's stack shows it)."""
    sources = tuple(_callback_sources())
    while frame is not None:
        code = frame.f_code
        if code.co_name == "__del__" or code.co_filename in WEAKREF_SOURCES:
            return True
        if sources and code.co_name.endswith("callback") and code.co_filename.startswith(sources):
            return True
        frame = frame.f_back
    return False


def _send_again(signum: int) -> None:
    with _holding_lock:
        if _signals.pending != signum or _signals.holding:
            return  # raised meanwhile (a hold ended, the block ended), or a hold will send it
        _signals.pending = None
    _send_to_main(signum)


def _send_to_main(signum: int) -> None:
    """The signal again, to the main thread: Python runs its handlers there only."""
    signal.pthread_kill(threading.main_thread().ident, signum)


def _on_signal(signum, frame) -> None:
    _signals.received += 1
    _signals.last = signum
    if _signals.holding:
        _signals.pending = signum
        return
    if _exception_would_be_lost(frame):
        # Raised here, the exception would be dropped after the temporaries were removed: the command
        # went on, and the PNG workers whose temporaries had gone failed "cannot write" (exit 1, not 130;
        # seen once in CI). Deferred, it is sent again once the finalizer or callback has returned.
        _defer(signum)
        return
    _raise_for(signum)


def _defer(signum: int) -> None:
    _signals.pending = signum
    timer = threading.Timer(RESEND_S, _send_again, (signum,))
    timer.daemon = True
    timer.start()


def _on_unraisable(unraisable) -> None:
    """The net under ``_exception_would_be_lost``: where Python dropped the signal's own exception anyway
    (a callback or finalizer the stack did not show as one), the signal is sent again, so it still ends
    the command — its temporaries are gone already, and an error that follows from that becomes the
    signal's exception when the block ends (``_raise_unraised``). Anything else goes to the hook before."""
    exc = unraisable.exc_value
    if exc is not None and exc is _signals.raised:
        _signals.raised = None
        _defer(signal.SIGINT if isinstance(exc, KeyboardInterrupt) else exc.signum)
        return
    (_signals.unraisable_hook or sys.__unraisablehook__)(unraisable)


@contextmanager
def signal_cleanup():
    """SIGINT → KeyboardInterrupt, SIGTERM and SIGHUP → ``Terminated``, each after removing every
    temporary file.

    Nests; does nothing outside the main thread (Python delivers signals to the main thread only); a
    signal ignored when the outermost block begins stays ignored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    outermost = _signals.depth == 0
    if outermost:
        _signals.previous = _install()
        _signals.start = _signals.received
        _signals.unraisable_hook, sys.unraisablehook = sys.unraisablehook, _on_unraisable
    _signals.depth += 1
    leaving = None
    try:
        yield
    except BaseException as exc:
        leaving = exc
        raise
    finally:
        _signals.depth -= 1
        if outermost:
            for s, handler in _signals.previous.items():
                signal.signal(s, handler)
            sys.unraisablehook, _signals.raised = _signals.unraisable_hook, None
            _raise_unraised(leaving)


# The signals that end a command after its temporaries are removed. SIGHUP (a closed terminal or ssh
# session) ended shade at once, its temporaries left behind; ``nohup`` ignores it, which _install keeps.
ENDING_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


def _install() -> dict:
    """The handler for ``ENDING_SIGNALS``, except where the signal is ignored: a process started with
    SIGINT ignored (``shade … &`` in a script: the shell ignores it for a background job, so the
    terminal's Ctrl-C meant for the foreground does not stop it) keeps it ignored, as Python itself
    does. Returns the handlers replaced, to put back."""
    replaced = {}
    for s in ENDING_SIGNALS:
        if signal.getsignal(s) is not signal.SIG_IGN:
            replaced[s] = signal.signal(s, _on_signal)
    return replaced


def _raise_unraised(leaving: BaseException | None) -> None:
    """The outermost block ends with a signal's own exception where one came inside it and is still
    deferred, or where an error is leaving after one came: the error may be its consequence (a frame
    whose temporary the handler removed), and the command must end 130/143, not 1. A block that caught
    the signal's exception and returned normally stays as it is."""
    with _holding_lock:
        pending, _signals.pending = _signals.pending, None
    if isinstance(leaving, KeyboardInterrupt | Terminated):
        return
    if pending is not None:
        _raise_for(pending)
    if leaving is not None and _signals.received != _signals.start:
        _raise_for(_signals.last)


@contextmanager
def guarded():
    """Around third-party code that may swallow a signal's exception (trimesh catches ``BaseException``
    in its loaders): a SIGINT, SIGTERM or SIGHUP arriving inside is raised again when the block returns,
    so it still ends the command (130 / 143 / 129) instead of being lost."""
    with signal_cleanup():
        before = _signals.received
        yield
        if _signals.received != before and threading.current_thread() is threading.main_thread():
            _raise_for(_signals.last)


_holding_lock = threading.Lock()  # holding and pending change in the main thread and in PNG workers


@contextmanager
def holding_signals():
    """A SIGINT, SIGTERM or SIGHUP arriving inside waits until the block is done and is raised then:
    around work that must not be cut in half (a set's renames) or that runs Python inside native
    callbacks, where a raised exception would be swallowed (wgpu-py's device request).

    The block may run in a worker thread (a PNG pool's renames) while the signal came to the main thread
    (Python runs handlers there only): the last holder then sends it back to the main thread, where it
    ends the command. Raising it in the worker failed only that worker's frame, while the temporaries
    it removed made the other workers fail with "cannot write": the command exited 1, not 130/143."""
    with _holding_lock:
        _signals.holding += 1
    try:
        yield
    finally:
        with _holding_lock:
            _signals.holding -= 1
            signum = None
            if not _signals.holding and _signals.pending is not None:
                signum, _signals.pending = _signals.pending, None
        if signum is not None:
            if threading.current_thread() is threading.main_thread():
                _raise_for(signum)
            else:
                _send_to_main(signum)


# --- writing ------------------------------------------------------------------------------------------


def _in_memory(content: Content) -> Content:
    """Content as bytes, for destinations that cannot seek (stdout, devices)."""
    if isinstance(content, ByName):
        fd, tmp = tempfile.mkstemp(prefix=".shade-", suffix=".tmp")
        os.close(fd)
        _live.add(tmp)
        try:
            content.fn(tmp)
            with open(tmp, "rb") as f:
                return f.read()
        finally:
            _live.discard(tmp)
            os.unlink(tmp)
    if callable(content):  # encoders may seek: encode to memory, then write
        buf = io.BytesIO()
        content(buf)
        return buf.getbuffer()
    return content


def _write_content(f: BinaryIO, content: Content) -> None:
    if callable(content):
        content(f)
    else:
        f.write(content)


class _FdFile:
    """A minimal binary file over a descriptor we do not own (stdout): write() loops over short writes."""

    def __init__(self, fd: int):
        self.fd = fd

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        done = 0
        while done < len(view):
            done += os.write(self.fd, view[done:])
        return done

    def flush(self) -> None:
        pass

    def seekable(self) -> bool:
        return False

    def tell(self) -> int:
        raise OSError(errno.ESPIPE, "not seekable")


def _write_direct(path: str, content: Content) -> None:
    fd = _fd_of(path)
    if fd is not None:
        for stream in (sys.stdout, sys.stderr):  # text already printed goes first
            with suppress(OSError, ValueError):
                stream.flush()
        _FdFile(fd).write(_in_memory(content))
        return
    try:
        # O_NONBLOCK: opening a FIFO with no reader fails (ENXIO) instead of waiting for ever.
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except OSError as exc:
        if exc.errno == errno.ENXIO:
            raise ShadeError(f"{_short(path)}: no process is reading this FIFO") from None
        raise
    import fcntl

    fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
    try:
        content = _in_memory(content)
        _FdFile(fd).write(content)
    finally:
        os.close(fd)


class _Item:
    __slots__ = ("content", "kind", "lock", "path", "tmp", "what")

    def __init__(self, path: str, what: str | None, kind: str):
        self.path, self.what, self.kind = path, what, kind
        self.content: Content | None = None
        self.tmp: str | None = None
        self.lock: int | None = None  # a descriptor holding a shared lock on tmp: "a live writer's"

    def release(self) -> None:
        if self.lock is not None:
            with suppress(OSError):
                os.close(self.lock)
            self.lock = None


def _locked_temp(item: _Item) -> tuple[int, str]:
    """A new temporary beside ``item.path``, locked (shared) for as long as it lives, so a cleanup by
    another run (``remove_abandoned``) can tell it from one a killed writer left."""
    import fcntl

    folder, name = _folder(item.path), os.path.basename(item.path)
    for _ in range(8):
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{name[:100]}.", suffix=".tmp", dir=folder)
        except OSError as exc:
            raise _oserror(item.path, exc) from None
        fcntl.flock(fd, fcntl.LOCK_SH)
        try:  # a cleanup may have taken it in the instant before the lock: then make another
            if os.path.samestat(os.fstat(fd), os.lstat(tmp)):
                item.lock = os.dup(fd)  # the lock lives with the open file, until release()
                return fd, tmp
        except OSError:
            pass
        os.close(fd)
    raise ShadeError(f"{_short(item.path)}: cannot keep a temporary file in {_short(folder)}")


class OutputSet:
    """Outputs committed together: all of them, or (on any exception or signal) none. See the module doc."""

    def __init__(self):
        self._items: list[_Item] = []
        self._done = False
        self._signals = None

    # context manager: commit on success, abort on any exception
    def __enter__(self) -> "OutputSet":
        self._signals = signal_cleanup()
        self._signals.__enter__()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                self.commit()
            else:
                self.abort()
        finally:
            signals, self._signals = self._signals, None
            if signals is not None:
                signals.__exit__(exc_type, exc, tb)

    @contextmanager
    def collect(self):
        """While active (in this thread), ``write_file`` adds to this set instead of committing alone."""
        token = _collecting.set(self)
        try:
            yield self
        finally:
            _collecting.reset(token)

    def _find(self, path: str) -> _Item | None:
        if not self._items:  # a set of one (every PNG of a turntable): nothing to stat against
            return None
        ident = _identity(path)
        for item in self._items:
            if _identity(item.path) == ident:
                return item
        return None

    def claim(self, path, what: str | None = None) -> Path:
        """Reserve ``path`` (``what``: how the user named it, e.g. ``--float-out``) and check it now."""
        self._claim(path, what)
        return Path(path)

    def _claim(self, path, what: str | None) -> tuple[_Item, bool]:
        """``claim``; returns the item and whether this call made it (its kind then looked at just now)."""
        path = Path(path)
        kind = _checked_kind(path)
        _refuse_input(path, what)
        name = os.fspath(path)
        other = self._find(name)
        if other is not None:
            if other.path == name and other.what == what:
                return other, False
            a = f"{other.what} {_short(other.path)}" if other.what else _short(other.path)
            b = f"{what} {_short(name)}" if what else _short(name)
            raise ShadeError(f"{b} and {a} name the same file: give each output its own name")
        item = _Item(name, what, kind)
        self._items.append(item)
        return item, True

    def add(self, path, content: Content, what: str | None = None) -> None:
        """Stage one output. A regular file's content is written (to its temporary) now; a device's at
        commit. ``content``: bytes, or ``fn(binary_file)`` that writes them (and may seek, except to a
        device or stdout)."""
        if self._done:
            raise RuntimeError("OutputSet already committed or aborted")
        item, new = self._claim(path, what)
        if item.content is not None or item.tmp is not None:
            raise ShadeError(f"{_short(path)}: written twice")
        if not new:
            item.kind = kind_of(item.path)  # again: it may have changed since an earlier claim()
        if item.kind == "direct":
            item.content = content
            return
        try:
            self._write_temp(item, content)
        except BaseException:
            self.abort()
            raise

    def _write_temp(self, item: _Item, content: Content) -> None:
        fd, tmp = _locked_temp(item)
        _live.add(tmp)
        item.tmp = tmp
        try:
            if isinstance(content, bytes | bytearray | memoryview):
                # Bytes straight to the descriptor: a buffered file object around them would cost an
                # isatty ioctl, an fstat and an lseek a file (every PNG of a turntable comes here).
                try:
                    _settle_mode(fd, item.path)
                    _FdFile(fd).write(content)
                    os.fsync(fd)
                finally:
                    os.close(fd)
                return
            with os.fdopen(fd, "wb") as f:
                _settle_mode(f.fileno(), item.path)
                if not isinstance(content, ByName):
                    _write_content(f, content)
                    f.flush()
                    os.fsync(f.fileno())
            if isinstance(content, ByName):  # the library opens (and replaces) the file itself
                content.fn(tmp)
                with open(tmp, "rb+") as f:
                    _settle_mode(f.fileno(), item.path)
                    os.fsync(f.fileno())
        except OSError as exc:
            raise _oserror(item.path, exc) from None

    def commit(self) -> list[Path]:
        """Write the devices, then rename every temporary over its name; returns the paths written."""
        if self._done:
            return [Path(i.path) for i in self._items]
        try:
            for item in self._items:
                if item.kind == "direct" and item.content is not None:
                    try:
                        _write_direct(item.path, item.content)
                    except OSError as exc:
                        if isinstance(exc, BrokenPipeError):
                            raise
                        raise _oserror(item.path, exc) from None
            folders = set()
            with holding_signals():
                for item in self._items:
                    if item.tmp is None:
                        continue
                    try:
                        os.replace(item.tmp, item.path)
                    except OSError as exc:
                        raise _oserror(item.path, exc) from None
                    _live.discard(item.tmp)
                    item.tmp = None
                    item.release()
                    folders.add(_folder(item.path))
            for folder in folders:  # the renames themselves reach the disk
                try:
                    dfd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
                except OSError:
                    continue
                try:
                    os.fsync(dfd)
                except OSError:
                    pass
                finally:
                    os.close(dfd)
        except BaseException:
            self.abort()
            raise
        self._done = True
        return [Path(i.path) for i in self._items if i.content is not None or i.kind == "file"]

    def abort(self) -> None:
        """Remove every temporary; no destination is touched."""
        for item in self._items:
            if item.tmp is not None:
                with suppress(OSError):
                    os.unlink(item.tmp)
                _live.discard(item.tmp)
                item.tmp = None
            item.release()
        self._done = True


def write_file(path, content: Content, what: str | None = None) -> Path:
    """One output, written as an ``OutputSet`` of one (or added to the set being collected)."""
    active = _collecting.get()
    if active is not None:
        active.add(path, content, what)
        return Path(path)
    with OutputSet() as out:
        out.add(path, content, what)
    return Path(path)


def writes_stdout(*paths) -> bool:
    """Whether any of ``paths`` is the process's standard output (messages should then go to stderr)."""
    for p in paths:
        if p is None:
            continue
        if _fd_of(os.fspath(p)) == 1:
            return True
        try:
            if os.path.samestat(os.stat(p), os.fstat(1)):
                return True
        except (OSError, ValueError):
            pass
    return False


# --- an append-only log (the batch manifest) ----------------------------------------------------------


class AppendLog:
    """A file shade grows instead of replacing (the batch manifest), under the writer's rules: a regular
    file or a new one, never a symbolic link (its target would be appended to), a device, a FIFO or one
    of this run's inputs; opened without following links and locked, so one run writes it at a time.
    ``open()`` returns what it holds (at most ``limit`` bytes); ``append`` writes whole lines."""

    def __init__(self, path, what: str = "log", limit: int = 1 << 30):
        self.path, self.what, self.limit = os.fspath(path), what, limit
        self._fd: int | None = None

    def _refuse(self, st: os.stat_result) -> None:
        from renderer.io.paths import inputs_read

        name = _short(self.path)
        if stat.S_ISLNK(st.st_mode):
            raise ShadeError(
                f"{name}: is a symbolic link; a {self.what} is appended to in place, so name the file itself"
            )
        if not stat.S_ISREG(st.st_mode):
            raise ShadeError(f"{name}: is not a regular file; a {self.what} must be one")
        if (st.st_dev, st.st_ino) in inputs_read():
            raise ShadeError(f"{name}: is an input of this run; not appended to")

    def open(self) -> bytes:
        if "\0" in self.path:
            raise ShadeError(f"{_short(self.path)!r}: a file name cannot contain a NUL byte")
        if os.path.abspath(self.path).startswith(_SPECIAL_ROOTS):
            raise ShadeError(
                f"{_short(self.path)}: a {self.what} must be a regular file, not under /dev or /proc"
            )
        with suppress(FileNotFoundError):
            self._refuse(os.lstat(self.path))
        flags = os.O_RDWR | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY
        try:
            fd = os.open(self.path, flags | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                self._refuse(os.lstat(self.path))
            raise _oserror(self.path, exc, "cannot open") from None
        self._fd = fd
        import fcntl

        self._refuse(os.fstat(fd))  # what was opened, whatever the name meant a moment before
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.close()
            raise ShadeError(f"{_short(self.path)}: another shade batch is using this {self.what}") from None
        size = os.fstat(fd).st_size
        if size > self.limit:
            self.close()
            raise ShadeError(f"{_short(self.path)}: {self.what} is {size:,} bytes; at most {self.limit:,}")
        chunks, offset = [], 0
        while chunk := os.pread(fd, 1 << 20, offset):
            chunks.append(chunk)
            offset += len(chunk)
            if offset > self.limit:
                break
        content = b"".join(chunks)
        if content and not content.endswith(b"\n"):
            self.append(b"\n")  # a line torn by a killed run stays alone; the next record starts clean
        return content

    def append(self, data: bytes) -> None:
        view = memoryview(data)
        try:
            while view:
                view = view[os.write(self._fd, view) :]
        except OSError as exc:
            raise ShadeError(
                f"{_short(self.path)}: cannot append to the {self.what} ({exc.strerror or exc})"
            ) from None

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # releases the lock
            self._fd = None


def remove_abandoned(path) -> int:
    """Remove the temporary files a killed writer left beside ``path``: those no live writer holds (each
    writer holds a lock on its temporary until it is renamed or removed, so a run never removes
    another's work in progress). Returns how many were removed."""
    import fcntl
    import glob

    removed = 0
    folder, name = _folder(os.fspath(path)), os.path.basename(os.fspath(path))
    for tmp in glob.glob(os.path.join(glob.escape(folder), f".{glob.escape(name[:100])}.*")):
        try:
            fd = os.open(tmp, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            if stat.S_ISREG(os.fstat(fd).st_mode) and os.path.samestat(os.fstat(fd), os.lstat(tmp)):
                os.unlink(tmp)
                removed += 1
        except OSError:  # locked: a live writer's (BlockingIOError), or gone already
            pass
        finally:
            os.close(fd)
    return removed
