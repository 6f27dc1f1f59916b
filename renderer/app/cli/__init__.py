"""The ``shade`` command line: one module per command (``add_parser(sub)`` and ``run(args)``); this module
builds the parser and turns every error into one line. The work happens in the other packages."""

import argparse
import sys

from renderer.app.cli import batch, bench, common, compare, demo, render, stress, turntable, web

# Set in the environment by entry() when it (not the user) chose OPENBLAS_NUM_THREADS=1.
BLAS_MARK = "SHADE_SET_OPENBLAS_NUM_THREADS"
COMMANDS = {
    m.__name__.rsplit(".", 1)[1]: m for m in (render, compare, demo, turntable, web, batch, bench, stress)
}


def version_line() -> str:
    from importlib.metadata import PackageNotFoundError, version

    from renderer import __version__

    try:
        wgpu_version = version("wgpu")
    except PackageNotFoundError:  # a source checkout without wgpu installed: still say shade's own
        wgpu_version = "not installed"
    return f"shade {__version__} (wgpu-py {wgpu_version}, Python {sys.version.split()[0]})"


class _VersionAction(argparse.Action):
    """``--version``, with the line made only when asked for: importlib.metadata (and the scan of every
    installed distribution behind ``version("wgpu")``) cost ~15 ms of every start otherwise."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_line())  # on stdout, as argparse's own version action does
        parser.exit()


def build_parser() -> common.Parser:
    parser = common.Parser(prog="shade", description="Flat, Gouraud and Phong shading on wgpu.")
    parser.add_argument(
        "--version", action=_VersionAction, help="show shade's, wgpu-py's and Python's versions and exit"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=common.Parser)
    for module in COMMANDS.values():
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return COMMANDS[args.command].run(args)
    except common.ShadeError as exc:
        print(f"shade: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (| head): stop quietly, as other command-line tools do
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:  # a file or folder the OS refused: one line, like every other error
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"shade: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("shade: interrupted", file=sys.stderr)


def entry() -> None:
    """The ``shade`` console script and ``python -m renderer``: ``main()`` in a process of its own.

    Two things only a process of its own may do, both for the cold start (docs/cffi-cold-start.md):

    - OpenBLAS starts one thread per core when NumPy is imported (tens of ms of CPU on a 2-core machine,
      more on larger ones); shade's NumPy work is elementwise and never waits on BLAS, so it asks for
      one — unless the environment already says otherwise.
    - After the command has returned, its files are closed and renamed into place; what is left is the
      interpreter's teardown (every module, wgpu's device and instance, Mesa's and LLVM's destructors):
      ~40 ms of CPU. Streams are flushed, atexit handlers run and logging is shut down, then the process
      ends with ``os._exit``. ``SHADE_FULL_EXIT=1`` keeps the ordinary teardown.
    """
    import os

    if "OPENBLAS_NUM_THREADS" not in os.environ:
        os.environ["OPENBLAS_NUM_THREADS"] = "1"
        os.environ[BLAS_MARK] = "1"  # says who set it: bench_cold gives its children the user's setting
    rc = main()
    if os.environ.get("SHADE_FULL_EXIT", "").strip() not in ("", "0"):
        raise SystemExit(rc)
    import atexit
    import contextlib
    import logging

    atexit._run_exitfuncs()  # what sys.exit would run first (wgpu's poller thread, resource files)
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed pipe (| head): nothing more to say
            stream.flush()
    os._exit(rc)
