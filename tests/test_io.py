"""Tests of hybridforce.io: atomic writes to regular files, in-place writes to anything else.

The promises (docs/reliability.md): a regular file is replaced atomically and
never left half-written; a device, FIFO or descriptor path is written in place
and never renamed over; a directory is refused; SIGTERM, SIGINT or an exception
during a write leave no temporary file; only SIGKILL can leave one.
"""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hybridforce import io as hio
from hybridforce.io import write_bytes_atomic, write_text_atomic, writes_in_place

REPO = Path(__file__).resolve().parents[1]
posix_only = pytest.mark.skipif(os.name != "posix", reason="POSIX devices, FIFOs and signals")


def leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.endswith(".tmp"))


def test_regular_file_is_replaced_and_no_temporary_file_remains(tmp_path: Path) -> None:
    path = tmp_path / "out.txt"
    write_text_atomic(path, "one\n")
    inode = path.stat().st_ino
    write_text_atomic(path, "two\n")
    assert path.read_text() == "two\n"
    assert path.stat().st_ino != inode  # a new file renamed over the old one
    assert leftovers(tmp_path) == []
    assert not writes_in_place(path)


def test_a_directory_is_refused_and_left_alone(tmp_path: Path) -> None:
    target = tmp_path / "dir"
    target.mkdir()
    with pytest.raises(IsADirectoryError):
        write_text_atomic(target, "x")
    assert target.is_dir() and list(target.iterdir()) == []
    assert leftovers(tmp_path) == []


