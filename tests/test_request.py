"""One request, one set of rules (renderer/io/request.py) and one output table (renderer/io/outputs.py):
``shade render``, a batch job and ``shade.render`` accept and refuse the same values, each naming where
the value came from; every part that handles outputs agrees with the table. No GPU: nothing is drawn."""

import argparse
import math
from pathlib import Path

import pytest

import renderer as shade
from renderer.api import render_request
from renderer.app import jobs
from renderer.app.cli import build_parser
from renderer.errors import ShadeError
from renderer.io import image_io, outputs, request
from renderer.io.request import CameraOptions, Request
from renderer.scene.materials import ShadingModel


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def _choices(parser: argparse.ArgumentParser, option: str):
    action = next(a for a in parser._actions if option in a.option_strings)
    return tuple(action.choices)


@pytest.mark.parametrize(
    "command, option, rule",
    [
        ("render", "--model", request.MODELS),
        ("render", "--interpolation", request.INTERPOLATIONS),
        ("render", "--normals", request.NORMALS),
        ("render", "--rasterizer", request.RASTERIZERS),
        ("render", "--scanline-mode", request.SCANLINE_MODES),
        ("render", "--png-bits", request.PNG_BITS),
        ("batch", "--interpolation", request.INTERPOLATIONS),
        ("batch", "--normals", request.NORMALS),
        ("batch", "--rasterizer", request.RASTERIZERS),
        ("batch", "--png-bits", request.PNG_BITS),
        ("web", "--normals", request.NORMALS),
        ("turntable", "--model", request.MODELS),
    ],
)
def test_the_command_line_offers_the_request_rules_choices(command, option, rule):
    assert _choices(_subparser(command), option) == tuple(rule)


def test_the_rules_come_from_their_owners():
    from renderer.io.mesh_files import FILE_NORMALS

    assert request.MODELS == tuple(m.value for m in ShadingModel) == ("flat", "gouraud", "phong")
    assert FILE_NORMALS is request.NORMALS
    assert str(request.FOV) == "[0.01, 179] degrees" and str(request.CREASE_DEGREES) == "(0, 180] degrees"
    assert 0.01 in request.FOV and 179.0 in request.FOV and 179.5 not in request.FOV
    assert 180.0 in request.CREASE_DEGREES and 0.0 not in request.CREASE_DEGREES
    assert math.nan not in request.FOV and math.nan not in request.CREASE_DEGREES


def _cli_error(argv: list[str], capsys) -> str:
    parser = build_parser()
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(argv)
    assert exc.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def _job_error(table: dict) -> str:
    with pytest.raises(ShadeError) as exc:
        jobs.expand(table, "jobs.toml: jobs[0]", Path.cwd())
    return str(exc.value)


def _api_error(model=None, rasterizer=None) -> str:
    with pytest.raises(ShadeError) as exc:
        render_request(shade.Scene(), None, model, None, "color", None, 1, rasterizer=rasterizer)
    return str(exc.value)


@pytest.mark.parametrize(
    "cli, job, rule",
    [
        (["render", "--fov", "179.5"], {"fov": 179.5}, "[0.01, 179] degrees"),
        (["render", "--crease", "0"], {"crease": 0}, "(0, 180] degrees"),
        (["batch", "--crease", "181"], {"crease": 181}, "(0, 180] degrees"),
        (["render", "--msaa", "2"], {"msaa": 2}, "1 or 4"),
        (["render", "--view", "0,91"], {"view": [0, 91]}, "[-90, 90]"),
        (["render", "--model", "toon"], {"model": "toon"}, "gouraud"),
        (["batch", "--models", "toon"], {"model": ["phong", "toon"]}, "flat"),
        (["render", "--rasterizer", "ray"], {"rasterizer": "ray"}, "hardware"),
        (["batch", "--png-bits", "12"], {"png_bits": 12}, "8"),
    ],
)
def test_the_command_line_and_a_job_refuse_the_same_values(cli, job, rule, capsys):
    assert rule in _cli_error(cli, capsys)
    message = _job_error(job)
    assert message.startswith("jobs.toml: jobs[0]: ") and rule in message and "\n" not in message


@pytest.mark.parametrize(
    "options, message",
    [
        ({"msaa": 2}, "msaa: must be 1 or 4, got 2"),
        ({"model": "toon"}, "model: must be one of flat, gouraud, phong; got 'toon'"),
        ({"rasterizer": "ray"}, "rasterizer: must be one of hardware, scanline; got 'ray'"),
    ],
)
def test_the_api_refuses_them_too(options, message):
    if "msaa" in options:
        with pytest.raises(ShadeError, match=message):
            render_request(shade.Scene(), None, None, None, "color", None, options["msaa"])
        return
    assert _api_error(**options) == message


