"""Property tests: mutated mesh files and scene dicts either render a finite image or raise the
project's own ShadeError — never another exception, never a NaN pixel."""

import copy
import os
import tomllib

import numpy as np
from conftest import ROOT
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from renderer.errors import ShadeError
from renderer.gpu.offscreen_render import render_array
from renderer.io.scene_file import scene_for_mesh, scene_from_dict

OBJ = (
    b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0.5\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n"
    b"f 1//1 2//2 3//3\nf 1//1 3//3 4//4\n"
)
STL = (ROOT / "meshes" / "featuretype.STL").read_bytes()[: 84 + 50 * 40]  # header + 40 facets
STL = STL[:80] + (40).to_bytes(4, "little") + STL[84:]
SEEDS = {".obj": OBJ, ".stl": STL}
# SHADE_FUZZ_EXAMPLES=2000 for a long run; the suite's default keeps it to a few seconds.
SETTINGS = settings(
    max_examples=int(os.environ.get("SHADE_FUZZ_EXAMPLES", "60")),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
    # The same examples on every run, so CI cannot turn red by chance; SHADE_FUZZ_EXAMPLES explores more.
    derandomize=True,
    database=None,
)


def _check(make_scene):
    """Loading or rendering may refuse with a ShadeError (the CLI prints it as one line); whatever
    renders must be finite."""
    try:
        img = render_array(make_scene(), (32, 24))
    except ShadeError:
        return
    assert np.isfinite(img).all()


@st.composite
def mutated_file(draw):
    suffix = draw(st.sampled_from(sorted(SEEDS)))
    data = bytearray(SEEDS[suffix])
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["truncate", "flip", "insert", "token"]))
        at = draw(st.integers(0, max(len(data) - 1, 0)))
        if kind == "truncate":
            data = data[:at]
        elif kind == "flip" and data:
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif kind == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=8))
        else:
            data[at:at] = draw(
                st.sampled_from([b" nan", b" inf", b" -1e39", b"\nf 1 2 99\n", b"\nv 1e300 0 0\n"])
            )
    return suffix, bytes(data)


@SETTINGS
@given(mutated_file())
def test_mutated_mesh_files(tmp_path_factory, case):
    suffix, data = case
    path = tmp_path_factory.mktemp("fuzz") / f"m{suffix}"
    path.write_bytes(data)
    _check(lambda: scene_for_mesh(path))


BASE = tomllib.loads((ROOT / "tests" / "scenes" / "torus_cube.toml").read_text())
BASE["nodes"][0]["mesh"]["major_segments"] = 8
BASE["nodes"][0]["mesh"]["minor_segments"] = 4
VALUES = st.one_of(
    st.integers(-3, 6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.booleans(),
    st.lists(st.floats(-10, 10), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


def _paths(d, prefix=()):
    """Every (path to a value) in a nested dict/list structure."""
    items = d.items() if isinstance(d, dict) else enumerate(d)
    for k, v in items:
        yield (*prefix, k)
        if isinstance(v, dict | list) and not (isinstance(v, list) and v and not isinstance(v[0], dict)):
            yield from _paths(v, (*prefix, k))


ALL_PATHS = list(_paths(BASE))


@SETTINGS
@given(
    st.lists(
        st.tuples(st.sampled_from(ALL_PATHS), st.sampled_from(["delete", "set", "extra"]), VALUES),
        min_size=1,
        max_size=3,
    )
)
def test_mutated_scene_dicts(edits):
    scene = copy.deepcopy(BASE)
    for path, op, value in edits:
        parent = scene
        try:
            for k in path[:-1]:
                parent = parent[k]
            if op == "delete":
                del parent[path[-1]]
            elif op == "set":
                parent[path[-1]] = value
            elif isinstance(parent, dict):
                parent["bogus_key"] = value
        except (KeyError, IndexError, TypeError):
            continue  # an earlier edit removed or replaced this path
    _check(lambda: scene_from_dict(scene, origin="fuzz", base=ROOT))
