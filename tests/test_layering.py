"""The architecture as a rule: which role folder of ``renderer/`` may import which, no circle of imports,
and no module importing from a folder nested inside its own (``app/cli/`` sits above ``app/``, as
``measure/peers/`` above ``measure/``: the deeper folder uses the shallower, never the reverse). No GPU.

Every ``import`` and ``from … import`` counts, also those inside functions (deferred for start-up time).
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "renderer"

# role -> roles it must never import. ``errors`` and ``wgsl`` are shared by all.
FORBIDDEN = {
    "scene": {"io", "gpu", "measure", "app"},
    "io": {"gpu", "measure", "app"},
    "shading": {"io", "gpu", "measure", "app"},
    "oracle": {"gpu", "measure", "app"},
    "gpu": {"measure", "app"},
    "measure": {"app"},
    "wgsl": {"io", "gpu", "measure", "app", "api"},
    # The public API is a facade over everything below the applications: only app may use it.
    "api": {"measure", "app"},
    # renderer.testing, the image-regression helper for users' tests: everything below the applications.
    "testing": {"app", "api"},
}
for _role in ("scene", "io", "shading", "oracle", "gpu", "measure"):
    FORBIDDEN[_role].add("api")
# Modules directly in renderer/: the shared error type and the package's lazy front door.
TOP_LEVEL = {"errors", "api", "wgsl", "testing", "__main__"}
# Only these roles may import wgpu itself: the GPU side, and the peers (other engines, own processes).
WGPU_ALLOWED = ("renderer.gpu", "renderer.measure.peers")


ROLES = {"scene", "io", "shading", "oracle", "gpu", "measure", "app"}


def role_of(module: str) -> str | None:
    """The role a ``renderer.…`` name belongs to; ``renderer`` itself and its lazy re-exported names
    (``from renderer import render``) are the public API."""
    parts = module.split(".")
    if parts[0] != "renderer":
        return None
    if len(parts) == 1 or (parts[1] not in ROLES and parts[1] not in TOP_LEVEL):
        return "api"
    return parts[1]


_DYNAMIC = {"import_module", "__import__"}


def imports_of(source: str, module: str, is_package: bool = False) -> list[tuple[int, str]]:
    """(line, imported module) for every import in the source, relative imports resolved (from a package's
    ``__init__`` one dot is the package itself), and ``importlib.import_module("…")``/``__import__("…")``
    with a literal name."""
    found = []
    package = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
            arg = node.args[0] if node.args else None
            if name in _DYNAMIC and isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                found.append((node.lineno, arg.value))
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[: len(package) - (node.level - 1)] + ([base] if base else []))
            # `from renderer.io import image_io` imports the module renderer.io.image_io; `from
            # renderer.io.image_io import to_8bit` the module renderer.io.image_io (resolve() finds it).
            found += [(node.lineno, f"{base}.{a.name}") for a in node.names]
    return found


def violations(source: str, module: str, is_package: bool = False) -> list[str]:
    role = role_of(module)
    bad = []
    for line, name in imports_of(source, module, is_package):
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
    # wgsl/ sits at the top level but is installed as renderer.wgsl: its loader is checked too.
    for path in sorted((ROOT / "wgsl").glob("*.py")):
        yield path, "renderer.wgsl" + ("" if path.stem == "__init__" else f".{path.stem}")


# The console entry points start the command line: the only modules below app/cli/ that may import it.
ENTRY_POINTS = {"renderer.__main__", "renderer.app.start"}


def resolve(name: str, modules) -> str | None:
    """The module an imported name lives in: the longest prefix of it that is one of ``modules``."""
    parts = name.split(".")
    while parts and ".".join(parts) not in modules:
        parts.pop()
    return ".".join(parts) or None


def module_graph() -> dict[str, set[str]]:
    """Each module of the package → the package's modules it imports."""
    paths = {module: path for path, module in all_modules()}
    graph = {}
    for module, path in paths.items():
        names = imports_of(path.read_text(), module, path.name == "__init__.py")
        graph[module] = {resolve(n, paths) for _, n in names} - {None, module}
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected parts of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while not part or part[-1] != v:
                part.append(stack.pop())
            if len(part) > 1:
                found.append(sorted(part))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def folder_of(module: str, packages: set[str]) -> str:
    return module if module in packages else module.rsplit(".", 1)[0]


