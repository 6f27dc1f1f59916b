"""The precompiled wgpu FFI (renderer/gpu/ffi_cache.py): same images bit for bit, a safe fallback for
everything that can go wrong, atomic creation under concurrency, and a home folder that cannot be used.

The hook acts once per process, when wgpu's backend is first imported, so each case runs in a child
Python with its own cache folder (XDG_CACHE_HOME in tmp_path); the pure parts run in-process.
"""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import cffi
import numpy as np
import pytest

from renderer.gpu import ffi_cache

ROOT = Path(__file__).resolve().parent.parent

# Renders the golden test scenes under every model (and one with MSAA) to a .npz of float32 images,
# then prints ffi_cache.status() as its last line.
RENDER_ALL = textwrap.dedent(
    """
    import sys
    import numpy as np
    from renderer.gpu import ffi_cache
    from renderer.scene.materials import ShadingModel
    from renderer.gpu.offscreen_render import render_array
    from renderer.io.scene_file import load_default_scene, load_scene_file, scene_for_mesh

    root = sys.argv[2]
    scenes = {
        "default": lambda: load_default_scene(),
        "torus_cube": lambda: load_scene_file(f"{root}/tests/scenes/torus_cube.toml"),
        "spot": lambda: scene_for_mesh(f"{root}/meshes/spot.obj"),
        "featuretype": lambda: scene_for_mesh(f"{root}/meshes/featuretype.STL", "area", 30.0),
        "truck": lambda: scene_for_mesh(f"{root}/meshes/CesiumMilkTruck.glb"),
    }
    out = {}
    for name, make in scenes.items():
        for model in ShadingModel:
            out[f"{name}_{model.value}"] = render_array(make(), (96, 64), model=model)
    out["default_msaa4"] = render_array(load_default_scene(), (96, 64), msaa=4)
    np.savez(sys.argv[1], **out)
    print(ffi_cache.status())
    """
)

# Imports wgpu's backend (the hook's moment) without making a device, and prints the status.
IMPORT_BACKEND = (
    "from renderer.gpu import ffi_cache; import wgpu.backends.wgpu_native; print(ffi_cache.status())"
)


def child(code: str, tmp_path: Path, *args: str, **env: str) -> subprocess.CompletedProcess:
    environment = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    environment.pop(ffi_cache.ENV_SWITCH, None)
    environment.update(env)
    r = subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=environment,
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stderr
    return r


def cache_files(tmp_path: Path) -> list[Path]:
    return sorted((tmp_path / "cache" / "shade").glob("*"))


def test_images_are_bit_identical_with_and_without_the_precompiled_ffi(tmp_path):
    cached = child(RENDER_ALL, tmp_path, str(tmp_path / "cached.npz"), str(ROOT))
    inline = child(RENDER_ALL, tmp_path, str(tmp_path / "inline.npz"), str(ROOT), SHADE_FFI_CACHE="0")
    assert "precompiled" in cached.stdout.splitlines()[-1]
    assert "in-line" in inline.stdout.splitlines()[-1] and "SHADE_FFI_CACHE=0" in inline.stdout
    a, b = np.load(tmp_path / "cached.npz"), np.load(tmp_path / "inline.npz")
    assert sorted(a.files) == sorted(b.files) and len(a.files) == 16
    for name in a.files:
        assert a[name].dtype == np.float32 and a[name][..., 3].any(), name  # something was drawn
        assert a[name].tobytes() == b[name].tobytes(), f"{name} differs with the precompiled FFI"


def test_second_process_loads_what_the_first_generated(tmp_path):
    first = child(IMPORT_BACKEND, tmp_path, SHADE_DEBUG_FFI="1")
    second = child(IMPORT_BACKEND, tmp_path, SHADE_DEBUG_FFI="1")
    assert "generated and loaded" in first.stdout
    assert "(loaded in" in second.stdout
    assert "shade: debug: wgpu FFI: precompiled" in second.stderr  # the debug variable says it, once
    assert second.stderr.count("wgpu FFI") == 1
    [path] = cache_files(tmp_path)
    assert path.name.startswith(f"wgpu-0.32.0-cffi-{cffi.__version__}-")
    assert path.read_text().endswith("# shade: end\n")


