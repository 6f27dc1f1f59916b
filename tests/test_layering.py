"""The architecture as a rule: which role folder of ``renderer/`` may import which (no GPU needed).

Every ``import`` and ``from … import`` counts, also those inside functions (deferred for start-up time).
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "renderer"

# role -> roles it must never import. ``errors`` and ``wgsl`` are shared by all.
FORBIDDEN = {
    "scene": {"io", "gpu", "measure", "app"},
    "io": {"gpu", "measure", "app"},
    "shading": {"io", "gpu", "measure", "app"},
    "oracle": {"gpu", "measure", "app"},
    "gpu": {"measure", "app"},
    "measure": {"app"},
    "wgsl": {"io", "gpu", "measure", "app"},
}
# Only these roles may import wgpu itself: the GPU side, and the peers (other engines, own processes).
WGPU_ALLOWED = ("renderer.gpu", "renderer.measure.peers")


def role_of(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "renderer" else None


def imports_of(source: str, module: str) -> list[tuple[int, str]]:
    """(line, imported module) for every import in the source, relative imports resolved."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(module.split(".")[: -node.level] + ([base] if base else []))
            # `from renderer.io import image_io` imports the module renderer.io.image_io
            found += [(node.lineno, f"{base}.{a.name}" if base.count(".") < 2 else base) for a in node.names]
    return found


def violations(source: str, module: str) -> list[str]:
    role = role_of(module)
    bad = []
    for line, name in imports_of(source, module):
        target = role_of(name)
        if target == "app" and role != "app" and module != "renderer.__main__":
            bad.append(f"{module}:{line} imports {name}: nothing outside app imports the applications")
        elif target in FORBIDDEN.get(role, ()):
            bad.append(f"{module}:{line} imports {name}: {role} must not import {target}")
        if name.split(".")[0] == "wgpu" and not module.startswith(WGPU_ALLOWED):
            bad.append(f"{module}:{line} imports wgpu: only {', '.join(WGPU_ALLOWED)} may")
    return bad


def all_modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        yield path, ".".join(p for p in parts if p != "__init__")


def test_the_layering_holds():
    bad = [v for path, module in all_modules() for v in violations(path.read_text(), module)]
    assert not bad, "\n".join(bad)


def test_every_module_lives_in_a_role_folder():
    loose = [
        m
        for _, m in all_modules()
        if m.count(".") == 1
        and m not in {"renderer.__main__", "renderer.errors", "renderer.api"}
        and role_of(m) not in {*FORBIDDEN, "app"}
    ]
    assert not loose, f"modules outside a role folder: {loose}"


@pytest.mark.parametrize(
    ("module", "source", "expected"),
    [
        ("renderer.scene.camera", "from renderer.gpu.frame import Renderer", "scene must not import gpu"),
        (
            "renderer.io.scene_file",
            "def f():\n    import renderer.measure.stress",
            "io must not import measure",
        ),
        ("renderer.gpu.frame", "from renderer.measure import timing", "gpu must not import measure"),
        ("renderer.measure.bench", "from renderer.app.cli import main", "nothing outside app"),
        ("renderer.scene.scene", "import wgpu", "imports wgpu"),
        ("renderer.oracle.analytic", "from ..gpu import device", "oracle must not import gpu"),
    ],
)
def test_a_forbidden_import_is_caught(module, source, expected):
    assert any(expected in v for v in violations(source, module))


def test_allowed_imports_pass():
    assert not violations("from renderer.scene.camera import Camera\nimport numpy", "renderer.gpu.frame")
    assert not violations("from renderer.app.cli import main", "renderer.__main__")
