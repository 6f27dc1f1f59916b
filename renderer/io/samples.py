"""The sample meshes (spot, the milk truck, …): where they are in a checkout and in an installed wheel, and
the INPUT names that reach them (``shade render spot``; ``meshes/spot.obj`` where no such file exists).

The folder is ``meshes/`` at the top of a checkout; a wheel ships the same files inside the package as
``renderer/meshes`` (pyproject.toml maps it, as it maps ``wgsl/``). Nothing is fetched: the files and
their licences are in the distribution.
"""

from pathlib import Path

MESH_SUFFIXES = (".obj", ".glb", ".gltf", ".stl", ".ply", ".off")


def folder() -> Path:
    """The sample meshes' folder: inside the installed package, else the checkout's ``meshes/``."""
    package = Path(__file__).resolve().parents[1]  # renderer/
    packaged = package / "meshes"
    return packaged if packaged.is_dir() else package.parent / "meshes"


def samples() -> dict[str, Path]:
    """Name (the file's stem, lower case) → path of each sample mesh file."""
    where = folder()
    if not where.is_dir():
        return {}
    files = sorted(p for p in where.iterdir() if p.suffix.lower() in MESH_SUFFIXES and p.is_file())
    return {p.stem.lower(): p for p in files}


def find(path: Path) -> Path | None:
    """The sample an INPUT that is not a file names: a bare name (``spot``, any case) or a path whose
    folder is ``meshes`` and whose file is a sample's (``meshes/spot.obj`` outside a checkout)."""
    if path.exists():
        return None
    found = samples()
    if not path.suffix and len(path.parts) == 1:
        return found.get(path.name.lower())
    if path.parent.name == "meshes":
        match = found.get(path.stem.lower())
        return match if match is not None and match.name == path.name else None
    return None
