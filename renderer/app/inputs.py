"""What an INPUT names, as a Scene — the default scene, a scene file, a shipped scene's name, or a mesh
file framed for its render size — and the camera options (--fov, --view, --eye/--target/--up) applied to
it: the steps every command and every batch job share."""

from pathlib import Path

from renderer.errors import ShadeError


def load_input(
    path: Path | None,
    normals: str = "auto",
    crease: float | None = None,
    confine: Path | None = None,
    size: tuple[int, int] | None = None,
):
    """INPUT as a Scene: the default scene, a scene file, or a mesh file framed for ``size`` (the size it
    will be rendered at, when not its default: a portrait image must not crop the sides). ``confine``: the
    folder every mesh a scene file names must resolve inside (``--confine``)."""
    from renderer.io.paths import confined_root, confinement, show

    if path is not None and "\0" in str(path):
        raise ShadeError(f"{show(str(path))}: a path cannot contain a NUL byte")
    if confine is not None:
        confine = confined_root(confine)
    with confinement(confine):
        scene = _load_input(path, normals, crease, confine)
    if size:
        from renderer.scene.framing import frame_for_size

        frame_for_size(scene, size)
    return scene


def _load_input(path: Path | None, normals: str, crease: float | None, confine: Path | None):
    from renderer.io import scene_file
    from renderer.io.mesh_files import SUFFIXES
    from renderer.io.paths import short

    sample = _sample(path)
    if sample is not None:
        scene = _load_input(sample, normals, crease, confine)
        if len(path.parts) > 1:  # meshes/spot.obj outside a checkout: say which file was read
            scene.notes.append(f"{short(path)}: no such file here; read the sample mesh {short(sample)}")
        return scene
    if path is None or path.suffix.lower() == ".toml":
        if path is None:
            scene = scene_file.load_default_scene()
        else:
            scene = scene_file.load_scene_file(path, confine=confine)
        if normals != "auto" or crease is not None:
            scene.notes.append(
                "--normals and --crease apply to a mesh-file INPUT; in a scene file set "
                "normals and crease per node"
            )
        return scene
    if path.suffix.lower() in SUFFIXES:
        return scene_file.scene_for_mesh(path, normals, crease)
    if not path.exists():
        if not path.suffix and len(path.parts) == 1:  # a shipped scene's name: `shade demo three_colours`
            if str(path) not in scene_file.packaged_scenes():
                from renderer.io import samples

                scenes, meshes = ", ".join(scene_file.packaged_scenes()), ", ".join(samples.samples())
                raise ShadeError(
                    f"{short(path)}: no such file, nor a built-in scene ({scenes}) or sample mesh ({meshes})"
                )
            return scene_file.load_packaged_scene(str(path))
        raise ShadeError(f"{short(path)}: no such file")
    raise ShadeError(f"{short(path)}: not a scene (.toml) or mesh file ({', '.join(sorted(SUFFIXES))})")


def _sample(path: Path | None) -> Path | None:
    """The sample mesh an INPUT names when it is not a file: ``spot``, or ``meshes/spot.obj`` after a wheel
    install (a built-in scene's name wins: ``default``, ``three_colours``)."""
    from renderer.io import samples, scene_file

    if path is None or path.exists() or (len(path.parts) == 1 and str(path) in scene_file.packaged_scenes()):
        return None
    return samples.find(path)


def camera_options(args):
    """--fov, --view, --eye/--target/--up (a command's parsed options, each checked by its parser) as a
    request's ``CameraOptions``."""
    from renderer.io.request import CameraOptions

    return CameraOptions(fov=args.fov, view=args.view, eye=args.eye, target=args.target, up=args.up)


def apply_camera_options(scene, args) -> None:
    """Apply --fov, then --view (framing with that field of view), then --eye/--target/--up to ``scene``
    (in place; compare, turntable); checked before any rendering."""
    camera_options(args).apply(scene)
