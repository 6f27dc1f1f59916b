"""The WGSL loader resolves includes once and fails loudly on unknown names (every shader variant's module
compiling is tests/test_variants.py)."""

import pytest
from renderer.wgsl import WgslIncludeError, load_wgsl, resolve_includes

from renderer import wgsl
from renderer.shading.variants import variant

MODELS = ["flat", "gouraud", "phong"]


@pytest.mark.parametrize("name", MODELS)
def test_includes_resolve_once(name):
    src = variant(name, textured=True, outputs=True).source()
    assert "#include" not in src
    assert src.count("fn lighting(") == 1
    assert src.count("struct Camera {") == 1
    assert src.count("var<uniform> u_lights") == 1


def test_a_generated_module_resolves_like_a_file():
    text = "#include <lighting>\n#include <bindings>\nfn f() {}\n"
    src = resolve_includes(text, "<test>")  # bindings came with lighting: pasted once
    assert src.startswith(load_wgsl("lighting")) and src.count("var<uniform> u_lights") == 1
    assert src.endswith("\nfn f() {}\n")
    with pytest.raises(WgslIncludeError, match=r"<test>: unknown WGSL include <nope>"):
        resolve_includes("#include <nope>\n", "<test>")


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