def test_depth_normal_and_id_need_msaa_1_at_every_door():
    args = build_parser().parse_args(["render", "--msaa", "4", "--id-out", "i.npy"])
    from renderer.app.cli.render import request_of

    with pytest.raises(ShadeError, match=r"^--id-out: values at pixel centres.*use --msaa 1"):
        request_of(args)
    assert "depth, id: values at pixel centres" in _job_error(
        {"msaa": 4, "outputs": ["color", "depth", "id"]}
    )
    with pytest.raises(ShadeError, match=r"^normal: values at pixel centres, rendered with msaa=1 only"):
        render_request(shade.Scene(), None, None, None, ("color", "normals"), None, 4)
    with pytest.raises(ShadeError, match="values at pixel centres"):
        Request(msaa=4, outputs=("color", "depth"))
    assert Request(msaa=4).msaa == 4 and not Request(msaa=4).extras


def test_a_request_is_checked_when_made_and_normalised():
    r = Request(size=[64, 48], model="Phong", interpolation="linear", rasterizer="scanline")
    assert r.size == (64, 48) and r.model is ShadingModel.PHONG and r.rasterizer.value == "scanline"
    with pytest.raises(ShadeError, match=r"size\[0\] \(width\)"):
        Request(size=(0, 48))
    with pytest.raises(ShadeError, match="msaa: must be 1 or 4, got True"):
        Request(msaa=True)


def test_prepare_changes_nothing_it_is_not_asked_to_and_never_the_callers_scene():
    scene = shade.load(None)
    assert Request().prepare(scene) is scene  # nothing asked: the scene itself (its GPU caches kept)
    eye = (0.0, 1.0, 6.0)
    prepared = Request(camera=CameraOptions(fov=30.0, eye=eye), background=(0.1, 0.2, 0.3)).prepare(scene)
    # A shallow copy: the very nodes (and so their GPU caches) are shared; the list holding them is the
    # copy's own (a scene's roots are a TrackedList tied to that scene, renderer/scene/versions.py).
    assert prepared is not scene and len(prepared.roots) == len(scene.roots)
    assert all(a is b for a, b in zip(prepared.roots, scene.roots, strict=True))
    assert (
        prepared.camera.fov_y == 30.0
        and prepared.camera.eye == eye
        and prepared.background == (0.1, 0.2, 0.3)
    )
    assert scene.camera.fov_y != 30.0 and scene.background != (0.1, 0.2, 0.3)
    with pytest.raises(ShadeError, match=r"^camera options: "):
        Request(camera=CameraOptions(eye=(0.0, 0.0, 0.0), target=(0.0, 0.0, 0.0))).prepare(scene)


def test_a_framed_mesh_is_framed_again_for_the_requested_size_unless_a_camera_replaces_it():
    scene = shade.load("spot")
    portrait = Request(size=(48, 96)).prepare(scene)
    assert portrait.size == (48, 96) and portrait.camera != scene.camera and scene.size != (48, 96)
    camera = shade.Camera(eye=(0.0, 0.0, 5.0))
    kept = Request(size=(48, 96), camera=CameraOptions(camera=camera)).prepare(scene)
    assert kept.camera is camera and kept.size == scene.size


# --- the output table --------------------------------------------------------------------------------


def test_every_part_reads_the_output_table():
    from renderer.api import OUTPUTS
    from renderer.app.cli.render import OUTPUTS as FILES
    from renderer.gpu.pipelines import OUTPUT_FORMATS  # text only: importing it needs no device
    from renderer.gpu.views import BYTES_PER_PIXEL

    assert OUTPUTS == ("color", "depth", "normal", "id")
    assert tuple(image_io.PIL_FORMATS) == outputs.IMAGE_SUFFIXES
    assert {k: v.suffixes for k, v in outputs.KINDS.items()} == image_io.OUTPUT_SUFFIXES
    assert OUTPUT_FORMATS == ("r32float", "rgba32float", "r32sint")
    assert BYTES_PER_PIXEL == {"color": 16, "depth": 4, "normal": 12, "id": 4}
    assert jobs.OUTPUTS == {
        "color": ".png", "float": ".npy", "depth": ".depth.npy", "normal": ".normal.npy", "id": ".id.npy"
    }  # fmt: skip
    assert [f[1] for f in FILES] == [
        "-o",
        "--float-out",
        "--depth-out",
        "--normal-out",
        "--id-out",
        "--error-map",
    ]
    render = _subparser("render")
    for kind in outputs.EXTRA:
        assert kind.cli_option in render._option_string_actions
    assert outputs.canonical("colour") == "color" and outputs.canonical("ids") == "id"
    assert outputs.canonical("float") is None and outputs.canonical(3) is None
