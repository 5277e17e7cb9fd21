"""stdout and stderr of the commands: results, messages, errors as exit code 2, progress bars.

Data goes to stdout (:func:`emit`), progress and messages to stderr. Off a
terminal, :class:`PlainStdout` writes the tables itself, without importing
rich's console (about 25 ms of ``hforce design``).
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
from typing import TYPE_CHECKING

import typer

from hybridforce.errors import ConfigError, UsageError

__all__ = [
    "PlainStdout",
    "StageProgress",
    "closing",
    "emit",
    "emit_stderr",
    "fail",
    "input_errors",
    "num",
    "plain_console",
    "plain_width",
    "progress",
    "stderr",
    "stdout",
]

if TYPE_CHECKING:
    from rich.console import Console


def num(x: float) -> str:
    """A number for messages: 1e6, 0.001, 1e-9 (no '+' or leading zeros in the exponent)."""
    text = f"{x:g}"
    return re.sub(r"e([+-])0*(\d)", lambda m: "e" + ("-" if m[1] == "-" else "") + m[2], text)


# ---------------------------------------------------------------------------
# stdout


_DEFAULT_WIDTH = 100  # off a terminal, without COLUMNS


def plain_width() -> int:
    """The width of stdout off a terminal: ``COLUMNS`` if it is a positive integer, else 100.

    Returns
    -------
    int
        ``int(COLUMNS)`` when the variable holds a positive integer (spaces around
        it allowed); anything else (unset, empty, ``abc``, ``0``, ``-5``) gives 100.
    """
    text = os.environ.get("COLUMNS", "").strip()
    if text.isascii() and text.isdigit() and int(text) > 0:
        return int(text)
    return _DEFAULT_WIDTH


def plain_console(stderr: bool = False) -> Console:
    """The console of stdout off a terminal: plain text :func:`plain_width` wide, no colour, no emoji.

    Parameters
    ----------
    stderr : bool
        The console of stderr instead (a report beside data on stdout).

    Returns
    -------
    rich.console.Console
    """
    from rich.console import Console

    return Console(highlight=False, width=plain_width(), no_color=True, emoji=False, stderr=stderr)


def stdout(stderr: bool = False) -> Console | PlainStdout:
    """The console for a command's tables: rich's, or off a terminal a plain writer of them.

    Off a terminal (as rich decides it: stdout's ``isatty()`` False, neither
    ``FORCE_COLOR`` nor ``TTY_COMPATIBLE`` set, not Jupyter), :class:`PlainStdout`
    writes the report's tables without importing rich's console (about 25 ms of
    ``hforce design``); anything it cannot write as rich would goes to rich.

    Parameters
    ----------
    stderr : bool
        The same for stderr (``hforce export --check``'s report).

    Returns
    -------
    rich.console.Console or PlainStdout
    """
    if _plainly_not_a_terminal(sys.stderr if stderr else sys.stdout):
        return PlainStdout(stderr)
    from rich.console import Console

    c = Console(highlight=False, stderr=stderr)
    if not c.is_terminal:
        c = plain_console(stderr)
    return c


def _plainly_not_a_terminal(stream) -> bool:
    """True when rich's ``Console().is_terminal`` is certainly False for ``stream`` (else ask rich)."""
    import builtins

    if "FORCE_COLOR" in os.environ or "TTY_COMPATIBLE" in os.environ:
        return False
    if hasattr(builtins, "get_ipython"):  # IPython or Jupyter: rich has its own rules
        return False
    isatty = getattr(stream, "isatty", None)
    if isatty is None:
        return False
    try:
        return not isatty()
    except ValueError:  # closed
        return False


class PlainStdout:
    """stdout off a terminal: the tables of :mod:`hybridforce.output.tables` as plain ASCII.

    ``print(table)`` writes :meth:`~hybridforce.output.terminal.FitTable.plain_text`
    at :func:`plain_width` columns (``COLUMNS``, else 100): the very characters
    rich's console (:func:`plain_console`) would write, split into continuation
    tables and wrapped as rich does; a part too wide for the console even at its
    columns' minimum widths is written whole, where rich would crop it. Where
    that method declines (a rich cell, text that is not printable ASCII, markup
    in a title), and for anything else, rich's console prints it.

    Parameters
    ----------
    stderr : bool
        Write to stderr instead of stdout.
    """

    is_terminal = False

    def __init__(self, stderr: bool = False) -> None:
        self._rich: Console | None = None
        self._stderr = stderr
        self.width = plain_width()

    def print(self, *objects, **kwargs) -> None:
        """Print one table as rich would; hand anything else to rich's console."""
        from hybridforce.output.terminal import FitTable

        if len(objects) == 1 and not kwargs and isinstance(objects[0], FitTable):
            text = objects[0].plain_text(self.width)
            if text is not None:
                stream = sys.stderr if self._stderr else sys.stdout
                stream.write(text)
                stream.flush()
                return
        if self._rich is None:
            self._rich = plain_console(self._stderr)
        self._rich.print(*objects, **kwargs)


def emit(json_: bool, doc, tables) -> None:
    """A result on stdout: ``doc()``'s JSON with ``--json``, else ``tables(plain)``, plain off a terminal."""
    if json_:
        from hybridforce.output.formats import to_json

        sys.stdout.write(to_json(doc()) + "\n")
        return
    out = stdout()
    for t in tables(not out.is_terminal):
        out.print(t)


def emit_stderr(tables) -> None:
    """A report on stderr, beside data on stdout: ``tables(plain)``, plain off a terminal.

    Parameters
    ----------
    tables : callable
        ``tables(plain)`` returns the tables (or strings) to print, ``plain`` True
        when stderr is not a terminal; plain ones are :func:`plain_width` wide.
    """
    out = stdout(stderr=True)
    for t in tables(not out.is_terminal):
        out.print(t)


# ---------------------------------------------------------------------------
# stderr: messages, bad input, progress


def stderr() -> Console:
    """rich's console on stderr (the "wrote ... to ..." lines, progress bars)."""
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def fail(message: str) -> typer.Exit:
    """Write ``message`` on stderr; return the exit (code 2, bad input) for the caller to raise."""
    sys.stderr.write(message.rstrip("\n") + "\n")
    return typer.Exit(2)


@contextlib.contextmanager
def input_errors():
    """Turn bad input into a one-line message per problem and exit code 2."""
    try:
        yield
    except ConfigError as e:
        raise fail("\n".join(f"hforce: error: {p}" for p in e.problems)) from None
    except UsageError as e:
        raise fail(f"hforce: error: {e}") from None


def progress(label: str, total: int):
    """A rich progress bar on stderr (when it is a terminal); returns (advance(done, total), close())."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    console = stderr()
    if not console.is_terminal:
        return (lambda done, tot: None), (lambda: None)
    prog = Progress(
        TextColumn(label),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=True,
    )
    task = prog.add_task(label, total=total)
    prog.start()
    return (lambda done, tot: prog.update(task, completed=done)), prog.stop


@contextlib.contextmanager
def closing(bar):
    """``with closing(progress(...)) as advance``: the bar closes however the block ends."""
    advance, close = bar
    try:
        yield advance
    finally:
        close()


class StageProgress:
    """Progress bars for a command of several stages: ``(stage, done, total)``, one bar per stage."""

    def __init__(self):
        self.stage = None
        self.advance, self.stop = (lambda done, tot: None), (lambda: None)

    def __call__(self, stage: str, done: int, total: int) -> None:
        if stage != self.stage:
            self.stop()
            self.stage = stage
            self.advance, self.stop = progress(stage, total)
        self.advance(done, total)

    def close(self) -> None:
        """Close the bar of the current stage."""
        self.stop()
