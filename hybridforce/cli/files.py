"""The files of a command: the YAML it reads, the files it writes (checked before any work).

A file that cannot be read or written is exit code 2 and one line naming the
option; :func:`check_outputs` runs before a command starts its work, so a
long study never fails at its end for a path it could have refused up front.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from hybridforce.cli.console import fail, input_errors, stderr

__all__ = [
    "STDIN",
    "STDOUT",
    "check_outputs",
    "check_stdin",
    "have_matplotlib",
    "load_design",
    "read_config",
    "read_input",
    "same_file",
    "write",
    "write_plot",
]


#: What ``-`` means as an input (cli/options.py ``in_path``) and as an output (``out_path``).
STDIN, STDOUT = Path("/dev/stdin"), Path("/dev/stdout")


def read_config(path: Path | None, raw: bytes | None = None):
    """The command's configuration (:func:`hybridforce.config.load.load_config`); bad input: exit 2.

    Parameters
    ----------
    path : Path or None
        The file (None: the worked example).
    raw : bytes, optional
        Its bytes, already read by :func:`read_input`.
    """
    from hybridforce.config.load import load_config

    with input_errors():
        return load_config(path, raw)


def read_input(path: Path | None) -> bytes | None:
    """An input file's bytes, read once (stdin can be read only once); bad input: exit 2.

    Parameters
    ----------
    path : Path or None
        The file (None: no file, None returned).

    Returns
    -------
    bytes or None
    """
    from hybridforce.config.load import read_bytes

    if path is None:
        return None
    with input_errors():
        return read_bytes(os.fsdecode(path))


def check_stdin(inputs) -> None:
    """At most one input may be stdin (``-``): a second would read nothing; exit 2 otherwise.

    Parameters
    ----------
    inputs : iterable of (str, Path or None)
        The command's input options and their paths.
    """
    given = [what for what, path in inputs if path is not None and path == STDIN]
    if len(given) > 1:
        raise fail(
            f"hforce: error: {given[1]} -: expected at most one input read from stdin, "
            f"found {given[0]} - too (stdin can be read only once)"
        )


def load_design(config: Path | None, surface=None):
    """What a command of one surface runs (:class:`hybridforce.studies.run.FileDesign`).

    A box: its robust controller, on the nominal surface or on ``surface``
    (``--surface``), with a note on stderr saying which; bad input: exit 2.
    """
    from hybridforce.studies.run import file_design

    cfg = read_config(config)
    with input_errors():
        chosen = file_design(cfg, surface)
    for note in chosen.notes:
        sys.stderr.write(note + "\n")
    return chosen


def write(path: Path, text: str, what: str) -> None:
    """Write ``text`` atomically and say so on stderr; a failed write is exit code 2."""
    from hybridforce.io import write_text_atomic

    try:
        write_text_atomic(path, text)
    except OSError as e:
        raise fail(f"hforce: error: {path}: cannot write the {what}: {e.strerror or e}") from None
    stderr().print(f"wrote {what} to {'stdout' if path == STDOUT else path}")


def write_plot(path: Path, draw) -> None:
    """Draw and write a figure; the path and matplotlib were checked by :func:`check_outputs`."""
    try:
        draw(path)
    except OSError as e:
        raise fail(f"hforce: error: {path}: cannot write the plot: {e.strerror or e}") from None
    stderr().print(f"wrote plot to {path}")


def check_outputs(*outputs: tuple[str, Path | None], inputs=(), stdout_ok: bool = False) -> None:
    """Check every output file of a command before any work starts.

    Each (option, path): --plot must end in .png (and matplotlib be
    installed), the path must not be a directory and its directory must exist
    and be writable; no two options may name the same file, none may name an
    input file (by path or by inode: nothing is ever lost), and none may be
    stdout when stdout is a file or a pipe (the report goes there), unless
    the command prints nothing else there (``stdout_ok``): then ``-`` is
    stdout, refused only when stdout is a terminal.

    Parameters
    ----------
    *outputs : (str, Path or None)
        Each output option and its path (None: not given).
    inputs : iterable of (str, Path or None)
        The files the command reads, as (what, path).
    stdout_ok : bool
        The command writes nothing else on stdout (``hforce report``), so an
        output may be stdout when that is a file or a pipe.
    """
    seen: dict[tuple, str] = {}
    read = {}
    for what, path in inputs:
        if path is not None and str(path) != "-" and path.exists():
            read[_file_key(path)] = f"{what} {path}"
    stdout = _stdout_key()
    for option, path in outputs:
        if path is None:
            continue
        where = f"hforce: error: {option} {path}"
        if stdout_ok and path == STDOUT and _is_terminal():
            raise fail(
                f"hforce: error: {option} -: expected stdout redirected to a file or a pipe "
                "(the output is not text for a terminal), found a terminal"
            )
        if option == "--plot":
            if path.suffix.lower() != ".png":
                found = repr(path.suffix) if path.suffix else "no suffix"
                raise fail(f"{where}: expected a file name ending in .png, found {found}")
            if not have_matplotlib():
                raise fail(
                    "hforce: error: --plot needs matplotlib: pip install 'hybridforce[plot]'"
                )
        problem = _output_problem(path)
        if problem:
            raise fail(f"{where}: {problem}")
        key = _file_key(path)
        if key in read:
            raise fail(f"{where}: expected a file other than an input, found the input {read[key]}")
        if key in seen:
            raise fail(f"{where}: expected a file no other option writes, found {seen[key]} too")
        seen[key] = f"{option} {path}"
        if stdout is not None and key == stdout and not stdout_ok:
            raise fail(
                f"{where}: expected a file other than stdout, where the report goes, found stdout"
            )


def same_file(a: Path, b: Path) -> bool:
    """Whether two paths name the same file (the same inode, or the same real path).

    Parameters
    ----------
    a : Path
        One path.
    b : Path
        The other.

    Returns
    -------
    bool
    """
    return _file_key(a) == _file_key(b)


def _output_problem(path: Path) -> str:
    """Why ``path`` cannot be an output file, or "" (an unreadable path is a problem, never a traceback)."""
    try:
        return _output_problem_of(path)
    except OSError as e:
        return f"expected a path that can be checked, found {e.strerror or e}"


def _output_problem_of(path: Path) -> str:
    """:func:`_output_problem`, letting the file system's errors through."""
    from hybridforce.io import writes_in_place

    if str(path).endswith(os.sep) or str(path).endswith("/"):
        return "expected a file name, found a name ending in '/' (a directory)"
    if path.is_dir():
        return "expected a file, found a directory"
    if writes_in_place(path):  # a device, FIFO or /dev/stdout: written in place
        if path.exists() and not os.access(path, os.W_OK):
            return "expected a writable file, found one that cannot be written (permission denied)"
        return ""
    if path.exists() and not (path.stat().st_mode & 0o222):
        return "expected a writable file, found a read-only one (it is not replaced)"
    parent = Path(os.path.realpath(path)).parent
    if not parent.is_dir():
        return f"expected a file in an existing directory, found no directory {parent}"
    if not os.access(parent, os.W_OK):
        return f"expected a file in a writable directory, found {parent} not writable"
    if len(path.name.encode("utf-8", "surrogateescape")) > 255:
        return "expected a file name of at most 255 bytes, found a longer one"
    return ""


def _file_key(path: Path) -> tuple:
    """What identifies the file a path writes: its inode if it exists, else its real path."""
    try:
        st = os.stat(path)
    except OSError:
        return ("path", os.path.realpath(path))
    return ("inode", st.st_dev, st.st_ino)


def _is_terminal() -> bool:
    """Whether stdout is a terminal."""
    try:
        return os.isatty(1)
    except OSError:
        return False


def _stdout_key() -> tuple | None:
    """stdout's file when it is a regular file or a pipe (not a terminal or /dev/null)."""
    import stat

    try:
        st = os.fstat(1)
    except OSError:
        return None
    if stat.S_ISCHR(st.st_mode):
        return None
    return ("inode", st.st_dev, st.st_ino)


def have_matplotlib() -> bool:
    """True when matplotlib can be imported (without importing it)."""
    import importlib.util

    return importlib.util.find_spec("matplotlib") is not None
