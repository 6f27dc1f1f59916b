"""shade as it is really installed: a wheel built from the clone and installed into a clean virtual
environment outside it, with the sample meshes inside; and the batch extra (Dask, bokeh, tqdm) left out,
where rendering and an in-process batch need none of it."""

import os
import subprocess
import sys
import sysconfig
import textwrap
import tomllib
import zipfile
from pathlib import Path

import pytest
from conftest import MESHES, ROOT

BATCH_EXTRA = ("dask", "distributed", "bokeh", "tqdm")


def _tracked_files() -> list[str]:
    """What a clone holds: tracked files and new ones git does not ignore (the working tree as it is)."""
    run = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return [name for name in run.stdout.split("\0") if name and (ROOT / name).is_file()]


def _clone(where: Path) -> Path:
    """A copy of the clone's files (not its build folders, venv or git), to build from without writing
    into the checkout."""
    for name in _tracked_files():
        target = where / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes((ROOT / name).read_bytes())
    return where


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel pip builds from the clone (build isolation: setuptools from the pip cache)."""
    source = _clone(tmp_path_factory.mktemp("clone"))
    out = tmp_path_factory.mktemp("wheel")
    run = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "--disable-pip-version-check",
         "-w", out, "."],
        cwd=source, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    (built,) = out.glob("shade_wgpu-*.whl")
    return built


@pytest.fixture(scope="module")
def clean_venv(wheel, tmp_path_factory) -> Path:
    """A new venv outside the clone with the wheel installed by pip. Its dependencies are not downloaded
    again: a .pth adds this environment's site-packages *after* the venv's own, so ``renderer`` and the
    ``shade`` script can only come from the wheel (the editable install's hook there is never run: a path
    in a .pth is not a site folder, its .pth files are not read)."""
    venv = tmp_path_factory.mktemp("venv") / "shade-venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", venv], check=True, timeout=120)
    python = venv / "bin" / "python"
    run = subprocess.run(
        [sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index", "-q",
         "--disable-pip-version-check", wheel],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    purelib = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    (Path(purelib) / "zz_shade_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return venv


def _outside(tmp_path: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = os.defpath
    return env


@pytest.mark.wheel
def test_the_wheel_holds_the_package_shaders_and_sample_meshes(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in (
        "renderer/wgsl/lighting.wgsl",
        "renderer/io/scenes/default.toml",
        "renderer/app/page/page.js",
    ):
        assert name in names, name
    packaged = {n.removeprefix("renderer/meshes/") for n in names if n.startswith("renderer/meshes/")}
    shipped = {p.relative_to(MESHES).as_posix() for p in MESHES.rglob("*") if p.is_file()}
    assert packaged == shipped  # every sample, its MTL, texture, README and licences; nothing else
    assert not [n for n in names if n.startswith(("tests/", "docs/", "meshes/", "notebooks/"))]
    (metadata,) = [n for n in names if n.endswith(".dist-info/METADATA")]
    requirements = [
        line.split(":", 1)[1].strip()
        for line in zipfile.ZipFile(wheel).read(metadata).decode().splitlines()
        if line.startswith("Requires-Dist:")
    ]
    for name in ("dask", "bokeh", "tqdm"):  # only under the batch extra
        lines = [r for r in requirements if r.lower().startswith(name)]
        assert lines and all('extra == "batch"' in r for r in lines), (name, lines)


@pytest.mark.wheel
def test_spot_renders_from_a_wheel_installed_outside_the_clone(clean_venv, tmp_path):
    bin_ = clean_venv / "bin"
    env = _outside(tmp_path)
    where = subprocess.run(
        [bin_ / "python", "-c",
         "import renderer, renderer.io.samples as s; print(renderer.__file__); print(s.folder())"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    module, folder = where.stdout.split()
    assert Path(module).is_relative_to(clean_venv) and Path(folder).is_relative_to(clean_venv), where.stdout
    listing = subprocess.run(
        [bin_ / "shade", "meshes"], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert listing.returncode == 0 and listing.stdout.splitlines()[0] == folder
    assert "spot" in listing.stdout.split() and "spot.obj" in listing.stdout.split()
    # By name, and by the clone's path where no such file exists: both read the packaged spot, and the
    # image is the clone's own `shade render meshes/spot.obj`, byte for byte.
    args = ["--size", "64x48", "-q"]
    by_name = subprocess.run(
        [bin_ / "shade", "render", "spot", "-o", "name.png", *args], cwd=tmp_path, env=env,
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert by_name.returncode == 0 and by_name.stderr == "", by_name.stderr
    by_path = subprocess.run(
        [bin_ / "shade", "render", "meshes/spot.obj", "-o", "path.png", *args], cwd=tmp_path, env=env,
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert by_path.returncode == 0, by_path.stderr
    assert "shade: note: meshes/spot.obj: no such file here; read the sample mesh" in by_path.stderr
    clone = subprocess.run(
        [sys.executable, "-m", "renderer", "render", MESHES / "spot.obj", "-o", tmp_path / "clone.png",
         *args],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert clone.returncode == 0, clone.stderr
    reference = (tmp_path / "clone.png").read_bytes()
    assert (tmp_path / "name.png").read_bytes() == reference
    assert (tmp_path / "path.png").read_bytes() == reference


def test_dask_bokeh_and_tqdm_are_the_batch_extra():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    names = {"dask", "bokeh", "tqdm"}
    assert not [r for r in project["dependencies"] if r.split("[")[0].split(">")[0].strip() in names]
    batch = project["optional-dependencies"]["batch"]
    assert {r.split("[")[0].split(">")[0].strip() for r in batch} == names


def _without_the_batch_extra(code: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter where importing Dask, distributed, bokeh or tqdm fails, as it
    does where the batch extra is not installed."""
    prologue = f"import sys\nsys.modules.update(dict.fromkeys({BATCH_EXTRA!r}))\n"
    return subprocess.run(
        [sys.executable, "-c", prologue + textwrap.dedent(code)], cwd=cwd, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip


def test_render_and_an_in_process_batch_run_without_the_batch_extra(tmp_path):
    spot = MESHES / "spot.obj"
    run = _without_the_batch_extra(
        f"""
        from renderer.app.cli import main
        assert main(["render", {str(spot)!r}, "--size", "40x40", "-o", "render.png", "-q"]) == 0
        assert main(["batch", {str(spot)!r}, "--size", "40x40", "-o", "out", "-q"]) == 0
        loaded = [m for m in {BATCH_EXTRA!r} if sys.modules.get(m) is not None]
        assert not loaded, loaded
        """,
        tmp_path,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    (png,) = (tmp_path / "out").glob("*.png")
    assert png.read_bytes() == (tmp_path / "render.png").read_bytes()


@pytest.mark.parametrize("option", [["--workers", "2"], ["--scheduler", "tcp://127.0.0.1:1"]])
def test_workers_without_the_batch_extra_name_it_in_one_line(tmp_path, option):
    run = _without_the_batch_extra(
        f"""
        from renderer.app.cli import main
        sys.exit(main(["batch", {str(MESHES / "spot.obj")!r}, "-o", "out", "-q", *{option!r}]))
        """,
        tmp_path,
    )
    lines = run.stderr.strip().splitlines()
    assert run.returncode == 1 and len(lines) == 1, run.stderr
    assert (
        lines[0].startswith("shade: error: --workers/--scheduler need Dask")
        and "shade-wgpu[batch]" in lines[0]
    )
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").glob("*.png"))


def test_shade_render_never_imports_the_batch_extra(tmp_path):
    # With Dask installed (as here), nothing on the render path imports it: the bytes it would cost.
    run = subprocess.run(
        [sys.executable, "-c",
         "import sys\nfrom renderer.app.cli import main\n"
         "assert main(['render', '--size', '32x32', '-o', 'a.png', '-q']) == 0\n"
         f"print([m for m in {BATCH_EXTRA!r} if m in sys.modules])"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert run.returncode == 0 and run.stdout.strip() == "[]", run.stdout + run.stderr


def _wait_for_apt(lock: Path, wait: int) -> subprocess.CompletedProcess:
    env = dict(os.environ, SHADE_APT_LOCKS=str(lock), SHADE_APT_WAIT=str(wait))
    return subprocess.run(
        ["bash", "-c", "source ./bootstrap.sh && wait_for_apt"], cwd=ROOT, env=env, capture_output=True,
        text=True, timeout=120,
    )  # fmt: skip


def test_bootstrap_waits_for_a_held_package_lock_and_says_why_it_stops(tmp_path):
    # apt and dpkg take fcntl locks; hold one as they would, on a stand-in for /var/lib/dpkg/lock-frontend.
    import fcntl

    lock = tmp_path / "lock-frontend"
    lock.write_text("")
    free = _wait_for_apt(lock, 2)
    assert free.returncode == 0 and free.stderr == "", free.stderr
    with open(lock, "a") as held:
        fcntl.lockf(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        busy = _wait_for_apt(lock, 2)
    lines = busy.stderr.strip().splitlines()
    assert busy.returncode == 1, busy.stderr
    assert (
        lines[0]
        == "bootstrap: another apt or dpkg is running (the package lock is held); waiting up to 2s for it"
    )
    assert lines[-1].startswith("bootstrap: error: the package lock is still held after 2s")
    assert "Traceback" not in busy.stderr and "E: " not in busy.stderr
