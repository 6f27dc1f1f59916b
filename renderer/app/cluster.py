"""Where batch work runs: this process, a ``LocalCluster`` of N worker processes, or an existing Dask
scheduler; and one loop that feeds tasks to it and hands back results as they finish.

Each Dask worker gets the ``WarmRenderer`` plugin, which creates the process's device and renderer once
when the worker starts (and again if Dask restarts a killed worker), so every job on it is a warm frame.
Workers run one task at a time (one thread): the renderer is not shared between threads, and lavapipe
already spreads a frame over the CPU's cores.
"""

import contextlib
import logging
import socket
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

from renderer.app.limits import MAX_WORKERS
from renderer.errors import ShadeError

DASHBOARD_PORT = 8787
WORKER_BYTES = 400 * 2**20  # a warm worker process (Dask, NumPy, wgpu, lavapipe): about 300 MiB measured
CONNECT_SECONDS = 10.0  # to reach a scheduler and hear its first words


def check_workers(workers: int) -> None:
    """A local cluster's size against this machine: at most one worker per CPU this process may use (each
    already renders on every core through lavapipe's threads) and the memory their processes need."""
    import os

    from renderer.scene import memory

    if not 1 <= workers <= MAX_WORKERS:
        raise ShadeError(f"--workers must be 1..{MAX_WORKERS}, got {workers}")
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count() or 1
    most = max(2, cpus)  # two workers on one core still test a distributed run
    if workers > most:
        raise ShadeError(
            f"--workers {workers}: this process may use {cpus} CPU{'s' * (cpus != 1)}; at most {most} "
            "workers (each one already renders on every core)"
        )
    memory.check_fits(
        f"--workers {workers}",
        {f"{workers} worker processes": workers * WORKER_BYTES},
        "use fewer --workers",
    )


def _speaks_http(host: str, port: int, seconds: float) -> bool:
    """Whether the silent server at host:port answers an HTTP request (to name it in the error)."""
    try:
        with socket.create_connection((host, port), timeout=seconds) as s:
            s.settimeout(min(seconds, 3.0))
            s.sendall(b"HEAD / HTTP/1.0\r\n\r\n")
            return s.recv(5) == b"HTTP/"
    except OSError:
        return False


def probe_scheduler(address: str, seconds: float = CONNECT_SECONDS) -> None:
    """Fail in one line, within ``seconds``, unless ``address`` answers as a Dask scheduler does: it speaks
    first, with a small frame (Dask's client waits for that without a time limit, and an HTTP server's
    reply is read as a frame length of exabytes). Addresses other than tcp:// are left to Dask."""
    import struct

    text = address.removeprefix("tcp://")
    if "://" in text:
        return
    host, _, port = text.rpartition(":")
    host = host.strip("[]") or "127.0.0.1"
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise ShadeError(f"--scheduler {address}: expected tcp://HOST:PORT")
    try:
        with socket.create_connection((host, int(port)), timeout=seconds) as s:
            s.settimeout(seconds)
            head = b""
            while len(head) < 8:
                chunk = s.recv(8 - len(head))
                if not chunk:
                    raise ShadeError(f"--scheduler {address}: closed the connection without a word")
                head += chunk
    except TimeoutError:
        what = "an HTTP server" if _speaks_http(host, int(port), seconds) else "no answer"
        raise ShadeError(
            f"--scheduler {address}: {what} within {seconds:g} s; not a Dask scheduler, which speaks first "
            "(its dashboard is HTTP, usually :8787; the scheduler itself usually listens on :8786)"
        ) from None
    except OSError as exc:
        raise ShadeError(f"--scheduler {address}: cannot connect ({exc.strerror or exc})") from None
    if head.startswith(b"HTTP") or not struct.unpack("<Q", head)[0] < 1 << 24:
        what = "an HTTP server" if head.startswith(b"HTTP") else "something"
        raise ShadeError(
            f"--scheduler {address}: {what} answered, but not as a Dask scheduler does (its dashboard is "
            "HTTP, usually :8787; the scheduler itself usually listens on :8786)"
        )


@contextlib.contextmanager
def _quiet_dashboard_port() -> Iterator[None]:
    """The dashboard goes on Dask's usual :8787 or, where that is taken, on any free port: Dask moves it
    itself, with a three-line warning ("Port 8787 is already in use. Perhaps you already have a cluster
    running?") that is dropped here, the link printed saying where it is. Looking first whether :8787 was
    free raced with a second batch starting its cluster at the same time, and looked at the loopback
    address only where Dask listens on every address, so the warning came all the same."""
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", r"Port \d+ is already in use", UserWarning)
        yield