@posix_only
def test_a_character_device_is_written_in_place_never_replaced(tmp_path: Path) -> None:
    """`mknod d c 1 3; hforce simulate --csv d` used to replace the device with a regular file."""
    device = tmp_path / "null"
    try:
        os.mknod(device, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except (PermissionError, OSError) as exc:
        pytest.skip(f"cannot create a device here: {exc}")
    assert writes_in_place(device)
    write_text_atomic(device, "t,x\n0,1\n")
    mode = device.stat().st_mode
    assert stat.S_ISCHR(mode) and os.major(device.stat().st_rdev) == 1
    assert leftovers(tmp_path) == []


@posix_only
def test_a_symlink_to_a_device_writes_the_device_in_place(tmp_path: Path) -> None:
    link = tmp_path / "link"
    link.symlink_to("/dev/null")
    assert writes_in_place(link)
    write_text_atomic(link, "data\n")
    assert link.is_symlink() and os.readlink(link) == "/dev/null"
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert leftovers(tmp_path) == []


@posix_only
def test_a_fifo_with_a_reader_is_written_in_place(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    try:
        write_bytes_atomic(fifo, b"hello\n")
        os.set_blocking(reader, True)
        assert os.read(reader, 100) == b"hello\n"
    finally:
        os.close(reader)
    assert stat.S_ISFIFO(fifo.stat().st_mode)
    assert leftovers(tmp_path) == []


@posix_only
def test_a_fifo_nobody_reads_is_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(OSError, match="no process is reading"):
        write_text_atomic(fifo, "x")
    assert stat.S_ISFIFO(fifo.stat().st_mode)
    assert leftovers(tmp_path) == []


@posix_only
def test_a_descriptor_path_writes_through_the_descriptor() -> None:
    """/dev/fd/N (like /dev/stdout) is written through the descriptor, at its offset."""
    r, w = os.pipe()
    try:
        assert writes_in_place(f"/dev/fd/{w}")
        write_text_atomic(f"/dev/fd/{w}", "through the pipe\n")
        os.close(w)
        w = -1
        assert os.read(r, 100) == b"through the pipe\n"
    finally:
        os.close(r)
        if w >= 0:
            os.close(w)


def test_an_exception_during_the_write_removes_the_temporary_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "out.txt"
    path.write_text("old\n")

    def interrupted(fd: int) -> None:
        raise KeyboardInterrupt  # Ctrl-C in the middle of the write

    monkeypatch.setattr(hio.os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_text_atomic(path, "new\n")
    assert path.read_text() == "old\n"
    assert leftovers(tmp_path) == []
    assert hio._IN_FLIGHT == set()


@posix_only
def test_signal_handlers_are_restored_after_a_write(tmp_path: Path) -> None:
    before = signal.getsignal(signal.SIGTERM)
    write_text_atomic(tmp_path / "out.txt", "x")
    assert signal.getsignal(signal.SIGTERM) is before


_SLOW_WRITER = textwrap.dedent(
    """
    import os, sys, time
    from hybridforce import io
    {setup}
    def slow_fsync(fd):
        print("writing", flush=True)
        time.sleep(60)
    io.os.fsync = slow_fsync
    io.write_text_atomic(sys.argv[1], "x" * 1000)
    print("finished", flush=True)
    """
)


def _start_slow_writer(target: Path, setup: str = "") -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-c", _SLOW_WRITER.format(setup=setup), str(target)],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stdout is not None
    assert proc.stdout.readline() == "writing\n"  # the temporary file exists now
    return proc


@posix_only
def test_sigterm_during_a_write_removes_the_temporary_file_and_kills(tmp_path: Path) -> None:
    target = tmp_path / "grid.csv"
    target.write_text("old\n")
    proc = _start_slow_writer(target)
    assert len(leftovers(tmp_path)) == 1
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == -signal.SIGTERM  # died of the signal, as by default
    assert leftovers(tmp_path) == []
    assert target.read_text() == "old\n"


@posix_only
def test_sigterm_with_a_python_handler_cleans_up_then_calls_it(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    setup = "import signal\nsignal.signal(signal.SIGTERM, lambda s, f: sys.exit(7))"
    proc = _start_slow_writer(target, setup)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 7
    assert leftovers(tmp_path) == []
    assert not target.exists()


@posix_only
def test_sigkill_can_leave_only_a_hidden_temporary_file(tmp_path: Path) -> None:
    """What docs/reliability.md documents: SIGKILL cannot be caught; it may leave .NAME.XXXXXXXX.tmp."""
    target = tmp_path / "out.txt"
    target.write_text("old\n")
    proc = _start_slow_writer(target)
    proc.kill()
    proc.wait(timeout=20)
    left = leftovers(tmp_path)
    assert len(left) == 1 and left[0].startswith(".out.txt.") and left[0].endswith(".tmp")
    assert target.read_text() == "old\n"  # never a half-written target


@pytest.mark.parametrize(
    "argv",
    [
        ["report", "{in}", "-o", "{in}"],
        ["simulate", "{in}", "--csv", "{in}"],
        ["simulate", "{in}", "--csv", "{link}"],
        ["design", "{in}", "-o", "{in}"],
        ["sweep", "--kc", "5", "--design", "{in}", "--csv", "{in}"],
        ["basin", "{in}", "--grid", "4", "--csv", "{in}"],
        ["noise", "{in}", "--runs", "2", "--csv", "{in}"],
    ],
    ids=lambda a: "-".join(x for x in a if not x.startswith("{"))[:40],
)
def test_no_output_may_name_an_input(tmp_path, argv):
    """An output named as an input (by path or through a symlink) is exit 2; the input is intact."""
    from typer.testing import CliRunner

    from hybridforce.cli.app import app

    src = Path(__file__).resolve().parents[1] / "configs" / "stiff.yaml"
    inp = tmp_path / "in.yaml"
    inp.write_bytes(src.read_bytes())
    (tmp_path / "link.yaml").symlink_to(inp)
    args = [a.format(**{"in": str(inp), "link": str(tmp_path / "link.yaml")}) for a in argv]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 2, r.output
    assert "expected a file other than an input" in r.output
    assert inp.read_bytes() == src.read_bytes()


def _design_to(tmp_path, name: str):
    from typer.testing import CliRunner

    from hybridforce.cli.app import app

    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        return CliRunner().invoke(app, ["design", "-o", name])
    finally:
        os.chdir(cwd)


def test_a_read_only_output_is_refused_not_replaced(tmp_path):
    ro = tmp_path / "ro.yaml"
    ro.write_text("keep me\n")
    ro.chmod(0o444)
    r = _design_to(tmp_path, "ro.yaml")
    assert r.exit_code == 2 and "read-only" in r.output
    assert ro.read_text() == "keep me\n"


def test_a_symlink_loop_and_a_name_too_long_are_one_line_not_a_traceback(tmp_path):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    for name in ("a", "x" * 300 + ".yaml"):
        r = _design_to(tmp_path, name)
        assert r.exit_code == 2, r.output
        assert r.output.count("hforce: error:") == 1 and "Traceback" not in r.output


def test_a_legal_long_name_is_written(tmp_path):
    """250 characters is a legal name: the hidden temporary name must not push it over 255."""
    name = "d" * 250
    r = _design_to(tmp_path, name)
    assert r.exit_code == 0, r.output
    assert (tmp_path / name).is_file()
    assert [p.name for p in tmp_path.iterdir()] == [name]  # no temporary file left


def test_a_trailing_slash_means_a_directory_and_is_refused(tmp_path):
    r = _design_to(tmp_path, "nodir/")
    assert r.exit_code == 2 and "directory" in r.output
    assert not (tmp_path / "nodir").exists()
