"""One wgpu adapter and device per process, with a one-line error when no Vulkan driver is present."""

import atexit
import os
import shutil
import stat
import sys
import tempfile
from functools import cache

from renderer.errors import ShadeError

NO_ADAPTER_HINT = (
    "no Vulkan adapter found: install a Vulkan driver (for a CPU-only machine: "
    "apt-get install mesa-vulkan-drivers), or run ./bootstrap.sh render, which installs it as root"
)


def _quiet_wsi() -> None:
    # Mesa's Vulkan WSI prints "XDG_RUNTIME_DIR is invalid" on headless machines even though offscreen
    # rendering never uses it; a private runtime dir silences that without changing anything we use.
    # A set XDG_RUNTIME_DIR is left alone. The folder in /tmp is used only if it is a real folder (not a
    # link) owned by this user and closed to others: anyone may create /tmp/shade-runtime-<uid> first.
    if os.environ.get("XDG_RUNTIME_DIR"):
        return
    path = os.path.join(tempfile.gettempdir(), f"shade-runtime-{os.getuid()}")
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        pass
    except OSError:
        return  # an unwritable /tmp: the warning is harmless, leave the environment alone
    try:
        st = os.lstat(path)
        private = stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid() and not st.st_mode & 0o077
    except OSError:
        private = False
    if not private:
        try:
            path = tempfile.mkdtemp(prefix="shade-runtime-")  # 0700, a fresh name: safe from squatters
        except OSError:
            return
        atexit.register(shutil.rmtree, path, True)
    os.environ["XDG_RUNTIME_DIR"] = path


def _vulkan_only() -> None:
    # On Linux shade renders through Vulkan only (lavapipe where there is no GPU), so the instance need not
    # bring up wgpu's OpenGL/EGL backend as well: that costs ~25 ms of CPU at every start
    # (docs/cffi-cold-start.md). _vulkan_adapter still checks: elsewhere, or when other code in the
    # process made the instance first, every backend is enumerated.
    if not sys.platform.startswith("linux"):
        return
    try:
        from wgpu.backends.wgpu_native import extras

        extras.set_instance_extras(backends=["Vulkan"])
    except Exception:  # the instance exists already (made by other code in this process): keep it
        pass


def _vulkan_adapter(wgpu):
    # Vulkan only: without a Vulkan driver wgpu-native quietly falls back to its OpenGL backend (Mesa's
    # llvmpipe through EGL), whose downlevel limits refuse rgba32float render targets and storage
    # buffers in vertex shaders. Better one clear line than a renderer that half works.
    try:
        adapters = wgpu.gpu.enumerate_adapters_sync()
    except Exception:  # wgpu raises RuntimeError with a long backend log when no driver exists
        adapters = []
    vulkan = [a for a in adapters if a.info.get("backend_type") == "Vulkan"]
    if not vulkan:
        others = ", ".join(f"{a.info.get('device')} via {a.info.get('backend_type')}" for a in adapters)
        raise ShadeError(NO_ADAPTER_HINT + (f" (found only: {others})" if others else ""))
    # Prefer a real GPU over a software one when both exist.
    return min(vulkan, key=lambda a: a.info.get("adapter_type") == "CPU")


@cache
def get_device():
    """The process's device (created on first use). Raises ShadeError when no adapter is available."""
    from renderer.io.writer import holding_signals

    # wgpu-py hands the adapter and device to Python callbacks that wgpu-native calls: a SIGTERM's
    # exception raised inside one is "ignored" by cffi and the request then fails its own assertion
    # (exit 1 instead of 143). The signal waits until the device exists.
    with holding_signals():
        return _request_device()


def _request_device():
    from renderer.gpu.heap import keep_heap

    keep_heap()  # before the driver's first allocations
    _quiet_wsi()
    _vulkan_only()
    import wgpu

    adapter = _vulkan_adapter(wgpu)
    # Ask for the adapter's own buffer limits (WebGPU's defaults stop at 256 MiB, a 2.5M-triangle flat
    # mesh), for the colour-attachment bytes the depth/normal/id outputs need beside an rgba32float colour
    # (40 per sample; WebGPU's default is 32), and for pipeline statistics where available (tests count
    # invocations with them).
    wanted = ("max-buffer-size", "max-storage-buffer-binding-size", "max-color-attachment-bytes-per-sample")
    limits = {k: adapter.limits[k] for k in wanted if k in adapter.limits}
    features = [f for f in ("pipeline-statistics-query",) if f in adapter.features]
    return adapter.request_device_sync(
        label="shade device", required_features=features, required_limits=limits
    )


def adapter_summary() -> str:
    info = get_device().adapter.info
    return f"{info['device']} ({info['backend_type']}, {info['description']})"


def gpu_reason(exc: BaseException) -> str:
    """The telling line of a wgpu error (its first line is often just "Validation Error")."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    telling = [line for line in lines if "memory" in line.lower()] or lines[-1:] or [type(exc).__name__]
    return telling[0][:160]
