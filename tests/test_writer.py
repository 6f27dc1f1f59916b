"""The one output writer (renderer/io/writer.py): what it replaces, what it writes in place, what it
refuses, and that an exception, a full disk or a signal leaves every destination as it was (no GPU)."""

import os
import signal
import socket
import stat
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest
from PIL import Image

from renderer.errors import ShadeError
from renderer.io import image_io, writer
from renderer.io.writer import OutputSet, write_file

IMAGE = np.zeros((8, 8, 4), dtype=np.float32)
IMAGE[2:6, 2:6] = (0.5, 0.25, 1.0, 1.0)


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def root_can(cmd: list[str]) -> bool:
    return os.geteuid() == 0 and subprocess.run(cmd, capture_output=True).returncode == 0


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_new_files_get_the_umask_like_open(tmp_path, mask):
    old = os.umask(mask)
    try:
        image_io.save_png(tmp_path / "a.png", IMAGE)
        image_io.save_npy(tmp_path / "a.npy", IMAGE)
        with open(tmp_path / "plain", "w"):
            pass
    finally:
        os.umask(old)
    want = stat.S_IMODE(os.stat(tmp_path / "plain").st_mode)
    assert want == 0o666 & ~mask
    for name in ("a.png", "a.npy"):
        assert stat.S_IMODE(os.stat(tmp_path / name).st_mode) == want, name


def test_a_replaced_file_keeps_its_mode(tmp_path):
    path = tmp_path / "a.png"
    path.write_bytes(b"old")
    os.chmod(path, 0o640)
    image_io.save_png(path, IMAGE)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o640
    assert Image.open(path).format == "PNG"


@pytest.mark.parametrize(
    "suffix, fmt", [(".png", "PNG"), (".jpg", "JPEG"), (".jpeg", "JPEG"), (".webp", "WEBP"),
                    (".tif", "TIFF"), (".bmp", "BMP")],
)  # fmt: skip
def test_the_format_follows_the_extension(tmp_path, suffix, fmt):
    path = tmp_path / f"out{suffix}"
    image_io.save_image(path, IMAGE)
    img = Image.open(path)
    assert img.format == fmt and img.size == (8, 8)
    if fmt != "JPEG":  # lossless formats hold the exact 8-bit pixels
        np.testing.assert_array_equal(np.asarray(img.convert("RGB")), image_io.to_8bit(IMAGE))


def test_an_unknown_extension_is_refused_before_writing(tmp_path):
    with pytest.raises(ShadeError, match=r"out.xyz: unknown image format '.xyz'; use one of .png, .jpg"):
        image_io.check_image_output(tmp_path / "out.xyz")
    with pytest.raises(ShadeError, match=r"out: unknown image format ''"):
        image_io.check_image_output(tmp_path / "out")  # no extension: no format to trust
    with pytest.raises(ShadeError, match=r"the float image is written as \.npy"):
        image_io.check_float_output(tmp_path / "f.png")
    assert list(tmp_path.iterdir()) == []


def test_a_device_node_is_written_in_place_never_replaced(tmp_path):
    node = tmp_path / "devnode"
    if not root_can(["mknod", "-m", "666", str(node), "c", "1", "3"]):
        pytest.skip("mknod needs root")
    image_io.save_png(node, IMAGE)
    assert stat.S_ISCHR(os.lstat(node).st_mode)
    assert os.stat(node).st_rdev == os.makedev(1, 3)
    assert leftovers(tmp_path) == []


def test_dev_null_is_never_replaced():
    before = os.stat("/dev/null")
    image_io.save_png("/dev/null", IMAGE)
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino


def test_a_full_device_names_the_file():
    with pytest.raises(ShadeError, match=r"^/dev/full: cannot write \(No space left on device\)$"):
        image_io.save_png("/dev/full", IMAGE)