def test_a_damaged_cache_file_is_made_again(tmp_path):
    child(IMPORT_BACKEND, tmp_path)
    [path] = cache_files(tmp_path)
    good = path.read_text()
    path.write_text(good[: len(good) // 2])  # as a full disk might leave it, written by something else
    r = child(IMPORT_BACKEND, tmp_path)
    assert "precompiled" in r.stdout and "generated and loaded" in r.stdout
    assert path.read_text() == good


@pytest.mark.parametrize(
    ("patch", "reason", "render"),
    [
        ("ffi_cache.TESTED_WGPU = ()", "is not one this hook was tested with", False),
        # wgpu's _ffi.py declares something else than the header the cache was made from
        (
            "real = ffi_cache.wgpu_header; ffi_cache.wgpu_header = lambda: real() + 'typedef int extra_t;'",
            "declared something other than the cached header",
            False,
        ),
        # the precompiled FFI breaks inside wgpu's _ffi.py: _ffi.py runs again the normal way
        (
            "ffi_cache._precompiled = lambda header: (object(), 'nowhere', 'made up')",
            "the precompiled FFI failed in wgpu's _ffi.py",
            True,
        ),
    ],
)
def test_anything_unexpected_takes_wgpus_normal_path(tmp_path, patch, reason, render):
    """wgpu's backend then has its ordinary in-line FFI (and, after a failed first try, still renders)."""
    draw = "from renderer.gpu.offscreen_render import render_array; from renderer.io.scene_file import "
    draw += "load_default_scene; assert render_array(load_default_scene(), (48, 24))[..., 3].any()"
    code = textwrap.dedent(
        f"""
        import cffi
        from renderer.gpu import ffi_cache
        {patch}
        import wgpu.backends.wgpu_native as backend
        assert type(backend.ffi) is cffi.FFI and backend._ffi.FFI is cffi.FFI
        {draw if render else ""}
        print(ffi_cache.status())
        """
    )
    r = child(code, tmp_path, SHADE_DEBUG_FFI="1")
    assert "in-line" in r.stdout and reason in r.stdout, r.stdout
    assert r.stderr.count("shade: debug: wgpu FFI: in-line") == 1 and "Traceback" not in r.stderr


def test_processes_starting_at_once_share_one_cache_file(tmp_path):
    """Four children wait for a start signal, then all find no cache and generate it at the same time."""
    go = tmp_path / "go"
    code = f"import os, time\nwhile not os.path.exists({str(go)!r}): time.sleep(0.002)\n{IMPORT_BACKEND}"
    environment = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    environment.pop(ffi_cache.ENV_SWITCH, None)
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=environment,
            cwd=ROOT,
        )
        for _ in range(4)
    ]
    go.touch()
    results = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), [err for _, err in results]
    assert all("precompiled" in out for out, _ in results), results
    assert sum("generated" in out for out, _ in results) >= 1
    [path] = cache_files(tmp_path)  # one file, no temporary leftovers
    assert path.suffix == ".py" and path.read_text().endswith("# shade: end\n")


def test_an_unusable_home_uses_a_private_temporary_cache(tmp_path):
    not_a_folder = tmp_path / "home-is-a-file"
    not_a_folder.write_text("")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    code = textwrap.dedent(
        """
        from renderer.gpu import ffi_cache
        from renderer.gpu.offscreen_render import render_array
        from renderer.io.scene_file import load_default_scene
        assert render_array(load_default_scene(), (48, 24))[..., 3].any()
        print(ffi_cache.status())
        """
    )
    r = child(code, tmp_path, HOME=str(not_a_folder), XDG_CACHE_HOME="", TMPDIR=str(tmp))
    assert f"precompiled {tmp}/shade-cache-{os.getuid()}/wgpu-" in r.stdout
    assert (tmp / f"shade-cache-{os.getuid()}").stat().st_mode & 0o777 == 0o700


def test_cache_folder_refuses_a_temporary_folder_others_can_write(tmp_path, monkeypatch):
    not_a_folder = tmp_path / "home-is-a-file"
    not_a_folder.write_text("")
    monkeypatch.setenv("HOME", str(not_a_folder))
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    shared = tmp_path / f"shade-cache-{os.getuid()}"
    shared.mkdir()
    shared.chmod(0o777)  # anyone could plant a module there: not used
    assert ffi_cache.cache_folder() is None
    shared.chmod(0o700)
    assert ffi_cache.cache_folder() == shared
    shared.rmdir()
    shared.write_text("")  # a file where the folder should be
    assert ffi_cache.cache_folder() is None


def test_the_stand_in_picks_precompiled_only_for_exactly_the_cached_header():
    precompiled = object()
    exact = ffi_cache._StandIn(cffi.FFI, precompiled, "typedef int a_t;")
    exact.cdef("typedef int a_t;")
    exact.set_source("wgpu.h", None)
    assert exact.resolve() is precompiled
    other = ffi_cache._StandIn(cffi.FFI, precompiled, "typedef int a_t;")
    other.cdef("typedef int b_t;")
    real = other.resolve()
    assert isinstance(real, cffi.FFI) and "typedef b_t" in real._parser._declarations
    twice = ffi_cache._StandIn(cffi.FFI, precompiled, "typedef int a_t;")
    twice.cdef("typedef int a_t;")
    twice.cdef("typedef int c_t;")  # two declarations: not what the cache holds
    assert isinstance(twice.resolve(), cffi.FFI)
