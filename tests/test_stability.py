"""Numerical stability: every case of the catalogue (renderer/measure/stress.py) passes on this GPU, the fixes
measurably matter (the same case with the fix switched off fails), and the real WGSL lighting function
meets its documented fallbacks on hostile inputs.
"""

import numpy as np
import pytest

from renderer.gpu.device import get_device
from renderer.gpu.probe import evaluate_lighting
from renderer.measure import stress
from renderer.oracle import reference
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Material

_results: dict = {}


def _run(name):
    if name not in _results:
        _results[name] = dict(stress.CASES)[name]()
    return _results[name]


@pytest.mark.parametrize("name", [name for name, _ in stress.CASES])
def test_case_passes(name):
    r = _run(name)
    assert r.precondition_met, f"{r.case}: precondition not met: {r.precondition}"
    assert r.nan_count == 0, f"{r.case}: {r.nan_count} non-finite pixels"
    assert r.worst_error <= r.tolerance, (
        f"{r.case}: worst error {r.worst_error:.3g} > {r.tolerance:g}; {r.detail}"
    )


@pytest.mark.parametrize(
    ("name", "at_least"),
    [("large-coordinates", 1e-2), ("depth", 0.3), ("degenerate", 1e-2), ("drift", 1e-5)],
)
def test_the_fix_is_what_makes_it_pass(name, at_least):
    """Switched off, each fix's case fails by a wide margin: the test would notice the fix regressing."""
    r = _run(name)
    assert r.before is not None and r.before >= at_least, f"{r.case}: before = {r.before}"
    assert r.before > 100 * max(r.worst_error, 1e-12) or r.worst_error == 0


def test_only_cases_with_a_switch_report_before_and_preconditions_fail_a_case_alone():
    switched = {"large-coordinates", "depth", "degenerate", "drift"}
    assert {name for name, _ in stress.CASES if _run(name).before is not None} == switched
    drift, direct = stress.incremental_drift()
    assert drift > 100 * direct  # the CPU comparison the drift row reports stays what it says
    unmet = stress.CaseResult("x", 0.0, 1.0, 0, precondition="p", precondition_met=False)
    assert not unmet.passed and "precondition not met: p" in stress.format_table([("x", unmet)])[1]


MATERIAL = Material(emissive=(0.01, 0.02, 0.03), ambient=(0.5, 0.5, 0.5), diffuse=(0.6, 0.5, 0.4),
                    specular=(0.4, 0.4, 0.4), shininess=20.0)  # fmt: skip
LIGHTS = [PointLight((1.0, 2.0, 3.0), (1.0, 0.9, 0.8), (0.5, 0.1, 0.02)), DirectionalLight((0.2, -1, 0.3))]


def test_shader_lighting_equals_the_float64_reference():
    rng = np.random.default_rng(0)
    p, n = rng.normal(size=(4096, 3)) * 3, rng.normal(size=(4096, 3))
    p32, n32 = p.astype(np.float32), n.astype(np.float32)
    gpu = evaluate_lighting(get_device(), p32, n32, MATERIAL, LIGHTS, (0.1, 0.1, 0.1), eye=(0.5, 0.2, 4.0))
    ref = reference.shade(p32.astype(float), n32.astype(float), (0.5, 0.2, 4.0), MATERIAL, LIGHTS, (0.1,) * 3)
    assert np.abs(gpu - ref).max() < 1e-5


def test_undefined_normals_face_the_viewer():
    """Zero, NaN and Inf normals shade as if N = V; huge and tiny normals as their direction."""
    p = np.tile([[0.3, -0.2, -2.0]], (6, 1)).astype(np.float32)
    v = -p[0] / np.linalg.norm(p[0])
    n = np.array([[0, 0, 0], [np.nan, 0, 1], [np.inf, 0, 0], [-np.inf, np.nan, 1], v * 1e20, v * 1e-20])
    gpu = evaluate_lighting(get_device(), p, n.astype(np.float32), MATERIAL, LIGHTS, (0.1, 0.1, 0.1))
    expected = reference.shade(p[:1].astype(float), v[None], (0, 0, 0), MATERIAL, LIGHTS, (0.1,) * 3)
    assert np.isfinite(gpu).all()
    np.testing.assert_allclose(gpu, np.repeat(expected, 6, axis=0), atol=2e-6)


def test_shininess_zero_means_zero_to_the_zero_is_one():
    """0⁰ = 1: with N·H = 0 exactly and n = 0 the specular term is the full ks (on the lit side)."""
    m = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0.25, 0.5, 1.0), shininess=0.0)
    # N = +Y; the eye sees the point from below (V = (0, −0.6, 0.8)) and the light shines from above
    # (L = (0, 0.6, 0.8)), so H = (0, 0, 1) ⟂ N while N·L > 0: pow(0, 0) on lavapipe would give 0.
    n = np.array([[0.0, 1.0, 0.0]], dtype=np.float32)
    p = np.array([[0.0, 1.2, -1.6]], dtype=np.float32)
    gpu = evaluate_lighting(get_device(), p, n, m, [DirectionalLight((0.0, -0.6, -0.8))], (0, 0, 0))
    np.testing.assert_allclose(gpu[0], [0.25, 0.5, 1.0], rtol=1e-6)
