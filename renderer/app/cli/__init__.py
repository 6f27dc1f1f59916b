"""The ``shade`` command line: one module per command (``add_parser(sub)`` and ``run(args)``); this module
builds the parser and turns every error into one line. The work happens in the other packages."""

import argparse
import contextlib
import os
import signal
import sys

from renderer.app.cli import (
    batch,
    bench,
    common,
    compare,
    demo,
    diff,
    meshes,
    render,
    stress,
    turntable,
    web,
    wgsl,
)

COMMANDS = {
    m.__name__.rsplit(".", 1)[1]: m
    for m in (render, compare, diff, demo, turntable, web, batch, bench, stress, wgsl, meshes)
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
        print(adapter_line())
        parser.exit()


def adapter_line() -> str:
    """``adapter: <device> (<backend>, <driver>)``, the GPU adapter renders run on; or why there is none
    (still exit 0: the versions above are what --version is for)."""
    from renderer.errors import ShadeError

    try:
        from renderer.gpu.device import adapter_summary

        return f"adapter: {adapter_summary()}"
    except ShadeError as exc:
        return f"adapter: none ({exc})"


def build_parser() -> common.Parser:
    parser = common.Parser(prog="shade", description="Flat, Gouraud and Phong shading on wgpu.")
    parser.add_argument(
        "--version",
        action=_VersionAction,
        help="show shade's, wgpu-py's and Python's versions and the GPU adapter, and exit",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=common.Parser)
    for module in COMMANDS.values():
        module.add_parser(sub)
    return parser


@contextlib.contextmanager
def _quiet_numpy():
    """No NumPy floating-point warnings on stderr while a command runs: every result that matters is
    checked for NaN and Inf and refused in one line naming the input, so a RuntimeWarning (an overflow
    in the norm of a hostile normal, say) would only print two misleading lines before that one."""
    import warnings

    import numpy as np

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"numpy(\.|$)")
        yield


def _quiet_gpu_finalizers() -> None:
    """After a signal has ended the command: a GPU object whose making the signal cut short (wgpu-py's
    ``__init__`` stopped before it set ``_internal``) fails in its ``__del__`` once the signal's exception
    is freed, and Python printed that, "Exception ignored in ... __del__" and a traceback, after the
    command's one line (seen under load: shade batch, SIGTERM). The command is over and its files are
    whole: what wgpu's finalizers raise from now on is dropped; anything else is still printed."""
    printed = sys.unraisablehook

    def hook(unraisable) -> None:
        if (getattr(unraisable.object, "__module__", None) or "").partition(".")[0] != "wgpu":
            printed(unraisable)

    sys.unraisablehook = hook


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    from renderer.io.writer import Terminated, signal_cleanup

    try:
        if "SHADE_HEAP" in os.environ:
            # Checked before the command starts: bench speed's cold starts and a local cluster's workers
            # are children that would each end on it with a traceback, before this process made a device.
            from renderer.gpu.heap import choice

            choice(os.environ)
        with signal_cleanup(), _quiet_numpy():  # SIGINT/SIGTERM remove temporaries, then end the command
            return COMMANDS[args.command].run(args)
    except common.ShadeError as exc:
        message = str(exc)
        if len(message) > 400 or "\n" in message:  # one line, whatever a message echoed
            message = message.replace("\n", " ")
            message = message if len(message) <= 400 else f"{message[:300]} … {message[-80:]}"
        print(f"shade: error: {message}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (| head): stop quietly, as other command-line tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:  # a file or folder the OS refused: one line, like every other error
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"shade: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except RecursionError:  # a structure nested beyond reason (TOML, glTF) that a library walked
        print("shade: error: input nested too deeply to read", file=sys.stderr)
        return 1
    except MemoryError:
        print("shade: error: out of memory (try a smaller --size or a coarser mesh)", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        _quiet_gpu_finalizers()
        print("shade: interrupted; nothing half-written", file=sys.stderr)
        return 130
    except Terminated as exc:
        _quiet_gpu_finalizers()
        how = "hung up" if exc.signum == getattr(signal, "SIGHUP", None) else "terminated"
        print(f"shade: {how}; nothing half-written", file=sys.stderr)
        return 128 + exc.signum