def upward(graph: dict[str, set[str]], packages: set[str]) -> list[str]:
    """Imports from a module into a folder nested inside its own folder (renderer/'s own modules, the
    facade over every role, and the entry points excepted)."""
    bad = []
    for module, targets in sorted(graph.items()):
        here = folder_of(module, packages)
        if here == "renderer" or module in ENTRY_POINTS:
            continue
        for target in sorted(targets):
            if folder_of(target, packages).startswith(here + "."):
                bad.append(f"{module} imports {target}, from a folder above its own")
    return bad


def _packages() -> set[str]:
    return {module for path, module in all_modules() if path.name == "__init__.py"}


def test_no_circle_of_imports():
    found = circles(module_graph())
    assert not found, "circles of imports: " + "; ".join(" <-> ".join(c) for c in found)


def test_no_import_into_a_folder_above_its_own():
    bad = upward(module_graph(), _packages())
    assert not bad, "\n".join(bad)


def test_the_graph_rules_catch_what_they_name():
    graph = {"r.a.x": {"r.a.y"}, "r.a.y": {"r.a.z"}, "r.a.z": {"r.a.x"}, "r.a.w": {"r.a.x"}}
    assert circles(graph) == [["r.a.x", "r.a.y", "r.a.z"]]
    assert circles({"r.a.x": {"r.a.y"}, "r.a.y": set()}) == []
    packages = {"r.a", "r.a.cli"}
    assert upward({"r.a.job": {"r.a.cli.common"}}, packages) == [
        "r.a.job imports r.a.cli.common, from a folder above its own"
    ]
    assert upward({"r.a.cli.common": {"r.a.job"}, "r.a.cli": {"r.a.cli.common"}}, packages) == []
    assert resolve("renderer.io.image_io.to_8bit", {"renderer.io", "renderer.io.image_io"}) == (
        "renderer.io.image_io"
    )


def test_the_layering_holds():
    bad = [
        v
        for path, module in all_modules()
        for v in violations(path.read_text(), module, path.name == "__init__.py")
    ]
    assert not bad, "\n".join(bad)


def test_every_module_lives_in_a_role_folder():
    loose = [m for _, m in all_modules() if m.count(".") == 1 and m.split(".")[1] not in ROLES | TOP_LEVEL]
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
        ("renderer.scene.scene", "from renderer.api import render", "scene must not import api"),
        ("renderer.io.scene_file", "from renderer import render", "io must not import api"),
        ("renderer.io.scene_file", "import renderer", "io must not import api"),
        (
            "renderer.measure.bench",
            "import importlib\nimportlib.import_module('renderer.app.cli')",
            "outside app",
        ),
        ("renderer.scene.camera", "__import__('wgpu')", "imports wgpu"),
        ("renderer.wgsl", "from renderer.gpu import device", "wgsl must not import gpu"),
    ],
)
def test_a_forbidden_import_is_caught(module, source, expected):
    assert any(expected in v for v in violations(source, module))


def test_relative_imports_in_a_package_init_resolve_from_the_package():
    # In renderer/scene/__init__.py one dot is renderer.scene itself, two dots renderer.
    assert imports_of("from ..gpu import device", "renderer.scene", is_package=True) == [
        (1, "renderer.gpu.device")
    ]
    assert imports_of("from . import camera", "renderer.scene", is_package=True) == [
        (1, "renderer.scene.camera")
    ]
    assert any(
        "scene must not import gpu" in v
        for v in violations("from ..gpu import device", "renderer.scene", True)
    )


def test_allowed_imports_pass():
    assert not violations("from renderer.scene.camera import Camera\nimport numpy", "renderer.gpu.frame")
    assert not violations("from renderer.app.cli import main", "renderer.__main__")
