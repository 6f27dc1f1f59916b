"""The ``shade`` console script and ``python -m renderer``. Imports nothing heavy itself: what it sets
up must precede NumPy's import, which the command-line modules bring in."""

import os
import sys

# Set in the environment by main() when it (not the user) chose OPENBLAS_NUM_THREADS=1.
BLAS_MARK = "SHADE_SET_OPENBLAS_NUM_THREADS"


def main() -> None:
    """``renderer.app.cli.main()`` in a process of its own.

    Two things only a process of its own may do, both for the cold start (docs/cffi-cold-start.md):

    - OpenBLAS starts one thread per core when NumPy is imported (tens of ms of CPU on a 2-core machine,
      more on larger ones); shade's NumPy work is elementwise and never waits on BLAS, so it asks for
      one — unless the environment already says otherwise.
    - After the command has returned, its files are closed and renamed into place; what is left is the
      interpreter's teardown (every module, wgpu's device and instance, Mesa's and LLVM's destructors):
      ~40 ms of CPU. Streams are flushed, atexit handlers run and logging is shut down, then the process
      ends with ``os._exit``. ``SHADE_FULL_EXIT=1`` keeps the ordinary teardown.
    """
    if "OPENBLAS_NUM_THREADS" not in os.environ:
        os.environ["OPENBLAS_NUM_THREADS"] = "1"
        os.environ[BLAS_MARK] = "1"  # says who set it: bench_cold gives its children the user's setting
    try:
        from renderer.app.cli import main as cli_main  # only now: it imports NumPy (renderer.scene)

        rc = cli_main()
    except KeyboardInterrupt:
        # A Ctrl-C before the command's own handlers are set (the imports, the options) or after they
        # are gone: nothing is half-written then either. One line and 130, not Python's traceback.
        print("shade: interrupted; nothing half-written", file=sys.stderr)
        rc = 130
    if os.environ.get("SHADE_FULL_EXIT", "").strip() not in ("", "0"):
        raise SystemExit(rc)
    import atexit
    import signal

    # The command has finished and its files are in place: a Ctrl-C during the teardown changes nothing,
    # and raised inside an atexit handler it would print a traceback ("Exception ignored in atexit").
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import contextlib
    import logging

    atexit._run_exitfuncs()  # what sys.exit would run first (wgpu's poller thread, resource files)
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed pipe (| head): nothing more to say
            stream.flush()
    os._exit(rc)