def test_a_fifo_gets_the_bytes_and_one_without_reader_does_not_hang(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(ShadeError, match="no process is reading this FIFO"):
        image_io.save_png(fifo, IMAGE)
    got = {}

    def read():
        with open(fifo, "rb") as f:
            got["data"] = f.read()

    # A daemon: were the write never to come, a reader blocked in open() must not keep the suite from ending.
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    deadline = time.monotonic() + 60  # a guard only: 200 tries of 10 ms assumed the thread ran within 2 s
    while True:  # until the reader has the FIFO open
        try:
            image_io.save_png(fifo, IMAGE)
            break
        except ShadeError:
            if time.monotonic() > deadline:
                raise
            threading.Event().wait(0.01)
    reader.join(60)
    assert got["data"][:8] == b"\x89PNG\r\n\x1a\n"
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_a_symlink_is_replaced_where_it_is_and_its_target_untouched(tmp_path, monkeypatch):
    import tempfile

    folders = []
    mkstemp = tempfile.mkstemp

    def recording(*args, **kwargs):
        folders.append(os.path.realpath(kwargs.get("dir")))
        return mkstemp(*args, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", recording)
    elsewhere, here = tmp_path / "elsewhere", tmp_path / "here"
    elsewhere.mkdir()
    here.mkdir()
    target = elsewhere / "passwd"
    target.write_bytes(b"precious")
    link = here / "out.png"
    link.symlink_to(target)
    image_io.save_png(link, IMAGE)
    assert target.read_bytes() == b"precious"
    assert sorted(os.listdir(elsewhere)) == ["passwd"]
    assert folders == [os.path.realpath(here)]  # the temporary was made beside the link, nowhere else
    assert not link.is_symlink() and Image.open(link).format == "PNG"


def test_refusals_are_one_line(tmp_path):
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(tmp_path / "sock"))
    try:
        for path, message in [
            (tmp_path, "is a folder"),
            (tmp_path / "sock", "is a socket"),
            (tmp_path / "nope" / "a.png", "output folder .* does not exist"),
            ("/dev/shade-does-not-exist", "does not exist"),
            (str(tmp_path / "a\0b.png"), "NUL byte"),
        ]:
            with pytest.raises(ShadeError, match=message) as exc:
                write_file(path, b"x")
            assert "\n" not in str(exc.value)
    finally:
        sock.close()
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    with pytest.raises(ShadeError, match="symbolic link loop"):
        write_file(loop, b"x")


def test_a_block_device_is_refused(tmp_path):
    node = tmp_path / "disk"
    if not root_can(["mknod", str(node), "b", "7", "0"]):
        pytest.skip("mknod needs root")
    with pytest.raises(ShadeError, match="is a block device"):
        write_file(node, b"x")


def test_a_set_writes_all_or_nothing(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.npy"
    a.write_bytes(b"good a")

    def broken(f):
        f.write(b"half")
        raise ValueError("encoder failed")

    with pytest.raises(ValueError), OutputSet() as out:
        out.add(a, b"new a")
        out.add(b, broken)
    assert a.read_bytes() == b"good a" and not b.exists()
    assert leftovers(tmp_path) == []
    with OutputSet() as out:
        out.add(a, b"new a")
        out.add(b, b"new b")
        assert a.read_bytes() == b"good a"  # nothing renamed before the set commits
    assert a.read_bytes() == b"new a" and b.read_bytes() == b"new b"


def test_one_file_named_twice_is_refused(tmp_path):
    (tmp_path / "x").mkdir()
    with OutputSet() as out:
        out.claim(tmp_path / "a.png", "-o")
        with pytest.raises(ShadeError, match=r"--error-map .*x/../a.png and -o .*a.png name the same file"):
            out.claim(tmp_path / "x" / ".." / "a.png", "--error-map")


@pytest.fixture
def tiny_disk(tmp_path):
    mnt = tmp_path / "disk"
    mnt.mkdir()
    if not root_can(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)]):
        pytest.skip("mounting a tmpfs needs root")
    yield mnt
    subprocess.run(["umount", str(mnt)], check=True)


def test_a_full_disk_keeps_the_old_file_and_names_the_file(tiny_disk):
    good = tiny_disk / "c.png"
    image_io.save_png(good, IMAGE)
    before = good.read_bytes()
    noise = np.random.default_rng(1).random((256, 256, 4)).astype(np.float32)  # ~190 KiB as PNG
    with pytest.raises(ShadeError, match=r"c.png: cannot write \(No space left on device\)"):
        image_io.save_png(good, noise)
    assert good.read_bytes() == before
    assert leftovers(tiny_disk) == []


