"""Writing files safely: a reader sees the old file or the new one, never half of one.

A regular file (or a new one) is written to a hidden temporary file
``.NAME.XXXXXXXX.tmp`` next to it, which is flushed to disk and renamed over
it. Anything else that exists at the path (a device such as ``/dev/null``, a
FIFO, ``/dev/stdout``) is written in place and never renamed over, so the
device stays what it is. A directory is refused.

While a temporary file exists, SIGTERM (and SIGHUP) remove it before the
process dies of the signal as it would have; SIGINT and any exception remove it
too. Only SIGKILL (or a power cut) can leave one behind: a hidden
``.NAME.XXXXXXXX.tmp`` beside the target, never a half-written target.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import signal
import stat
import threading

__all__ = ["write_bytes_atomic", "write_text_atomic", "writes_in_place"]

_IN_FLIGHT: set[str] = set()
"""Temporary files being written right now; the signal handler removes them."""
_CLEANUP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name)
)


def write_text_atomic(path: str | os.PathLike[str], text: str, *, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically.

    The text goes to a temporary file in the same directory, which is flushed to
    disk and then moved over ``path`` with :func:`os.replace` (atomic on POSIX
    and Windows). If anything fails, the temporary file is removed and ``path``
    is left as it was. If ``path`` exists and is not a regular file (a device,
    a FIFO, ``/dev/stdout``), the text is written to it in place instead: such
    a path is never renamed over.

    Parameters
    ----------
    path : str or os.PathLike
        File to create or replace. A symbolic link is followed, so its target is
        replaced and the link kept. An existing file keeps its permission bits;
        a new one gets the usual ``0o666 & ~umask``.
    text : str
        The whole new content.
    encoding : str, optional
        Text encoding, UTF-8 by default.

    Raises
    ------
    OSError
        If the temporary file cannot be written or moved into place, if
        ``path`` is a directory, or if it is a FIFO that no process reads.
    UnicodeEncodeError
        If ``text`` cannot be encoded; ``path`` is then untouched.
    """
    write_bytes_atomic(path, text.encode(encoding))


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically; see :func:`write_text_atomic`.

    Parameters
    ----------
    path : str or os.PathLike
        File to create or replace (or a device, FIFO or descriptor path, written
        in place).
    data : bytes
        The whole new content.

    Raises
    ------
    OSError
        As for :func:`write_text_atomic`.
    """
    given = os.fspath(path)
    if writes_in_place(given):
        _write_in_place(given, data)
        return
    target = os.path.realpath(given)
    directory, name = os.path.split(target)
    with _cleanup_on_signals():
        tmp, fd = _create_temp(directory, name)
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
            with contextlib.suppress(FileNotFoundError):
                os.chmod(tmp, stat.S_IMODE(os.stat(target).st_mode))
            os.replace(tmp, target)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            raise
        finally:
            _IN_FLIGHT.discard(tmp)
    _fsync_directory(directory)


def writes_in_place(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is written in place rather than replaced: anything but a regular file.

    That is an existing character or block device, FIFO or socket, or a path
    naming an open descriptor of this process (``/dev/stdout``, ``/dev/stderr``,
    ``/dev/fd/N``, ``/proc/self/fd/N``), whatever it points at. A symbolic link
    is followed; a missing path, a regular file and a directory are not.

    Parameters
    ----------
    path : str or os.PathLike
        The output path.

    Returns
    -------
    bool
        True for a path that is written in place, False for one that is
        replaced by a rename.
    """
    given = os.fspath(path)
    if _descriptor(given) is not None:
        return True
    try:
        mode = os.stat(given).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _descriptor(path: str) -> int | None:
    """The descriptor N a path such as ``/dev/stdout`` or ``/dev/fd/N`` names, or None."""
    if os.name != "posix":
        return None
    full = os.path.normpath(os.path.abspath(path))
    named = {"/dev/stdin": 0, "/dev/stdout": 1, "/dev/stderr": 2}
    if full in named:
        return named[full]
    for prefix in ("/dev/fd/", "/proc/self/fd/", f"/proc/{os.getpid()}/fd/"):
        rest = full.removeprefix(prefix)
        if rest != full and rest.isdigit():
            return int(rest)
    return None


def _write_in_place(path: str, data: bytes) -> None:
    """Write to a device, FIFO or open descriptor without renaming anything over it.

    A descriptor path (``/dev/stdout``) is written through the descriptor
    itself, at its current offset, so it mixes correctly with what the process
    has already written there. A FIFO that no process reads is refused at once
    rather than waited for.
    """
    fd_number = _descriptor(path)
    if fd_number is not None:
        import sys

        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        _write_all(fd_number, data)
        return
    if os.path.isdir(path):
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), path)
    flags = os.O_WRONLY | getattr(os, "O_BINARY", 0)
    is_fifo = stat.S_ISFIFO(os.stat(path).st_mode)
    if is_fifo and hasattr(os, "O_NONBLOCK"):
        flags |= os.O_NONBLOCK
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        if exc.errno == errno.ENXIO:
            raise OSError(errno.ENXIO, "a FIFO that no process is reading", path) from None
        raise
    try:
        if is_fifo and hasattr(os, "O_NONBLOCK"):
            os.set_blocking(fd, True)
        _write_all(fd, data)
    finally:
        os.close(fd)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def _create_temp(directory: str, name: str) -> tuple[str, int]:
    """Create a new hidden temporary file next to ``name``; return its path and descriptor.

    The path is registered in ``_IN_FLIGHT`` before the file exists, so a
    signal arriving at any point finds it.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    # the hidden name must be legal wherever ``name`` is: a name near the file system's
    # limit (255 bytes) keeps only its head, so the 14 added characters still fit
    stem = name if len(name.encode("utf-8", "surrogateescape")) <= 200 else name[:100]
    while True:
        tmp = os.path.join(directory, f".{stem}.{secrets.token_hex(4)}.tmp")
        _IN_FLIGHT.add(tmp)
        try:
            return tmp, os.open(tmp, flags, 0o666)
        except FileExistsError:
            _IN_FLIGHT.discard(tmp)
            continue
        except BaseException:
            _IN_FLIGHT.discard(tmp)
            raise


def _remove_in_flight() -> None:
    """Remove every temporary file being written (best effort, from a signal handler)."""
    for tmp in list(_IN_FLIGHT):
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        _IN_FLIGHT.discard(tmp)


@contextlib.contextmanager
def _cleanup_on_signals():
    """While inside, SIGTERM/SIGHUP remove the temporary files, then act as they would have.

    A signal that was ignored stays ignored; one with a Python handler gets that
    handler after the clean-up; one with the default action is re-sent with the
    default action, so the process dies of it (exit status 128 + signal number
    in a shell). Outside the main thread, where handlers cannot be set, nothing
    changes (exceptions still remove the file).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    for sig in _CLEANUP_SIGNALS:
        old = signal.getsignal(sig)
        if old is signal.SIG_IGN or old is None:
            continue
        previous[sig] = old
        signal.signal(sig, _handler(old))
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _handler(old):
    def handle(signum, frame):
        _remove_in_flight()
        if callable(old):
            old(signum, frame)
            return
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)

    return handle


def _fsync_directory(directory: str) -> None:
    """Make the rename durable where the platform allows it (POSIX); best effort."""
    if os.name != "posix":
        return
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
