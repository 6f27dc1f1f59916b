"""Let wgpu-py load its C declarations from a cached, precompiled cffi module instead of parsing wgpu.h.

Why: wgpu-py 0.32 builds its FFI in-line (``ffi = FFI(); ffi.cdef(header)``), so pycparser parses the
whole 108 KB header at import, and every first ``ffi.new("WGPUSomeStruct *")`` parses again with all
typedefs in front: 73 parses, most of a cold ``shade render`` (docs/cffi-cold-start.md has the
profile). cffi's out-of-line ABI mode (``set_source(name, None)`` + ``emit_python_code``) turns the same
declarations into a Python module of binary type tables that cffi's C code reads in milliseconds.

What this module does, and nothing more:

- ``install()`` puts one import hook at the front of ``sys.meta_path`` that answers for exactly one
  module, ``wgpu.backends.wgpu_native._ffi``. It must run before anything imports wgpu's backend;
  ``renderer/gpu/__init__.py`` calls it, so every shade path through ``renderer.gpu`` gets it.
- When that module is imported, the hook reads the header with wgpu-py's own function, looks for
  ``<cache>/wgpu-<version>-cffi-<version>-<sha256 of header>.py`` and, if missing, generates it once
  (the one in-line parse, about 0.2-1 s) and writes it atomically (unique temporary name, then
  ``os.replace``), so processes starting at once each see either no file or a whole one.
- While wgpu's ``_ffi.py`` runs, ``cffi.FFI`` is swapped for a factory whose first product stands in
  for the in-line FFI: if ``_ffi.py`` calls ``cdef`` exactly once with exactly the header text the
  cache was built from, every other use goes to the precompiled FFI; otherwise the recorded calls are
  replayed on a real in-line ``cffi.FFI``, which is wgpu-py's normal path. Afterwards ``_ffi.ffi`` is
  the real object (no wrapper on the hot path) and ``cffi.FFI`` is restored.
- Anything unexpected (an untested wgpu-py version, no writable cache folder, a failed generation or
  load) means wgpu-py's normal path and never an error. ``SHADE_FFI_CACHE=0`` turns the hook off;
  ``SHADE_DEBUG_FFI=1`` prints on stderr which path was taken and why; ``shade render --timings``
  prints it too (``status()``).

Cache folder: ``$XDG_CACHE_HOME/shade`` or ``~/.cache/shade``; when that cannot be created or written
(read-only or missing home) a private ``<tmp>/shade-cache-<uid>`` (mode 0700, owned by this user,
else not used). Never site-packages.
"""

import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import io
import os
import sys
import tempfile
import time
from contextlib import redirect_stdout
from pathlib import Path

TARGET = "wgpu.backends.wgpu_native._ffi"
HEADER = "combined_header.h"  # what wgpu_native/_ffi.py's get_wgpu_header() reads, unmodified
# wgpu-py versions whose _ffi.py was read and tested with this hook (FFI(), one cdef of the header,
# set_source(name, None), dlopen). Another version takes wgpu-py's normal path until added here.
TESTED_WGPU = ("0.32.0",)
GENERATOR = 1  # bump when the generated file's form changes, so old cache files are not reused
ENV_SWITCH = "SHADE_FFI_CACHE"
ENV_DEBUG = "SHADE_DEBUG_FFI"

_state: dict = {"installed": False, "used": None, "reason": "wgpu's backend has not been imported", "ms": 0.0}


def status() -> str:
    """One line saying whether wgpu-py's FFI came from the cache, and if not, why."""
    if _state["used"]:
        return f"wgpu FFI: precompiled {_state['path']} ({_state['how']} in {_state['ms']:.0f} ms)"
    return f"wgpu FFI: in-line, wgpu-py's normal path ({_state['reason']})"


def used() -> bool:
    """True when wgpu-py's backend is running on the precompiled FFI."""
    return bool(_state["used"])


