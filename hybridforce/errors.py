"""Exceptions of hybridforce. Only :mod:`hybridforce.cli.app` turns them into exit codes."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ClusterError", "ConfigError", "DesignError", "Problem", "SimulationError", "UsageError"]


@dataclass(frozen=True)
class Problem:
    """One problem found in an input file.

    Attributes
    ----------
    source : str
        File name (or ``"<defaults>"``/``"<option>"``).
    key : str
        Dotted key path, e.g. ``"controller.k_p"``; ``""`` for the whole file.
    expected : str
        What was expected, e.g. ``"a positive number"``.
    found : str
        What was found, e.g. ``"-2"``.
    hint : str
        Optional extra text, e.g. ``"did you mean 'k_p'?"``.
    line : int or None
        1-based line number in the file, when known.
    """

    source: str
    key: str
    expected: str
    found: str
    hint: str = ""
    line: int | None = None

    def __str__(self) -> str:
        where = self.source
        if self.line is not None:
            where += f":{self.line}"
        key = f" {self.key}:" if self.key else ""
        text = f"{where}:{key} expected {self.expected}, found {self.found}"
        if self.hint:
            text += f" ({self.hint})"
        return text


class ConfigError(ValueError):
    """Bad input: a file or option that cannot be used. Carries every problem found."""

    def __init__(self, problems: list[Problem] | Problem):
        if isinstance(problems, Problem):
            problems = [problems]
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


class UsageError(ValueError):
    """A bad command-line value (exit code 2)."""


class DesignError(RuntimeError):
    """A design could not be computed at all (not merely a failed check)."""


class SimulationError(RuntimeError):
    """A simulation could not be run."""


class ClusterError(RuntimeError):
    """The workers a study runs on cannot be used: Dask missing, its scheduler unreachable or gone (exit code 2).

    Parameters
    ----------
    message : str
        What was expected and what was found, in one line.
    about : str
        What the message is about, as the error line names it: ``--scheduler``
        (the default), or ``Dask configuration (DASK_...)`` for Dask's own
        settings from the environment.
    """

    def __init__(self, message: str, about: str = "--scheduler"):
        super().__init__(message)
        self.about = about