def _warm_renderer_class() -> type:
    """``WarmRenderer``, made on first use: a Dask worker plugin must subclass Dask's ``WorkerPlugin``, and
    importing Dask at this module's import would make every ``shade batch`` in this process pay for it (or
    fail without the batch extra). Made once and kept as a module global, so pickling finds it by name."""
    if "WarmRenderer" in globals():
        return globals()["WarmRenderer"]
    from distributed.diagnostics.plugin import WorkerPlugin

    class WarmRenderer(WorkerPlugin):
        """Dask worker plugin: the worker process's device and renderer, made when the worker starts."""

        name = "shade-warm-renderer"

        def setup(self, worker) -> None:
            from renderer.app.render_job import warm_up

            warm_up()

    WarmRenderer.__module__, WarmRenderer.__qualname__ = __name__, "WarmRenderer"
    globals()["WarmRenderer"] = WarmRenderer
    return WarmRenderer


def __getattr__(name: str):
    if name == "WarmRenderer":
        return _warm_renderer_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass
class Where:
    """What ``connect`` gave: a Dask client (None: this process), its dashboard, and how many workers."""

    client: object | None
    dashboard: str | None
    workers: int
    description: str


@contextlib.contextmanager
def connect(
    workers: int | None = None, scheduler: str | None = None, dashboard: bool = True
) -> Iterator[Where]:
    """This process (neither given), a LocalCluster of ``workers`` processes, or the scheduler at
    ``scheduler``. Everything started here is closed on leaving, also on Ctrl-C."""
    if workers is None and scheduler is None:
        yield Where(None, None, 1, "this process")
        return
    if workers is not None and scheduler is not None:
        raise ShadeError("give --workers or --scheduler, not both (a scheduler has its own workers)")
    if workers is not None:  # callers other than the command line
        check_workers(workers)
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ShadeError(
            "--workers/--scheduler need Dask, in shade's batch extra: pip install 'shade-wgpu[batch]' "
            "(in a clone: pip install '.[batch]'); without them shade batch runs in this process"
        ) from None
    with contextlib.ExitStack() as stack:
        if scheduler is not None:
            probe_scheduler(scheduler)
            try:
                client = stack.enter_context(Client(scheduler, timeout="10s"))
            except (OSError, TimeoutError) as exc:
                raise ShadeError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
            except ValueError as exc:
                raise ShadeError(f"--scheduler {scheduler}: {exc}") from None
            count = len(client.scheduler_info().get("workers", {}))
            if count == 0:
                raise ShadeError(f"--scheduler {scheduler}: the cluster has no workers")
            description = f"the Dask cluster at {scheduler} ({count} workers)"
        else:
            import dask

            # Dask's statistical profiler samples every worker thread's stack every 10 ms; on this 2-core
            # machine a worker's jobs ran about 20 % faster without it (3 alternating pairs of 100 jobs,
            # shared machine). The workers copy this setting when they start.
            stack.enter_context(dask.config.set({"distributed.worker.profile.enabled": False}))
            try:
                with _quiet_dashboard_port():
                    cluster = stack.enter_context(
                        LocalCluster(
                            n_workers=workers,
                            threads_per_worker=1,
                            processes=True,
                            dashboard_address=f":{DASHBOARD_PORT}" if dashboard else None,
                            silence_logs=logging.ERROR,
                        )
                    )
            except (RuntimeError, OSError, TimeoutError) as exc:  # a worker process that could not start
                raise ShadeError(
                    f"could not start a local Dask cluster of {workers} workers: {exc}"
                ) from None
            client = stack.enter_context(Client(cluster))
            count = workers
            description = f"a local Dask cluster of {workers} worker process{'es' if workers > 1 else ''}"
        plugin = _warm_renderer_class()
        client.register_plugin(plugin(), name=plugin.name)
        link = client.dashboard_link if dashboard else None
        yield Where(client, link, count, description)


def run_tasks(
    where: Where,
    fn: Callable,
    items: Iterable,
    on_result: Callable[[int, object], None],
    on_error: Callable[[int, BaseException], None],
    keys: Callable[[int], str] = lambda i: f"shade-task-{i}",
) -> None:
    """``fn(item)`` for every item, here or on the cluster; ``on_result(i, value)`` as each finishes (in
    whatever order), ``on_error(i, exception)`` where a task itself failed (``KilledWorker``: the
    workers running it kept dying). At most a bounded window of tasks is submitted at once, so a batch of
    millions keeps the scheduler's and the client's memory flat."""
    items = list(items)
    if where.client is None:
        for i, item in enumerate(items):
            on_result(i, fn(item))
        return
    from distributed import as_completed

    client = where.client
    window = max(64, 8 * where.workers)
    pending = iter(enumerate(items))
    index = {}

    def submit() -> bool:
        nxt = next(pending, None)
        if nxt is None:
            return False
        i, item = nxt
        future = client.submit(fn, item, key=keys(i), pure=False, retries=0)
        index[future.key] = i
        done.add(future)
        return True

    done = as_completed()
    for _ in range(window):
        if not submit():
            break
    for future in done:
        i = index.pop(future.key)
        try:
            value = future.result()
        except Exception as exc:  # KilledWorker, or a result that could not come back
            future.release()
            on_error(i, exc)
        else:
            future.release()
            on_result(i, value)
        submit()