def install() -> None:
    """Put the import hook in place (idempotent, cheap: imports nothing). Must precede the backend."""
    if _state["installed"]:
        return
    _state["installed"] = True
    if os.environ.get(ENV_SWITCH, "1").strip() == "0":
        _decide(False, f"{ENV_SWITCH}=0")
        return
    if TARGET in sys.modules:
        _decide(False, "wgpu's backend was imported before shade could install the cache")
        return
    sys.meta_path.insert(0, _Finder())


def cache_folder() -> Path | None:
    """The per-user cache folder, created if needed; a private temporary one when home is unusable."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    home = Path(base) / "shade"
    try:
        home.mkdir(parents=True, exist_ok=True)
        if os.access(home, os.W_OK | os.X_OK):
            return home
    except OSError:
        pass
    # A shared temporary folder could hold someone else's file, and we execute the cached module:
    # use it only when the folder is ours and nobody else can write to it.
    tmp = Path(tempfile.gettempdir()) / f"shade-cache-{os.getuid()}"
    try:
        tmp.mkdir(mode=0o700, exist_ok=True)
        st = tmp.lstat()
    except OSError:
        return None
    if st.st_uid != os.getuid() or st.st_mode & 0o077 or not tmp.is_dir() or tmp.is_symlink():
        return None
    return tmp


def wgpu_header() -> str:
    """The header text wgpu-py's ``_ffi.get_wgpu_header()`` passes to ``cdef``, read the same way."""
    from wgpu._coreutils import get_header_filename

    with open(get_header_filename(HEADER)) as f:
        return f.read()


def cache_path(header: str, wgpu_version: str, folder: Path) -> Path:
    """Where the module generated from ``header`` for this wgpu-py and cffi lives."""
    import cffi

    digest = hashlib.sha256(header.encode()).hexdigest()[:20]
    return folder / f"wgpu-{wgpu_version}-cffi-{cffi.__version__}-g{GENERATOR}-{digest}.py"


