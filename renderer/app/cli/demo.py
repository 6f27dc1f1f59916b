"""``shade demo``: the window."""

import argparse
from pathlib import Path

from renderer.app.cli import common
from renderer.app.demo_keys import DEMO_KEYS


def add_parser(sub) -> None:
    d = sub.add_parser(
        "demo",
        help="a window showing the three models live (GLFW)",
        description="Open a window on INPUT (as for render; default: the built-in scene) drawn live by "
        "the same renderer as shade render.\n\n" + DEMO_KEYS,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    d.add_argument("input", nargs="?", type=Path, metavar="INPUT", help="scene .toml or mesh file")
    d.add_argument(
        "--size", type=common.size, default=(960, 540), metavar="WxH", help="window size (default 960x540)"
    )
    d.add_argument(
        "--script",
        metavar="ACTIONS",
        help="scripted input, e.g. 'key:2, orbit:30,0, zoom:0.8, resize:640x360, screenshot:a.png, quit'",
    )


def run(args) -> int:
    from renderer.app.demo import run_demo

    scene = common.load_input(args.input)
    return run_demo(scene, args.size, args.script)