SIGNAL_SCRIPT = """
import os, signal, sys
from renderer.io.writer import OutputSet
out_a, out_b, sig = sys.argv[1], sys.argv[2], int(sys.argv[3])

def slow(f):
    f.write(b"x" * 100_000)
    os.kill(os.getpid(), sig)  # arrives mid-write, as a Ctrl-C or a kill would
    f.write(b"y" * 100_000)

try:
    with OutputSet() as out:
        out.add(out_a, b"new a")
        out.add(out_b, slow)
except KeyboardInterrupt:
    sys.exit(130)
"""


@pytest.mark.parametrize("sig, rc", [(signal.SIGINT, 130), (signal.SIGTERM, None)])
def test_a_signal_mid_write_leaves_the_old_files_and_no_temporary(tmp_path, sig, rc):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    a.write_bytes(b"old a")
    b.write_bytes(b"old b")
    r = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(SIGNAL_SCRIPT), a, b, str(int(sig))], capture_output=True
    )
    # SIGTERM outside the shade command: the Terminated exception ends the process (status 1, no
    # traceback matters here); inside shade it is exit status 143 (test_cli_robust).
    if rc is not None:
        assert r.returncode == rc, r.stderr
    else:
        assert r.returncode != 0 and b"Terminated" in r.stderr
    assert a.read_bytes() == b"old a" and b.read_bytes() == b"old b"
    assert leftovers(tmp_path) == []


def test_stdout_gets_the_bytes_and_keeps_append_mode(tmp_path):
    out = tmp_path / "log"
    out.write_bytes(b"start\n")
    code = "import sys; from renderer.io.writer import write_file; write_file('/dev/stdout', b'PNGDATA')"
    with open(out, "ab") as f:
        subprocess.run([sys.executable, "-c", code], stdout=f, check=True)
    assert out.read_bytes() == b"start\nPNGDATA"
    assert writer.writes_stdout("/dev/stdout") and not writer.writes_stdout(tmp_path / "x.png")


@pytest.mark.parametrize("how", ["bytes", "stream", "by name"])
def test_every_temporary_is_fsynced_before_its_rename_and_the_folder_after(tmp_path, monkeypatch, how):
    """Durability, not only atomicity: a rename that reaches the disk before the file's data leaves an
    empty or torn file after a power cut. Each temporary's own descriptor is fsynced after its last byte
    and before the rename; the folder is fsynced after the renames. (Without these fsyncs every other
    test here still passes.)"""
    events: list[tuple] = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        events.append(("fsync", os.path.realpath(f"/proc/self/fd/{fd}"), os.fstat(fd).st_size))
        return real_fsync(fd)

    def replace(src, dst, **kwargs):
        events.append(("replace", os.path.realpath(src), os.path.realpath(dst)))
        return real_replace(src, dst, **kwargs)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    payload = b"x" * 70_000

    def stream(f):
        for i in range(0, len(payload), 10_000):
            f.write(payload[i : i + 10_000])

    def by_name(name):
        with open(name, "wb") as f:
            f.write(payload)

    content = {"bytes": payload, "stream": stream, "by name": writer.ByName(by_name)}[how]
    (tmp_path / "b.bin").write_bytes(b"old")  # one replaced, one new
    with OutputSet() as out:
        out.add(tmp_path / "a.bin", content)
        out.add(tmp_path / "b.bin", content)
    assert (tmp_path / "a.bin").read_bytes() == payload == (tmp_path / "b.bin").read_bytes()
    renames = [i for i, e in enumerate(events) if e[0] == "replace"]
    assert len(renames) == 2
    for i in renames:
        temp = events[i][1]
        synced = [j for j, e in enumerate(events[:i]) if e[0] == "fsync" and e[1] == temp]
        assert synced, f"{temp} renamed without an fsync of its own"
        assert events[synced[-1]][2] == len(payload)  # after the last byte, not before it
    folder = str(tmp_path.resolve())
    after = [e for e in events[renames[-1] :] if e[0] == "fsync"]
    assert any(e[1] == folder for e in after), "the folder is not fsynced after the renames"
