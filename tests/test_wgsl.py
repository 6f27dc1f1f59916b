"""The WGSL loader resolves includes once, fails loudly on unknown names, and every model compiles."""

import pytest
from renderer.wgsl import WgslIncludeError, load_wgsl

from renderer import wgsl

MODELS = ["flat", "gouraud", "phong"]


@pytest.mark.parametrize("name", MODELS)
def test_includes_resolve_once(name):
    src = load_wgsl(name)
    assert "#include" not in src
    assert src.count("fn lighting(") == 1
    assert src.count("struct Camera {") == 1
    assert src.count("var<uniform> u_lights") == 1


def test_the_lighting_equation_lives_in_one_file():
    for name in MODELS:
        text = (wgsl.resources.files(wgsl).joinpath(f"{name}.wgsl")).read_text()
        assert "fn lighting(" not in text and "pow(" not in text


def test_unknown_include_names_itself_and_the_includer(tmp_path, monkeypatch):
    monkeypatch.setattr(wgsl, "_read", _fake_reader({"main": "#include <nope>\n"}))
    load_wgsl.cache_clear()
    try:
        with pytest.raises(WgslIncludeError, match=r"main.wgsl: unknown WGSL include <nope>"):
            load_wgsl("main")
    finally:
        load_wgsl.cache_clear()


def test_malformed_include_is_an_error(monkeypatch):
    monkeypatch.setattr(wgsl, "_read", _fake_reader({"main": '#include "lighting.wgsl"\n'}))
    load_wgsl.cache_clear()
    try:
        with pytest.raises(WgslIncludeError, match="malformed include"):
            load_wgsl("main")
    finally:
        load_wgsl.cache_clear()


def _fake_reader(files):
    def read(name, included_from):
        if name not in files:
            raise WgslIncludeError(f"{included_from}: unknown WGSL include <{name}>")
        return files[name]

    return read


@pytest.mark.parametrize("name", MODELS)
def test_every_model_compiles_and_keeps_its_qualifiers(name):
    from renderer.gpu.device import get_device

    src = load_wgsl(name)
    get_device().create_shader_module(label=name, code=src)  # raises on a WGSL error
    if name == "flat":
        assert "@interpolate(flat)" in src
    if name == "gouraud":
        assert "@interpolate(perspective)" in src
