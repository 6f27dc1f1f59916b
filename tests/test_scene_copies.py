"""``copies`` in a scene file: a grid or a list of translations of one node, expanded into ordinary nodes
``name[i]`` that render byte for byte as the same nodes written out as tables; hostile counts and values
are one-line errors before anything is built."""

import numpy as np
import pytest

import renderer as shade
from renderer.errors import ShadeError
from renderer.io.scene_file import load_scene_file

HEAD = """size = [48, 48]
[camera]
eye = [1.5, 1.0, 9.0]
target = [1.5, 1.0, 0.0]
[[lights]]
position = [3.0, 4.0, 6.0]
"""
NODE = 'mesh = { shape = "icosphere", subdivisions = 1 }\nscale = [0.6, 0.6, 0.6]\n'
MATERIAL = "[nodes.material]\ndiffuse = [0.7, 0.3, 0.2]\n"


def _load(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(HEAD + text, encoding="utf-8")
    return load_scene_file(path)


def _written_out(translates) -> str:
    """The same nodes as one table each, translate = the copy's, computed independently here."""
    return "".join(
        f'[[nodes]]\nname = "ball[{i}]"\n{NODE}translate = [{x!r}, {y!r}, {z!r}]\n{MATERIAL}'
        for i, (x, y, z) in enumerate(translates)
    )


def _pixels(scene) -> np.ndarray:
    return shade.render(scene, dtype="uint8")


@pytest.mark.parametrize(
    "copies, translates",
    [
        (
            "copies = { grid = [2, 3, 1], spacing = [3.0, 1.0, 1.0] }",
            [(0.5 + 3.0 * ix, -0.5 + 1.0 * iy, 0.0) for iy in range(3) for ix in range(2)],
        ),
        (
            "copies = { translations = [[0.0, 0.0, 0.0], [2.5, 1.5, -1.0], [-0.5, 2.0, 0.5]] }",
            [(0.5, -0.5, 0.0), (3.0, 1.0, -1.0), (0.0, 1.5, 0.5)],
        ),
    ],
)
def test_copies_render_as_the_tables_written_out(tmp_path, copies, translates):
    compact = _load(
        tmp_path, f'[[nodes]]\nname = "ball"\n{NODE}translate = [0.5, -0.5, 0.0]\n{copies}\n{MATERIAL}'
    )
    tables = _load(tmp_path, _written_out(translates), "t.toml")
    got = [(n.name, n.translate) for n in compact.walk()]
    assert got == [(n.name, n.translate) for n in tables.walk()]
    assert len({id(n.material) for n in compact.walk()}) == len(translates)  # one material each
    image = _pixels(compact)
    assert (image[..., :3] > 0).any()  # the spheres are in view, not a blank pair of images
    assert np.array_equal(image, _pixels(tables))


def test_copies_under_a_parent_and_names_in_order(tmp_path):
    text = (
        '[[nodes]]\nname = "root"\ntranslate = [1.0, 0.0, 0.0]\n'
        f'[[nodes]]\nname = "b"\nparent = "root"\n{NODE}'
        "copies = { grid = [2, 1, 2], spacing = [1, 1, 1] }\n"
    )
    scene = _load(tmp_path, text)
    root = next(iter(scene.walk()))
    assert [(c.name, c.translate) for c in root.children] == [
        ("b[0]", (0.0, 0.0, 0.0)),
        ("b[1]", (1.0, 0.0, 0.0)),
        ("b[2]", (0.0, 0.0, 1.0)),
        ("b[3]", (1.0, 0.0, 1.0)),
    ]


@pytest.mark.parametrize(
    "copies, message",
    [
        ("{ grid = [2, 2, 2], spacing = [nan, 1, 1] }", r"nodes\[0\]\.copies\.spacing: expected 3 finite"),
        ("{ grid = [2, -1, 2], spacing = [1, 1, 1] }", r"0\]\.copies\.grid: each count must be at least 1"),
        ("{ grid = [2, 2.5, 2], spacing = [1, 1, 1] }", r"copies\.grid: expected \[nx, ny, nz\] integers"),
        ("{ grid = [1000, 1000, 1000], spacing = [1, 1, 1] }", r"grid: 1,000,000,000 copies: a scene holds"),
        ("{ grid = [2, 2, 2] }", r"copies\.spacing: missing"),
        ("{ grid = [2, 2, 2], spacing = [1, 1, 1], translations = [[0, 0, 0]] }", "give either grid"),
        ("{ spacing = [1, 1, 1] }", "give either grid"),
        ("{ translations = [] }", r"copies\.translations: expected a non-empty list"),
        ("{ translations = [[0, 0, 0], [1, inf, 0]] }", r"nodes\[0\]\.copies\.translations\[1\]: expected 3"),
        ("{ translations = [[0, 0, 0], [1, 2]] }", r"nodes\[0\]\.copies\.translations\[1\]: expected 3"),
        ("{ grid = [2, 1, 1], spacing = [1e30, 1, 1] }", r"copies\.grid: copy 1 lies beyond"),
        ("{ grid = [1, 1, 1], spacing = [1, 1, 1], count = 3 }", r"copies\.count: unknown key"),
        ("[1, 2, 3]", r"nodes\[0\]\.copies: expected a table"),
    ],
)  # fmt: skip
def test_hostile_copies_are_one_line_errors(tmp_path, copies, message):
    text = f'[[nodes]]\nname = "ball"\n{NODE}translate = [1e30, 0, 0]\ncopies = {copies}\n'
    if "1e30" not in copies:
        text = text.replace("translate = [1e30, 0, 0]\n", "")
    with pytest.raises(ShadeError, match=message) as info:
        _load(tmp_path, text)
    assert "\n" not in str(info.value)


def test_the_memory_estimate_refuses_copies_before_making_them(tmp_path, monkeypatch):
    monkeypatch.setenv("SHADE_MEMORY_LIMIT", str(10 * 2**20))  # 10 MiB: a few thousand nodes
    text = f'[[nodes]]\nname = "ball"\n{NODE}copies = {{ grid = [100, 100, 10], spacing = [1, 1, 1] }}\n'
    with pytest.raises(ShadeError, match=r"nodes\[0\]\.copies: 100,000 copies needs about .* use fewer"):
        _load(tmp_path, text)


def test_a_copied_node_is_no_parent_and_its_names_are_taken(tmp_path):
    copied = f'[[nodes]]\nname = "ball"\n{NODE}copies = {{ grid = [2, 1, 1], spacing = [1, 1, 1] }}\n'
    with pytest.raises(ShadeError, match=r"nodes\[1\]\.parent: node 'ball' has copies"):
        _load(tmp_path, copied + '[[nodes]]\nname = "kid"\nparent = "ball"\n')
    with pytest.raises(ShadeError, match=r"nodes\[1\]\.name: duplicate node name 'ball\[1\]'"):
        _load(tmp_path, '[[nodes]]\nname = "ball[1]"\n' + copied)
