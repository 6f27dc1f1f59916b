"""How much memory this process may still use, and the one check that refuses work that cannot fit.

The scene side estimates a built-in shape before making it, the GPU side a render target, its readback
and vertex buffers before allocating them (this module imports nothing but ``renderer.errors``). The
limit is the smallest of the system's available memory (MemAvailable), the address-space limit
(``ulimit -v``) less what is mapped already, the cgroup's memory.max less its current use, and
SHADE_MEMORY_LIMIT (bytes) when set. Where none can be read, nothing is refused.
"""

import os
import resource

from renderer.errors import ShadeError

# Fraction of the available memory one piece of work may plan to use: the estimates are close to
# measured peaks, but other processes (and this one) keep allocating.
USABLE = 0.85

# Bytes one node takes in this process, loaded and drawn (a scene file's copy, a glTF's instance): its
# Node, Material, transform tuples, name, world matrix, check stamps, the renderer's memo and change
# records, its instance block; the mesh is shared. Measured with `shade bench nodes --load 10000,100000`
# (a fresh process per row): 100,000 copies grew the process by 196 MiB loaded and 440-588 MiB after
# four frames (the most at load average 3, where lavapipe runs more threads at once), 10,000 by 114 MiB
# (~100 MiB of it does not grow with the count): about 5.3 KiB a node at most, so the estimate is 7 KiB
# (it was 10 KiB when loading kept a second copy of every node).
NODE_BYTES = 7 * 1024


def _meminfo_available() -> int | None:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _address_space_left() -> int | None:
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY:
        return None
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    return max(0, soft - int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    return soft


def _cgroup_left() -> int | None:
    try:
        with open("/sys/fs/cgroup/memory.max") as f:
            limit = f.read().strip()
        if limit == "max":
            return None
        with open("/sys/fs/cgroup/memory.current") as f:
            return max(0, int(limit) - int(f.read().strip()))
    except (OSError, ValueError):
        return None


def available_bytes() -> int | None:
    """What this process may still allocate, in bytes, or None when nothing says."""
    sources = (_meminfo_available(), _address_space_left(), _cgroup_left(), env_override())
    known = [v for v in sources if v is not None]
    return min(known) if known else None


def gib(n: float) -> str:
    return f"{n / 2**30:.1f} GiB" if n >= 2**29 else f"{n / 2**20:.0f} MiB"


def check_fits(what: str, parts: dict[str, int], hint: str) -> None:
    """Refuse ``what`` when the sum of ``parts`` (name → bytes) exceeds what may be allocated."""
    need = sum(parts.values())
    have = available_bytes()
    if have is None or need <= USABLE * have:
        return
    detail = ", ".join(f"{name} {gib(n)}" for name, n in parts.items() if n)
    raise ShadeError(
        f"{what} needs about {gib(need)} ({detail}) but only {gib(have)} of memory is available; {hint}"
    )


def env_override() -> int | None:
    """SHADE_MEMORY_LIMIT (bytes, for tests and constrained services) caps what is considered available."""
    text = os.environ.get("SHADE_MEMORY_LIMIT")
    try:
        return int(float(text)) if text else None
    except ValueError:
        raise ShadeError(f"SHADE_MEMORY_LIMIT must be a number of bytes, got {text[:40]!r}") from None