def generate(header: str, path: Path) -> None:
    """Write the out-of-line ABI-mode module for ``header`` to ``path`` atomically."""
    import cffi

    ffi = cffi.FFI()
    ffi.cdef(header)
    ffi.set_source(path.stem.replace("-", "_").replace(".", "_"), None)
    text = io.StringIO()
    with redirect_stdout(io.StringIO()):  # emit_python_code prints "generating ..."
        ffi.emit_python_code(text)
    body = f"# shade: wgpu-py's {HEADER} as a cffi out-of-line module; safe to delete\n{text.getvalue()}"
    body += "# shade: end\n"  # load() checks it: a file without it is not used
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(body)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def load(path: Path):
    """The ``ffi`` object of a generated module (not put in ``sys.modules``)."""
    with open(path, "rb") as f:
        f.seek(max(0, os.path.getsize(path) - 64))
        if not f.read().endswith(b"# shade: end\n"):
            raise ValueError(f"{path}: incomplete")
    spec = importlib.util.spec_from_file_location(f"_shade_wgpu_ffi_{path.stem[-20:]}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.ffi


def _decide(used: bool, reason: str = "", **info) -> None:
    _state.update(used=used, reason=reason, **info)
    if os.environ.get(ENV_DEBUG, "").strip() not in ("", "0"):
        print(f"shade: debug: {status()}", file=sys.stderr)


def _precompiled(header: str):
    """(ffi, path, how) from the cache, generating it when missing or unreadable; raises on failure."""
    import wgpu

    if wgpu.__version__ not in TESTED_WGPU:
        raise LookupError(f"wgpu-py {wgpu.__version__} is not one this hook was tested with")
    folder = cache_folder()
    if folder is None:
        raise LookupError("no writable cache folder")
    path = cache_path(header, wgpu.__version__, folder)
    if path.exists():
        try:
            return load(path), path, "loaded"
        except Exception:  # damaged by hand or by a full disk: make it again, once
            pass
    generate(header, path)
    return load(path), path, "generated and loaded"


class _StandIn:
    """What ``_ffi.py``'s ``FFI()`` returns: records ``cdef``/``set_source`` and picks the real FFI at
    first use: the precompiled one when the one cdef was exactly its header, else in-line."""

    def __init__(self, real_ffi_class, precompiled, header: str):
        self._real_class, self._precompiled, self._header = real_ffi_class, precompiled, header
        self._calls: list = []
        self._target = None

    def cdef(self, *args, **kwargs) -> None:
        if self._target is not None:  # already chosen: only possible on the in-line path
            return self._target.cdef(*args, **kwargs)
        self._calls.append(("cdef", args, kwargs))

    def set_source(self, *args, **kwargs) -> None:
        if self._target is not None:
            return self._target.set_source(*args, **kwargs)
        self._calls.append(("set_source", args, kwargs))

    def resolve(self):
        if self._target is None:
            cdefs = [c for c in self._calls if c[0] == "cdef"]
            exact = len(cdefs) == 1 and cdefs[0][1] == (self._header,) and not cdefs[0][2]
            if exact:
                self._target = self._precompiled  # set_source(name, None) only names an in-line FFI
            else:
                _decide(False, "wgpu's _ffi.py declared something other than the cached header")
                self._target = self._real_class()
                for name, args, kwargs in self._calls:
                    getattr(self._target, name)(*args, **kwargs)
        return self._target

    def __getattr__(self, name: str):
        return getattr(self.resolve(), name)


class _Loader(importlib.abc.Loader):
    """Runs wgpu's own ``_ffi.py`` unchanged, with ``cffi.FFI`` swapped while it runs."""

    def __init__(self, loader):
        self._loader = loader

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def __getattr__(self, name: str):  # get_source, get_filename, ...: the original loader's
        return getattr(self._loader, name)

    def exec_module(self, module) -> None:
        import cffi

        t0 = time.perf_counter()
        try:
            header = wgpu_header()
            ffi, path, how = _precompiled(header)
        except Exception as exc:
            _decide(False, f"{type(exc).__name__}: {exc}")
            return self._loader.exec_module(module)
        ms = 1e3 * (time.perf_counter() - t0)
        real = cffi.FFI
        made: list = []

        def factory(*args, **kwargs):
            if made or args or kwargs:  # only wgpu's one FFI() gets the stand-in
                return real(*args, **kwargs)
            made.append(_StandIn(real, ffi, header))
            return made[0]

        cffi.FFI = factory
        try:
            self._loader.exec_module(module)
        except Exception as exc:
            if not (made and made[0]._target is ffi):
                raise  # the in-line path failed: wgpu-py fails the same way without the hook
            # The precompiled FFI broke something wgpu-py does: run _ffi.py again the normal way.
            cffi.FFI = real
            _decide(False, f"the precompiled FFI failed in wgpu's _ffi.py ({type(exc).__name__}: {exc})")
            made.clear()
            self._loader.exec_module(module)
        finally:
            cffi.FFI = real
            if getattr(module, "FFI", None) is factory:
                module.FFI = real
        if made and isinstance(getattr(module, "ffi", None), _StandIn):
            module.ffi = made[0].resolve()  # the real object from here on: no wrapper on the hot path
            if module.ffi is ffi:
                _decide(True, path=path, how=how, ms=ms)
        elif _state["used"] is None:
            _decide(False, "wgpu's _ffi.py did not make its FFI as this hook expects")


class _Finder(importlib.abc.MetaPathFinder):
    """Answers for ``wgpu.backends.wgpu_native._ffi`` only, wrapping the loader Python would use."""

    def find_spec(self, fullname, path, target=None):
        if fullname != TARGET:
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)  # one use: the module is then in sys.modules
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is None or spec.loader is None:
            _decide(False, "wgpu's _ffi.py was not found on the path")
            return spec
        spec.loader = _Loader(spec.loader)
        return spec
