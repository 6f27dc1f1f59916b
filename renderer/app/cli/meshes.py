"""``shade meshes``: where the sample meshes are, and the names that render them (``shade render spot``)."""

from renderer.errors import ShadeError


def add_parser(sub) -> None:
    sub.add_parser(
        "meshes",
        help="list the sample meshes shipped with shade and say where they are",
        description="Print the folder of the sample meshes (meshes/ in a checkout; inside the installed "
        "package after a wheel install) and each one's name and file. A name is an INPUT: "
        "'shade render spot'. Nothing is fetched; the licences are in the folder's README.md and licenses/.",
    )


def run(args) -> int:
    from renderer.io import samples

    where, found = samples.folder(), samples.samples()
    if not found:
        raise ShadeError(f"{where}: no sample meshes there (an install without its package data?)")
    print(where)
    width = max(len(name) for name in found) + 2
    for name, path in found.items():
        print(f"  {name:<{width}}{path.name}")
    return 0
