"""The ``hforce`` command line: thin commands; errors become exit codes here only.

Exit codes: 0 all checks pass (or the run did what was asked), 1 a check
failed (or the arm bounced, chattered or exceeded f_c_max), 2 bad input or
usage. Data goes to stdout, progress and errors to stderr.
"""

from __future__ import annotations

import contextlib
import importlib
import math
import os
import re
import sys
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn, get_origin

import typer
import typer.core

from hybridforce.core.contact import CONTACT_MODELS
from hybridforce.core.laws import LAWS
from hybridforce.errors import ClusterError, ConfigError, UsageError

if TYPE_CHECKING:
    from rich.console import Console


class _OnFirstUse:
    """A module imported on first attribute access: ``hforce --version`` needs none of it.

    :mod:`hybridforce.output`'s tables, formats (json, csv), terminal and html, and :mod:`hybridforce.config.load`
    are for the commands' bodies; importing them with this module would add to
    every start-up (tests/test_startup.py, ``benchmarks/run.py --startup``).
    """

    def __init__(self, name: str) -> None:
        self._name = name

    def __getattr__(self, attr: str):
        return getattr(importlib.import_module(self._name), attr)


report = _OnFirstUse("hybridforce.output.tables")
formats = _OnFirstUse("hybridforce.output.formats")
terminal = _OnFirstUse("hybridforce.output.terminal")
html = _OnFirstUse("hybridforce.output.html")
_config = _OnFirstUse("hybridforce.config.load")


def load_config(*args, **kwargs):
    """:func:`hybridforce.config.load.load_config`, importing the module on first use."""
    return _config.load_config(*args, **kwargs)


class _Commands(typer.core.TyperGroup):
    """The command group, with a last-resort handler: no exception escapes as a traceback.

    Every input is checked where it enters (options here, files in config.py);
    this only catches what those checks missed, as exit code 2 and one line.
    Set HFORCE_TRACEBACK=1 to see the traceback instead.
    """

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except ConfigError as e:
            _last_resort("\n".join(f"hforce: error: {p}" for p in e.problems))
        except UsageError as e:
            _last_resort(f"hforce: error: {e}")
        except MemoryError:
            _last_resort(
                "hforce: error: out of memory: the request is too large for this machine; "
                "ask for less (see --max-memory)"
            )
        except (ArithmeticError, ValueError, RecursionError) as e:
            _last_resort(
                f"hforce: error: numerically out of range ({type(e).__name__}: {e}); "
                "keep the inputs inside their supported ranges (README)"
            )
        except ClusterError as e:
            _last_resort(f"hforce: error: --scheduler: {e}")
        except _broken_pool() as e:
            _last_resort(f"hforce: error: a worker process died ({e}); try fewer --jobs")

    def parse_args(self, ctx, args):
        _defer_coercion(self.get_params(ctx))
        return super().parse_args(ctx, args)


class _Command(typer.core.TyperCommand):
    """A command whose options build typer's coercion only when needed (:class:`_DeferredCoercion`).

    Used by ``hforce design``, whose start-up is a goal (issue 14); the other
    commands run for seconds, where typer's pydantic import does not count.
    """

    def parse_args(self, ctx, args):
        _defer_coercion(self.get_params(ctx))
        return super().parse_args(ctx, args)


class _DeferredCoercion:
    """typer's coercion of one parameter's value, built only for a value that needs it.

    typer 0.2x coerces every non-flag parameter through a pydantic TypeAdapter
    that it builds, importing pydantic (about 70 ms, more than the rest of
    ``hforce design``), even for an option that was not given. This returns
    what typer's coercion returns in the two cases that need no adapter: an
    absent value is None, and a value that the parameter's ``parser`` accepts
    is the parser's result (typer's adapter for a parser passes that result
    through unchanged). Everything else, a parser's ValueError included (for
    typer's own message), goes to typer's coercion, built then.
    """

    def coerce(self, value, param, ctx):
        if not (param.multiple or param.nargs == -1):
            if value is None:
                return None
            desc = param.type_descriptor
            parser = desc.parameter_info.parser
            plain = desc.file_annotation is None and get_origin(desc.annotation) not in (
                list,
                tuple,
            )
            if parser is not None and plain:
                try:
                    return parser(value)
                except (ValueError, AssertionError):
                    pass
        param._runtime_param = None
        return param.get_runtime_param().coerce(value, param=param, ctx=ctx)


def _defer_coercion(params) -> None:
    """Give each typer parameter not yet coerced a :class:`_DeferredCoercion`.

    A typer without these internals (older or newer than 0.2x) is left as it is.
    """
    for param in params:
        if (
            getattr(param, "_runtime_param", ...) is None
            and hasattr(param, "get_runtime_param")
            and hasattr(param, "type_descriptor")
        ):
            param._runtime_param = _DeferredCoercion()


def _broken_pool():
    # Evaluated whenever an exception leaves a command, typer.Exit included: without a
    # process pool (concurrent.futures.process never imported) none can have broken.
    process = sys.modules.get("concurrent.futures.process")
    return process.BrokenProcessPool if process is not None else ()


def _last_resort(message: str) -> None:
    if os.environ.get("HFORCE_TRACEBACK"):
        raise
    sys.stderr.write(message.rstrip("\n") + "\n")
    raise typer.Exit(2) from None


app = typer.Typer(
    cls=_Commands,
    name="hforce",
    help=(
        "Design and verify hybrid position/force controllers with hysteresis "
        "(Carloni, Sanfelice, Teel, Melchiorri).\n\n"
        "\b\nExamples:\n  hforce design configs/paper_example.yaml\n  hforce simulate --plot fig7.png\n"
        "  hforce sweep --kc 1..500 --json"
    ),
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        from hybridforce import __version__

        sys.stdout.write(f"hforce {__version__}\n")
        raise typer.Exit(0)


@app.callback()
def _main(
    version: bool = typer.Option(
        False, "--version", help="Print the version and exit.", callback=_version, is_eager=True
    ),
) -> None:
    """Design and verify hybrid position/force controllers with hysteresis."""


# Choices come from the registries: a law or a contact model added there appears here.
Law = Enum("Law", {name: name for name in LAWS}, type=str)
Contact = Enum("Contact", {name: name for name in CONTACT_MODELS}, type=str)
BasinLaw = Enum("BasinLaw", {**{name: name for name in LAWS}, "both": "both"}, type=str)
LAW_HELP = "; ".join(f"{name}: {cls.summary}" for name, cls in LAWS.items())
CONTACT_HELP = "; ".join(f"{name}: {cls.summary}" for name, cls in CONTACT_MODELS.items())


class Method(str, Enum):
    exact = "exact"
    ivp = "ivp"
    sampled = "sampled"


class BasinMethod(str, Enum):
    exact = "exact"
    sampled = "sampled"


# ---------------------------------------------------------------------------
# shared plumbing


def _plain_console() -> Console:
    """The console of stdout off a terminal: plain text 200 columns wide, no colour, no emoji."""
    from rich.console import Console

    return Console(highlight=False, width=200, no_color=True, emoji=False)


def _stdout() -> Console | _PlainStdout:
    """The console for a command's tables: rich's, or off a terminal a plain writer of them.

    Off a terminal (as rich decides it: stdout's ``isatty()`` False, neither
    ``FORCE_COLOR`` nor ``TTY_COMPATIBLE`` set, not Jupyter), :class:`_PlainStdout`
    writes the report's tables without importing rich's console (about 25 ms of
    ``hforce design``); anything it cannot write as rich would goes to rich.
    """
    if _plainly_not_a_terminal():
        return _PlainStdout()
    from rich.console import Console

    c = Console(highlight=False)
    if not c.is_terminal:
        c = _plain_console()
    return c


def _plainly_not_a_terminal() -> bool:
    """True when rich's ``Console().is_terminal`` is certainly False for stdout (else ask rich)."""
    import builtins

    if "FORCE_COLOR" in os.environ or "TTY_COMPATIBLE" in os.environ:
        return False
    if hasattr(builtins, "get_ipython"):  # IPython or Jupyter: rich has its own rules
        return False
    isatty = getattr(sys.stdout, "isatty", None)
    if isatty is None:
        return False
    try:
        return not isatty()
    except ValueError:  # closed
        return False


class _PlainStdout:
    """stdout off a terminal: the tables of :mod:`hybridforce.output.tables` as plain ASCII.

    ``print(table)`` writes :meth:`terminal.FitTable.plain_text` at 200 columns,
    the very characters rich's console (:func:`_plain_console`) would write;
    where that method declines (a table that needs wrapping or splitting, a rich
    cell, anything unusual), and for anything else, rich's console prints it.
    """

    is_terminal = False
    width = 200

    def __init__(self) -> None:
        self._rich: Console | None = None

    def print(self, *objects, **kwargs) -> None:
        """Print one table as rich would; hand anything else to rich's console."""
        if len(objects) == 1 and not kwargs and isinstance(objects[0], terminal.FitTable):
            text = objects[0].plain_text(self.width)
            if text is not None:
                sys.stdout.write(text)
                sys.stdout.flush()
                return
        if self._rich is None:
            self._rich = _plain_console()
        self._rich.print(*objects, **kwargs)


def _emit(json_: bool, doc, tables) -> None:
    """A result on stdout: ``doc()``'s JSON with ``--json``, else ``tables(plain)``, plain off a terminal."""
    if json_:
        sys.stdout.write(formats.to_json(doc()) + "\n")
        return
    out = _stdout()
    for t in tables(not out.is_terminal):
        out.print(t)


def _stderr() -> Console:
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def _fail(message: str) -> typer.Exit:
    sys.stderr.write(message.rstrip("\n") + "\n")
    return typer.Exit(2)


@contextlib.contextmanager
def _input_errors():
    """Turn bad input into a one-line message per problem and exit code 2."""
    try:
        yield
    except ConfigError as e:
        raise _fail("\n".join(f"hforce: error: {p}" for p in e.problems)) from None
    except UsageError as e:
        raise _fail(f"hforce: error: {e}") from None


def _write(path: Path, text: str, what: str) -> None:
    from hybridforce.io import write_text_atomic

    try:
        write_text_atomic(path, text)
    except OSError as e:
        raise _fail(f"hforce: error: {path}: cannot write the {what}: {e.strerror or e}") from None
    _stderr().print(f"wrote {what} to {path}")


def _plot(path: Path, draw) -> None:
    """Draw and write a figure; the path and matplotlib were checked by :func:`_outputs`."""
    try:
        draw(path)
    except OSError as e:
        raise _fail(f"hforce: error: {path}: cannot write the plot: {e.strerror or e}") from None
    _stderr().print(f"wrote plot to {path}")


# ---------------------------------------------------------------------------
# supported ranges of the options, and resource limits (README, "Reliability")

X_LIMIT = 1e6  # mm and mm/s: |x1|, |x2| of a start or a basin range
T_MAX_LIMIT = 1e4  # s: any --t-max
T_MAX_IVP_LIMIT = 1e3  # s: --method ivp costs about 7 ms of solve_ivp per simulated second
RATE_LIMIT = 1e6  # Hz: --rate
SAMPLES_LIMIT = 10_000_000  # samples per sampled run, t_max * rate (about 10 min of one run)
SWEEP_SAMPLES_LIMIT = 100_000  # samples per sampled frontier run (a Table I row: about a minute)
J_MAX_LIMIT = 100_000  # --j-max; the exact simulator's work and memory grow with it
JOBS_LIMIT = 256  # --jobs
DEFAULT_MAX_MEMORY = "2GiB"

# Memory estimates (bytes), measured with some margin on the 2-core project machine.
_NOISE_PER_RUN = 400  # state arrays of one run of a chunk of a cell, while the chunk runs
_NOISE_PER_KEPT_RUN = 128  # one run's outcome, kept until its cell is summarised
_NOISE_PER_CELL = 4096  # one (law, sigma) result
_SAMPLED_PER_SAMPLE = 120  # one sample of a kept trace (simulate --sigma, noise --plot)
_CSV_PER_SAMPLE = 240  # one CSV row, as text and while it is built
_PLOT_PER_SAMPLE = 120  # one plotted sample
_BASIN_PER_POINT = 120  # one grid point's outcome
_VERIFY_PER_RUN = 256  # one sampled impact or start, worst case (every run listed as failing)
_SWEEP_PER_ROW = 64 << 10  # one Table I row
_SWEEP_PLOT_PER_ROW = 8 << 20  # one Fig. 8 trajectory with dense output, drawn
_PER_WORKER = 64 << 20  # one worker process of --jobs


def _g(x: float) -> str:
    """A number for messages: 1e6, 0.001, 1e-9 (no '+' or leading zeros in the exponent)."""
    text = f"{x:g}"
    return re.sub(r"e([+-])0*(\d)", lambda m: "e" + ("-" if m[1] == "-" else "") + m[2], text)


def _t_max(value: float) -> float:
    if not (_finite(value) and 0 < value <= T_MAX_LIMIT):
        raise typer.BadParameter(
            f"expected a positive time of at most {_g(T_MAX_LIMIT)} s, found {_g(value)}"
        )
    return value


def _rate(value: float) -> float:
    if not (_finite(value) and 0 < value <= RATE_LIMIT):
        raise typer.BadParameter(
            f"expected a positive rate of at most {_g(RATE_LIMIT)} Hz, found {_g(value)}"
        )
    return value


def _whole(low: int, high: int | None = None):
    """A callback for an integer option in [low, high] (or >= low)."""

    def check(value: int) -> int:
        if value < low or (high is not None and value > high):
            expected = f"in [{low}, {high}]" if high is not None else f">= {low}"
            raise typer.BadParameter(f"expected a whole number {expected}, found {value}")
        return value

    return check


def _non_negative(value: float) -> float:
    if not (_finite(value) and value >= 0):
        raise typer.BadParameter(f"expected a finite number >= 0, found {_g(value)}")
    return value


_SIZE_UNITS = {"": 1, "b": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


def _memory(value: str | int) -> int:
    """``--max-memory``: 2GiB, 512M, 4e9 (bytes); K, M, G, T are powers of 1024."""
    if isinstance(value, int):
        return value
    m = re.fullmatch(r"\s*(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?)\s*([kKmMgGtT]?)(?:i?[bB])?\s*", value)
    size = float(m[1]) * _SIZE_UNITS[m[2].lower()] if m else math.nan
    if not (_finite(size) and size >= 1 << 20):
        raise typer.BadParameter(
            f"expected a size of at least 1 MiB such as 2GiB, 512M or 4e9 (bytes), found {value!r}"
        )
    return int(size)


def _bytes(n: float) -> str:
    """1.5 GiB, 300 MiB, 7.3 TiB."""
    for unit, size in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def _jobs_option(what: str = ""):
    """The --jobs option, shared by every study (``what``: what runs in parallel)."""
    detail = f" ({what})" if what else ""
    return typer.Option(
        1,
        "--jobs",
        "-j",
        callback=_whole(1, JOBS_LIMIT),
        help=f"Worker processes{detail}; the result does not depend on it.",
    )


def _scheduler_option():
    """The --scheduler option (or HFORCE_SCHEDULER), shared by every study."""
    return typer.Option(
        None,
        "--scheduler",
        envvar="HFORCE_SCHEDULER",
        help="Run the chunks on Dask distributed: a scheduler ADDRESS (tcp://host:8786), or "
        "'local' for a LocalCluster of --jobs workers (default: one per core). Needs "
        "pip install 'hybridforce[dask]'. The result does not depend on it.",
        show_default=False,
        metavar="ADDRESS",
    )


def _check_jobs(jobs: int, scheduler: str | None) -> None:
    """--jobs N > 1 goes with no scheduler or ``local``, never with an address."""
    scheduler = (scheduler or "").strip()
    if scheduler and scheduler != "local" and jobs > 1:
        raise _fail(
            f"hforce: error: --jobs: expected 1 with --scheduler {scheduler} (the cluster's "
            f"workers run the chunks), found {jobs}"
        )


def _executor(jobs: int, scheduler: str | None):
    """The executor of --jobs and --scheduler (a context manager); ClusterError when Dask fails."""
    from hybridforce.studies.executors import make_executor

    _check_jobs(jobs, scheduler)
    return make_executor(jobs, (scheduler or "").strip() or None)


MaxMemoryOpt = typer.Option(
    DEFAULT_MAX_MEMORY,
    "--max-memory",
    help="Refuse up front a request whose estimated memory exceeds this (2GiB, 512M, 4e9 bytes).",
    parser=_memory,
    metavar="SIZE",
)


class _Budget:
    """The memory a request needs, estimated up front from its sizes, against --max-memory."""

    def __init__(self, limit: int):
        self.limit = limit
        self.items: list[tuple[float, str]] = []

    def add(self, nbytes: float, what: str) -> None:
        self.items.append((float(nbytes), what))

    def check(self) -> None:
        total = sum(n for n, _ in self.items)
        if total > self.limit:
            what = max(self.items)[1]
            raise _fail(
                f"hforce: error: {what} needs about {_bytes(total)}; the limit is "
                f"{_bytes(self.limit)} (raise it with --max-memory, or ask for less)"
            )


def _workers(jobs: int, tasks: int, scheduler: str | None = None) -> int:
    """The worker processes actually started: never more than there are tasks."""
    _check_jobs(jobs, scheduler)
    return max(1, min(jobs, tasks))


def _samples(
    t_max: float, rate: float, limit: int = SAMPLES_LIMIT, run: str = "run", t_flag: str = "--t-max"
) -> int:
    """Samples of one sampled run, refused past ``limit`` (a bound on its time)."""
    steps = round(t_max * rate)
    if steps > limit:
        raise _fail(
            f"hforce: error: {t_flag} {_g(t_max)} at --rate {_g(rate)}: expected at most "
            f"{limit} samples per {run}, found {steps} (lower --t-max or --rate)"
        )
    return steps + 1


def _in_range(value: float, bounds: tuple[float, float], flag: str, unit: str = "") -> float:
    """``value`` if it lies in the closed interval ``bounds``; else exit 2 naming ``flag``."""
    low, high = bounds
    if not (_finite(value) and low <= value <= high):
        raise _fail(
            f"hforce: error: {flag}: expected a number in [{_g(low)}, {_g(high)}]{unit}, "
            f"found {_g(value)}"
        )
    return value


def _sweep_range(key: str) -> tuple[float, float]:
    """The supported range of a sweep number (the same as in a sweep file)."""
    from hybridforce.config.load import SWEEP_RANGES

    return SWEEP_RANGES[key]


def _outputs(*outputs: tuple[str, Path | None]) -> None:
    """Check every output file of a command before any work starts.

    Each (option, path): --plot must end in .png (and matplotlib be
    installed), the path must not be a directory and its directory must exist
    and be writable; no two options may name the same file, and none may be
    stdout when stdout is a file or a pipe (the report goes there).
    """
    seen: dict[tuple, str] = {}
    stdout = _stdout_key()
    for option, path in outputs:
        if path is None:
            continue
        where = f"hforce: error: {option} {path}"
        if option == "--plot":
            if path.suffix.lower() != ".png":
                found = repr(path.suffix) if path.suffix else "no suffix"
                raise _fail(f"{where}: expected a file name ending in .png, found {found}")
            if not _have_matplotlib():
                raise _fail(
                    "hforce: error: --plot needs matplotlib: pip install 'hybridforce[plot]'"
                )
        problem = _output_problem(path)
        if problem:
            raise _fail(f"{where}: {problem}")
        key = _file_key(path)
        if key in seen:
            raise _fail(f"{where}: expected a file no other option writes, found {seen[key]} too")
        seen[key] = f"{option} {path}"
        if stdout is not None and key == stdout:
            raise _fail(
                f"{where}: expected a file other than stdout, where the report goes, found stdout"
            )


def _output_problem(path: Path) -> str:
    """Why ``path`` cannot be an output file, or ""."""
    from hybridforce.io import writes_in_place

    if path.is_dir():
        return "expected a file, found a directory"
    if writes_in_place(path):  # a device, FIFO or /dev/stdout: written in place
        if path.exists() and not os.access(path, os.W_OK):
            return "expected a writable file, found one that cannot be written (permission denied)"
        return ""
    parent = Path(os.path.realpath(path)).parent
    if not parent.is_dir():
        return f"expected a file in an existing directory, found no directory {parent}"
    if not os.access(parent, os.W_OK):
        return f"expected a file in a writable directory, found {parent} not writable"
    return ""


def _file_key(path: Path) -> tuple:
    """What identifies the file a path writes: its inode if it exists, else its real path."""
    try:
        st = os.stat(path)
    except OSError:
        return ("path", os.path.realpath(path))
    return ("inode", st.st_dev, st.st_ino)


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


def _have_matplotlib() -> bool:
    import importlib.util

    return importlib.util.find_spec("matplotlib") is not None


def _x0(value: str | None) -> tuple[float, float] | None:
    if value is None:
        return None
    parts = value.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x = (float(parts[0]), float(parts[1]))
    except ValueError:
        raise typer.BadParameter(
            f"expected two numbers X1,X2 (mm, mm/s), found {value!r}"
        ) from None
    if not all(map(_finite, x)):
        raise typer.BadParameter(f"expected finite numbers, found {value!r}")
    if not all(abs(v) <= X_LIMIT for v in x):
        raise typer.BadParameter(
            f"expected |X1| and |X2| of at most {_g(X_LIMIT)} (mm, mm/s), found {value!r}"
        )
    return x


def _finite(v: float) -> bool:
    return v == v and abs(v) != float("inf")


def _path(value: str) -> Path:
    """A file name from the command line; an empty one is refused (Path('') would be '.')."""
    if value == "":
        raise typer.BadParameter("expected a file name, found an empty string")
    return Path(value)


def _in_path(value: str) -> Path:
    """An input file name; ``-`` is stdin (``generate | hforce design -``)."""
    return Path("/dev/stdin") if value == "-" else _path(value)


def _out_path(value: str) -> Path:
    """An output file name; ``-`` is stdout, with stdout's rules (:func:`_outputs`)."""
    return Path("/dev/stdout") if value == "-" else _path(value)


ConfigArg = typer.Argument(
    None,
    help="YAML file (environment, or a design from 'hforce design -o'); - reads stdin. Default: the paper's worked example.",
    show_default=False,
    parser=_in_path,
    metavar="CONFIG",
)
JsonOpt = typer.Option(False, "--json", help="Print one JSON document on stdout, and nothing else.")


def _output_option(flag: str, help: str):
    return typer.Option(None, flag, help=help, show_default=False, parser=_out_path, metavar="FILE")


def _load_design(config: Path | None):
    from hybridforce.synthesis.design import design

    with _input_errors():
        cfg = load_config(config)
    if cfg.box is not None:
        env = cfg.environment
        sys.stderr.write(
            f"note: the file gives a box of surfaces; this command uses its nominal surface "
            f"k_c = {_g(env.k_c)} N/mm, b_c = {_g(env.b_c)} N s/mm ('hforce design' covers the box)\n"
        )
    return design(cfg)


# ---------------------------------------------------------------------------
# design


@app.command(
    "design",
    cls=_Command,
    short_help="Section V synthesis from k_c, b_c, f_c^d, and every check it relies on.",
)
def design_cmd(
    config: Path | None = ConfigArg,
    json_: bool = JsonOpt,
    output: Path | None = typer.Option(
        None,
        "-o",
        "--output",
        help="Write the complete design as YAML (every controller key explicit, P_f included).",
        show_default=False,
        parser=_out_path,
        metavar="FILE",
    ),
    rate_min: bool | None = typer.Option(
        None,
        "--rate-min/--no-rate-min",
        help="Find rate_min, the lowest controller rate at which no certified start bounces and "
        "the force settles (bisection).  [default: when the file describes a robot]",
        show_default=False,
    ),
) -> None:
    """Synthesise the hybrid controller of Section V and check every condition it relies on.

    Reads k_c, b_c and f_c^d (and any controller key you fix) from YAML, runs
    Lemma 5.1 and items a)-e), and prints each value with its admissible range.
    Exit code 0 when every check passes, 1 when one fails, 2 for bad input.

    \b
    Examples:
      hforce design                          # the paper's worked example
      hforce design configs/stiff.yaml --json
      hforce design env.yaml -o design.yaml  # then: hforce simulate design.yaml
      hforce design configs/robot_foam.yaml  # a 2 kg arm at 500 Hz: robot table, rate_min
    """
    _outputs(("-o", output))
    with _input_errors():
        cfg = load_config(config)
    if cfg.box is not None:
        _robust_design(cfg, json_, output)
    from hybridforce.synthesis.design import design

    d = design(cfg)  # one surface: what _load_design(config) gives, without reading the file again
    if output is not None:
        from hybridforce.config.load import dump_config_yaml

        header = (
            f"hforce design of {d.source}: every controller key explicit, P_f included.",
            "Units: mm, s, N. Re-run: hforce design THIS_FILE",
        )
        _write(output, dump_config_yaml(d.to_config_mapping(), header=header), "design")
    rmin = None
    robot_ev = None
    if (rate_min if rate_min is not None else not d.robot.ideal) and d.certified is not None:
        from dataclasses import replace

        from hybridforce.studies.robotcheck import rate_min as find_rate_min
        from hybridforce.studies.robotcheck import robot_evidence

        stages = _StageProgress()
        try:
            rmin = find_rate_min(d, progress=lambda i, n: stages("rate_min", i, n))
            if not d.robot.ideal:
                # a design that passes must work on the robot it names: the same checks as verify
                extra, robot_ev = robot_evidence(d, progress=lambda i, n: stages("robot", i, n))
                d = replace(d, checks=d.checks + tuple(extra))
        finally:
            stages.close()
    if json_:
        out_doc = d.to_dict()
        if rmin is not None:
            out_doc["rate_min"] = rmin.to_dict()
        sys.stdout.write(formats.to_json(out_doc) + "\n")
    else:
        out = _stdout()
        for t in report.design_tables(d, plain=not out.is_terminal):
            out.print(t)
        if not d.robot.ideal or rmin is not None:
            out.print(report.robot_table(d.robot, rmin, robot_ev, plain=not out.is_terminal))
    raise typer.Exit(0 if d.ok else 1)


def _robust_design(cfg, json_: bool, output) -> None:
    """``hforce design`` on a box of surfaces (environment.k_c or b_c a range)."""
    from hybridforce.synthesis.robust import robust_design

    if output is not None:
        raise _fail(
            "hforce: error: -o: expected one surface, found a box (write -o from a design of one surface)"
        )
    if cfg.controller.rho is not None or cfg.controller.P_f is not None:
        raise _fail(
            "hforce: error: controller.rho / controller.P_f: expected neither with a box "
            "(each surface gets its own P_f), found one"
        )
    advance, close = _progress("robust design", 16)
    try:
        r = robust_design(cfg, progress=advance)
    finally:
        close()
    _emit(json_, r.to_dict, lambda plain: report.robust_tables(r, plain=plain))
    raise typer.Exit(0 if r.ok else 1)


# ---------------------------------------------------------------------------
# simulate


@app.command(
    "simulate", short_help="Simulate H_cl exactly on hybrid time: bounce, impact, force settling."
)
def simulate_cmd(
    config: Path | None = ConfigArg,
    x0: str | None = typer.Option(
        None,
        "--x0",
        help="Initial state X1,X2 in mm and mm/s.  [default: -1,0 (Fig. 7)]",
        callback=_x0,
        show_default=False,
    ),
    q0: int = typer.Option(
        0,
        "--q0",
        callback=_whole(0, 1),
        help="Initial logic state: 0 position control, 1 force control.",
    ),
    law: Law = typer.Option(
        Law("hybrid"),
        "--law",
        help=LAW_HELP + ".",
    ),
    contact: Contact | None = typer.Option(
        None,
        "--contact",
        help=CONTACT_HELP + ".  [default: the file's environment.model, else kelvin-voigt]",
        show_default=False,
    ),
    t_max: float = typer.Option(
        10.0,
        "--t-max",
        help="Final time (s), at most 1e4 (1e3 with --method ivp).",
        callback=_t_max,
    ),
    j_max: int = typer.Option(
        1000,
        "--j-max",
        callback=_whole(1, J_MAX_LIMIT),
        help="Jump limit (also the switch limit of --sigma); reaching it is reported as Zeno/chattering.",
    ),
    method: Method | None = typer.Option(
        None,
        "--method",
        help="exact: closed form; ivp: scipy's DOP853 (cross-check, and non-affine contact); "
        "sampled: the robot's sampled loop at --rate.  [default: sampled when the file sets "
        "controller.rate or --sigma is given, else exact]",
        show_default=False,
    ),
    json_: bool = JsonOpt,
    csv_file: Path | None = _output_option("--csv", "Write dense samples t, j, x1, x2, q, f_c."),
    plot_file: Path | None = _output_option(
        "--plot", "Draw the Fig. 7 picture (phase plane and time plots) as PNG."
    ),
    sigma: float | None = typer.Option(
        None,
        "--sigma",
        help="Force-measurement noise sd (N): run the sampled, noisy loop (Fig. 9).",
        show_default=False,
        callback=lambda v: v if v is None else _non_negative(v),
    ),
    sigma_x: float = typer.Option(
        0.0, "--sigma-x", help="Position-measurement noise sd (mm), with --sigma."
    ),
    seed: int = typer.Option(
        0, "--seed", callback=_whole(0), help="Noise seed (>= 0), with --sigma."
    ),
    rate: float | None = typer.Option(
        None,
        "--rate",
        help="Controller rate (Hz, zero-order hold, at most 1e6) of the sampled loop.  "
        "[default: the file's controller.rate, else 1000]",
        callback=lambda v: v if v is None else _rate(v),
        show_default=False,
    ),
    max_memory: int = MaxMemoryOpt,
) -> None:
    """Simulate the closed loop H_cl on hybrid time (t, j) and say what happened.

    Did the arm bounce off the surface, how hard did it hit, how did the force
    settle? With no CONFIG, runs the paper's worked example from x0 = (-1, 0),
    q0 = 0 (Fig. 7). Exit code 1 when the arm bounced, chattered (hit j_max),
    diverged or exceeded f_c_max; 2 for bad input.

    \b
    Examples:
      hforce simulate --plot fig7.png
      hforce simulate configs/stiff.yaml --x0 -0.5,0 --law disc --json
      hforce simulate design.yaml --csv run.csv
      hforce simulate --sigma 0.5 --seed 1 --plot fig9.png   # noisy, sampled at 1 kHz
      hforce simulate robot.yaml --method sampled --rate 200   # the robot's loop at 200 Hz
    """
    from hybridforce.simulation.driver import simulate

    with _input_errors():
        cfg = load_config(config)
    robot = cfg.robot  # the file's robot decides the defaults below
    sampled = method is Method.sampled or sigma is not None or (method is None and robot.sampled)
    rate_used = rate if rate is not None else (robot.rate or 1000.0)
    _noise_values([sigma] if sigma is not None else [], sigma_x, rate_used, 1)
    if method is Method.ivp and t_max > T_MAX_IVP_LIMIT:
        raise _fail(
            f"hforce: error: --t-max {_g(t_max)}: expected at most {_g(T_MAX_IVP_LIMIT)} s with "
            "--method ivp (solve_ivp takes about 7 ms per simulated second), "
            f"found {_g(t_max)}"
        )
    if sigma is not None and method is not None and method is not Method.sampled:
        raise _fail(
            f"hforce: error: --sigma: expected --method sampled (the noisy loop is sampled), "
            f"found --method {method.value}"
        )
    if sampled:
        n = _samples(t_max, rate_used)
        budget = _Budget(max_memory)
        per = _SAMPLED_PER_SAMPLE + _CSV_PER_SAMPLE * (csv_file is not None)
        per += _PLOT_PER_SAMPLE * (plot_file is not None)
        budget.add(n * per, f"--t-max {_g(t_max)} at --rate {_g(rate_used)} ({n} samples)")
        budget.check()
    _outputs(("--csv", csv_file), ("--plot", plot_file))
    from hybridforce.synthesis.design import design

    d = design(cfg)
    if not d.ok:
        failed = ", ".join(c.name for c in d.checks if not c.passed)
        sys.stderr.write(f"warning: the design fails its checks ({failed}); simulating it anyway\n")
    if contact is not None and contact.value != robot.contact:
        robot = robot.with_contact(contact.value, d.k_c, d.f_c_d)
    start = x0 if x0 is not None else (-1.0, 0.0)
    from hybridforce.synthesis.certify import start_outside

    outside = None if sigma is not None else start_outside(d, start, q0, law.value)
    if outside is not None:
        sys.stderr.write(
            f"note: the start ({_g(start[0])}, {_g(start[1])}), q0 = {q0}, is outside the certified "
            f"set: {outside}; the design promises nothing for it\n"
        )
    if not sampled and robot.rate is not None:
        sys.stderr.write(
            "note: --method continuous: the controller's rate, delay and sensor are not modelled\n"
        )
    p = d.loop_params()
    model = robot.contact_model(d.k_c, d.b_c)
    cont = Method.ivp.value if method is Method.ivp else Method.exact.value
    clean = None
    if not sampled or sigma is not None:
        # dense samples only for the CSV and the figure (the tables and the JSON use the arc)
        clean = simulate(
            p, start, q0, law=law.value, contact=model, t_max=t_max, j_max=j_max, method=cont,
            f_c_max=d.f_c_max, dense=csv_file is not None or plot_file is not None,
        )  # fmt: skip
    r = clean
    if sampled:
        from hybridforce.simulation.robot_loop import simulate_robot

        r = simulate_robot(
            p, robot.at_rate(rate_used), start, q0, law=law.value, t_max=t_max, j_max=j_max,
            f_c_max=d.f_c_max, sigma=sigma or 0.0, sigma_x=sigma_x, seed=seed,
        )  # fmt: skip
        if sigma is None:
            clean = None
    if csv_file is not None:
        _write(csv_file, formats.simulation_csv(r), "samples")
    if plot_file is not None:
        # the noise-free run is drawn beside a noisy one only (without noise r is that run)
        ref = clean if clean is not r else None
        from hybridforce.output import plots

        _plot(plot_file, lambda path: plots.plot_simulation(r, path=path, design=d, noise_free=ref))
    _emit(
        json_, r.to_dict, lambda plain: report.simulation_tables(r, plain=plain, x2_star=d.x2_star)
    )
    m = r.metrics
    bad = (
        m.bounced
        or m.termination in ("j_max", "non_finite", "event_limit")
        or bool(m.exceeds_f_c_max)
    )
    if bad and outside is not None:
        sys.stderr.write(
            "note: exit 1 because the run failed (bounced, chattered, diverged or exceeded "
            "f_c_max) from a start the design does not certify\n"
        )
    raise typer.Exit(1 if bad else 0)


# ---------------------------------------------------------------------------
# sweep


class Integrator(str, Enum):
    exact = "exact"
    sampled = "sampled"
    euler = "euler"


class Bounce(str, Enum):
    x1 = "x1"
    force = "force"


def _progress(label: str, total: int):
    """A rich progress bar on stderr (when it is a terminal); returns (advance(done, total), close())."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    console = _stderr()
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
def _closing(bar):
    """``with _closing(_progress(...)) as advance``: the bar closes however the block ends."""
    advance, close = bar
    try:
        yield advance
    finally:
        close()


class _StageProgress:
    """Progress bars for a command of several stages: ``(stage, done, total)``, one bar per stage."""

    def __init__(self):
        self.stage = None
        self.advance, self.stop = (lambda done, tot: None), (lambda: None)

    def __call__(self, stage: str, done: int, total: int) -> None:
        if stage != self.stage:
            self.stop()
            self.stage = stage
            self.advance, self.stop = _progress(stage, total)
        self.advance(done, total)

    def close(self) -> None:
        self.stop()


@app.command(
    "sweep", short_help="Regenerate Table I (H_cl vs the disc. law) beside the printed numbers."
)
def sweep_cmd(
    config: Path | None = typer.Argument(
        None,
        help="Sweep YAML (a 'sweep:' section, e.g. configs/table1.yaml); - reads stdin. Options override it.",
        show_default=False,
        parser=_in_path,
        metavar="SWEEP",
    ),
    kc: str | None = typer.Option(
        None,
        "--kc",
        help="Stiffnesses: a list 1,5,10 or a range A..B (1-2-5 series inside it).  [default: Table I's rows]",
        show_default=False,
    ),
    points: int | None = typer.Option(
        None,
        "--points",
        help="With a range: N log-spaced values instead of the 1-2-5 series.",
        show_default=False,
    ),
    bc: float | None = typer.Option(
        None, "--bc", help="Contact damping b_c (N s/mm).  [default: 0.3]", show_default=False
    ),
    fd: float | None = typer.Option(
        None, "--fd", help="Desired force f_c^d (N).  [default: 5]", show_default=False
    ),
    force_bandwidth: float | None = typer.Option(
        None,
        "--force-bandwidth",
        help="omega (rad/s): k_f = omega^2/k_c for rows without a paper k_f.  [default: 20]",
        show_default=False,
    ),
    contact: Contact | None = typer.Option(
        None,
        "--contact",
        help="Contact model of the frontier runs.  [default: kelvin-voigt]",
        show_default=False,
    ),
    bounce: Bounce | None = typer.Option(
        None,
        "--bounce",
        help="x1: back to x1 < 0 after contact (the paper); force: f_c < 0.  [default: x1]",
        show_default=False,
    ),
    printed_kf: bool = typer.Option(
        False,
        "--printed-kf",
        help="Use Table I's k_f as printed (16 for k_c = 10, a misprint) instead of the text's 40.",
    ),
    search_range: float | None = typer.Option(
        None,
        "--search-range",
        help="Farthest start tried by the frontier search (mm).  [default: 100]",
        show_default=False,
    ),
    integrator: Integrator = typer.Option(
        Integrator.exact,
        "--integrator",
        help="Frontier runs: exact (continuous controller, closed form); sampled (controller at --rate, ZOH, exact plant); euler (explicit Euler at 1/--rate). Variants for the reproduction report.",
    ),
    rate: float = typer.Option(
        1000.0,
        "--rate",
        help="Controller rate (Hz, at most 1e6) for --integrator sampled|euler.",
        callback=_rate,
    ),
    jobs: int = _jobs_option("chunks of rows in parallel"),
    scheduler: str | None = _scheduler_option(),
    json_: bool = JsonOpt,
    csv_file: Path | None = _output_option("--csv", "Write the table as CSV."),
    md_file: Path | None = _output_option("--markdown", "Write the table as Markdown."),
    plot_file: Path | None = _output_option(
        "--plot",
        "Draw Fig. 8 (trajectories for several k_c) and the frontiers against k_c, as PNG.",
    ),
    design_file: Path | None = typer.Option(
        None,
        "--design",
        help="A design file (hforce design -o): run its one fixed controller on every row, beside "
        "the per-row designs, to see where it stops working.",
        show_default=False,
        parser=_in_path,
        metavar="FILE",
    ),
    max_memory: int = MaxMemoryOpt,
) -> None:
    """Regenerate the paper's Table I, H_cl against the disc. law, beside the printed numbers.

    For each stiffness: the Section V design (k_f, x1_d, x2*, gamma1, gamma2)
    and the no-bounce frontiers, as start positions x1^0 < 0 (mm): certified
    (free flight hits the surface at x2*) and simulated (far end of the largest
    no-bounce interval from the surface), for H_cl and for disc. Deviations
    from the paper over 5 % are marked '*'. Exit code 1 when a row's design
    fails a check.

    \b
    Examples:
      hforce sweep                           # Table I's rows
      hforce sweep --kc 1..500 --jobs 2
      hforce sweep --kc 1..1000 --points 20 --plot frontiers.png
      hforce sweep configs/table1.yaml --markdown table1.md
      hforce design -o d.yaml && hforce sweep --kc 1..500 --design d.yaml  # one controller
    """
    from hybridforce.config.load import SweepFile, load_sweep_config
    from hybridforce.studies import sweep as sw

    _outputs(("--csv", csv_file), ("--markdown", md_file), ("--plot", plot_file))
    with _input_errors():
        base = load_sweep_config(config) if config is not None else SweepFile()
    flags = {"b_c": "--bc", "f_c_d": "--fd", "force_bandwidth": "--force-bandwidth"}
    flags["search_range"] = "--search-range"
    given = {
        "b_c": bc,
        "f_c_d": fd,
        "force_bandwidth": force_bandwidth,
        "search_range": search_range,
    }
    for key, v in given.items():
        if v is not None:
            _in_range(v, _sweep_range(key), flags[key])
    spec_file = base.override(
        **given,
        contact=None if contact is None else contact.value,
        bounce=None if bounce is None else bounce.value,
    )
    opts_kw = spec_file.options()
    if integrator is not Integrator.exact:
        if opts_kw.get("contact", "kelvin-voigt") != "kelvin-voigt":
            raise _fail(
                "hforce: error: --integrator sampled|euler supports --contact kelvin-voigt only"
            )
        t_run = opts_kw.get("t_max", sw.SweepOptions.t_max)
        _samples(t_run, rate, SWEEP_SAMPLES_LIMIT, "frontier run", "t_max")
        opts_kw.update(integrator=integrator.value, rate=rate)
    if design_file is not None:
        from hybridforce.synthesis.design import design

        with _input_errors():
            dcfg = load_config(design_file)
        fd = design(dcfg)
        opts_kw["fixed"] = (fd.k_p, fd.k_d, fd.k_f, fd.x1_d, fd.gamma1, fd.gamma2)
    opts = sw.SweepOptions(printed_k_f=printed_kf, **opts_kw)
    spec = kc if kc is not None else base.k_c
    spec = list(spec) if isinstance(spec, tuple) else spec
    npts = points if points is not None else base.points
    per_row = _SWEEP_PER_ROW + _SWEEP_PLOT_PER_ROW * (plot_file is not None)
    if npts is not None:
        budget = _Budget(max_memory)
        budget.add(npts * per_row, f"--points {npts}")
        budget.check()
    try:
        if spec is None:
            if npts is not None:
                raise ValueError("--points needs a range A..B for --kc")
            k_cs = [r.k_c for r in sw.paper.TABLE_I]
        elif isinstance(spec, list):
            k_cs = spec
        else:
            k_cs = sw.parse_kc(spec, npts)
    except ValueError as e:
        raise _fail(f"hforce: error: --kc: {e}") from None
    low, high = _config.SUPPORTED_RANGES["environment.k_c"]
    outside = [k for k in k_cs if not low <= k <= high]
    if outside:
        raise _fail(
            f"hforce: error: --kc {spec if isinstance(spec, str) else _g(outside[0])}: expected "
            f"stiffnesses in [{_g(low)}, {_g(high)}] N/mm, found {_g(outside[0])}"
        )
    jobs = _workers(jobs, len(k_cs), scheduler)
    budget = _Budget(max_memory)
    budget.add(len(k_cs) * per_row, f"--kc ({len(k_cs)} rows)")
    budget.add(_PER_WORKER * jobs * (jobs > 1), f"--jobs {jobs}")
    budget.check()
    with _executor(jobs, scheduler) as ex:
        advance, close = _progress("sweep", len(k_cs))
        try:
            rows = sw.sweep(k_cs, opts, progress=advance, executor=ex)
        finally:
            close()
    if csv_file is not None:
        _write(csv_file, formats.sweep_csv(rows), "table")
    if md_file is not None:
        _write(md_file, formats.sweep_markdown(rows), "table")
    if plot_file is not None:
        from hybridforce.output import plots

        trajectories = sw.run_sweep_trajectories(rows, opts=opts)  # simulate, then draw
        _plot(plot_file, lambda p: plots.plot_sweep(rows, trajectories, path=p))
    if json_:
        doc = {"options": opts.__dict__, "rows": [r.to_dict() for r in rows]}
        sys.stdout.write(formats.to_json(doc) + "\n")
    else:
        out = _stdout()
        for t in report.sweep_tables(rows, plain=not out.is_terminal):
            out.print(t)
        if opts.fixed is not None:
            out.print(report.sweep_fixed_table(rows, plain=not out.is_terminal))
    raise typer.Exit(0 if all(r.design_ok for r in rows) else 1)


# ---------------------------------------------------------------------------
# noise


def _noise_values(sigmas, sigma_x, rate, runs) -> None:
    for s in sigmas:
        if not (_finite(s) and s >= 0):
            raise _fail(f"hforce: error: --sigma: expected numbers >= 0, found {s}")
    if not (_finite(sigma_x) and sigma_x >= 0):
        raise _fail(f"hforce: error: --sigma-x: expected a number >= 0, found {sigma_x}")
    if not (_finite(rate) and rate > 0):
        raise _fail(f"hforce: error: --rate: expected a positive rate in Hz, found {rate}")
    if runs < 1:
        raise _fail(f"hforce: error: --runs: expected a whole number >= 1, found {runs}")


def _float_list(text: str, what: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise _fail(
            f"hforce: error: {what}: expected comma-separated numbers, found {text!r}"
        ) from None


@app.command("noise", short_help="Monte Carlo study of measurement noise: what hysteresis buys.")
def noise_cmd(
    config: Path | None = ConfigArg,
    sigma: str = typer.Option(
        "0,0.01,0.5,1,2",
        "--sigma",
        help="Force-noise sds (N), comma-separated (Fig. 9 uses 0.01, 0.5, 1, 2).",
    ),
    runs: int = typer.Option(100, "--runs", help="Runs per (law, sigma)."),
    law: str = typer.Option(
        "hybrid,threshold,disc",
        "--law",
        help="Laws, comma-separated: hybrid, threshold (no hysteresis), disc.",
    ),
    sigma_x: float = typer.Option(0.0, "--sigma-x", help="Position-noise sd (mm)."),
    seed: int = typer.Option(
        0,
        "--seed",
        callback=_whole(0),
        help="Noise seed (>= 0): same seed, same result, on any machine and any --jobs.",
    ),
    t_max: float = typer.Option(
        10.0, "--t-max", help="Length of each run (s), at most 1e4.", callback=_t_max
    ),
    rate: float | None = typer.Option(
        None,
        "--rate",
        help="Controller rate (Hz, at most 1e6), zero-order hold.  "
        "[default: the file's controller.rate, else 1000]",
        callback=lambda v: v if v is None else _rate(v),
        show_default=False,
    ),
    x0: str | None = typer.Option(
        None,
        "--x0",
        help="Initial state X1,X2 (mm, mm/s).  [default: -1,0]",
        callback=_x0,
        show_default=False,
    ),
    q0: int = typer.Option(0, "--q0", callback=_whole(0, 1), help="Initial logic state."),
    jobs: int = _jobs_option("chunks of runs in parallel"),
    scheduler: str | None = _scheduler_option(),
    json_: bool = JsonOpt,
    csv_file: Path | None = _output_option("--csv", "Write the results as CSV."),
    plot_file: Path | None = _output_option(
        "--plot",
        "Bounces, false detections, impacts above x2* and switches against sigma, "
        "and a Fig. 9 phase portrait, as PNG.",
    ),
    max_memory: int = MaxMemoryOpt,
) -> None:
    """Monte Carlo study of measurement noise (Theorem 6.4, Fig. 9): what hysteresis buys.

    The controller is sampled at --rate with a zero-order hold and sees the
    force (and position) plus Gaussian noise; the plant flows exactly between
    samples. For each law and sigma: bounce rate, switches, force error over
    the last second, peak force, the runs with a false detection (a switch to
    force control while x1 < 0) and the runs whose impact exceeds x2*. Exit
    code 1 when a hybrid run bounced.

    \b
    Examples:
      hforce noise --runs 200
      hforce noise --sigma 0,0.5,1 --law hybrid,threshold --runs 1000 --jobs 2 --json
      hforce noise configs/stiff.yaml --sigma-x 0.001 --plot noise.png
    """
    from hybridforce.studies import noise as nz

    sigmas = _float_list(sigma, "--sigma")
    laws = [v.strip() for v in law.split(",") if v.strip()]
    for v in laws:
        if v not in nz.SAMPLED_LAWS:
            raise _fail(f"hforce: error: --law: expected one of {', '.join(LAWS)}, found {v!r}")
    if not sigmas or not laws:
        raise _fail("hforce: error: --sigma and --law need at least one value each")
    if rate is None:  # the file's controller rate, else 1 kHz
        with _input_errors():
            rate = load_config(config).robot.rate or 1000.0
    _noise_values(sigmas, sigma_x, rate, runs)
    n = _samples(t_max, rate)
    cells = len(laws) * len(sigmas)
    jobs = _workers(jobs, cells * len(nz.cell_chunks(runs)), scheduler)
    budget = _Budget(max_memory)
    budget.add(
        min(runs, nz.CHUNK_RUNS) * _NOISE_PER_RUN * jobs,
        f"--runs {runs}" + (f" in {jobs} workers" if jobs > 1 else ""),
    )
    budget.add(cells * runs * _NOISE_PER_KEPT_RUN, f"--runs {runs}")
    budget.add(cells * _NOISE_PER_CELL, f"{len(laws)} laws x {len(sigmas)} sigmas")
    budget.add(_PER_WORKER * jobs * (jobs > 1), f"--jobs {jobs}")
    if plot_file is not None:
        traces = sum(1 for s in sigmas if s > 0) + 1
        per = _SAMPLED_PER_SAMPLE + _PLOT_PER_SAMPLE
        budget.add(traces * n * per, f"--plot ({traces} traces of {n} samples)")
    budget.check()
    _outputs(("--csv", csv_file), ("--plot", plot_file))
    d = _load_design(config)
    p = d.loop_params()
    start = x0 if x0 is not None else (-1.0, 0.0)
    with _executor(jobs, scheduler) as ex, _closing(_progress("noise", cells * runs)) as advance:
        res = nz.noise_study(
            p,
            sigmas,
            laws,
            runs=runs,
            x0=start,
            q0=q0,
            sigma_x=sigma_x,
            seed=seed,
            t_max=t_max,
            rate=rate,
            f_c_max=d.f_c_max,
            progress=advance,
            robot=None if d.robot.ideal else d.robot,
            executor=ex,
            x2_star=d.x2_star,
        )
    if csv_file is not None:
        keys = list(res[0].to_dict())
        _write(
            csv_file, formats.csv_text(keys, [list(r.to_dict().values()) for r in res]), "results"
        )
    if plot_file is not None:
        from hybridforce.output import plots

        robot = None if d.robot.ideal else d.robot
        traces, clean = nz.noise_traces(p, sigmas, start, q0, t_max, rate, sigma_x, seed, robot)
        shown = [s for s in sigmas if s > 0]  # the traces drawn, one per sigma > 0
        _plot(
            plot_file,
            lambda path: plots.plot_noise(res, traces, clean, design=d, path=path, sigmas=shown),
        )
    if json_:
        doc = {
            "controller": d.controller_dict(),
            "rate": rate,
            "seed": seed,
            "x0": list(start),
            "t_max": t_max,
            "x2_star": d.x2_star if math.isfinite(d.x2_star) else None,
            "results": [r.to_dict() for r in res],
        }
        sys.stdout.write(formats.to_json(doc) + "\n")
    else:
        out = _stdout()
        title = f"hforce noise: {rate:g} Hz, sigma_x {sigma_x:g} mm, seed {seed}"
        if math.isfinite(d.x2_star):
            title += f", x2* = {formats.fmt(d.x2_star)} mm/s"
        out.print(report.noise_table(res, title, plain=not out.is_terminal))
    bad = any(r.law == "hybrid" and (r.bounce_rate > 0 or r.diverged_rate > 0) for r in res)
    raise typer.Exit(1 if bad else 0)


# ---------------------------------------------------------------------------
# verify


def _count(value: int, what: str) -> int:
    if value < 2:
        raise _fail(f"hforce: error: {what}: expected a whole number >= 2, found {value}")
    return value


@app.command(
    "verify", short_help="Check any design: design checks plus simulation evidence (Remark 5.2)."
)
def verify_cmd(
    config: Path | None = ConfigArg,
    impacts: int = typer.Option(
        201, "--impacts", help="Impact velocities sampled in [0, x2*] (Remark 5.2)."
    ),
    starts: int = typer.Option(
        101, "--starts", help="Starts (-d, 0) sampled in K0 along the x1 axis."
    ),
    t_max: float = typer.Option(
        20.0, "--t-max", help="Length of each simulation (s), at most 1e4.", callback=_t_max
    ),
    law: Law = typer.Option(
        Law("hybrid"), "--law", help="The law simulated for the evidence. " + LAW_HELP + "."
    ),
    jobs: int = _jobs_option("chunks of evidence runs, or of surfaces of a box, in parallel"),
    scheduler: str | None = _scheduler_option(),
    json_: bool = JsonOpt,
    max_memory: int = MaxMemoryOpt,
) -> None:
    """Verify any design: every check of 'hforce design', plus simulation evidence for Remark 5.2.

    Keys given in CONFIG are checked as given; absent ones are synthesised as
    'hforce design' does, and the output says which is which. Then, by exact
    simulation: impacts at every sampled v in [0, x2*] switch to force control
    inside L_VF(r_max), never bounce and regulate f_c to f_c^d; every sampled
    start of K0 lands without bouncing. With a robot in CONFIG (plant.mass,
    controller.rate, sensor, actuator, environment.model), the certified
    starts also run on the robot's loop; rate_min, the lowest controller rate
    that works, is always reported. With a box of surfaces (environment.k_c
    or b_c a range), the controller is checked on a 5 x 5 grid of surfaces
    and 10 random ones (seed 0), each with its own P_f, and each check
    reports its coverage and worst surface. Exit code 0 when every check
    passes, 1 when one fails, 2 for bad input.

    \b
    Examples:
      hforce verify configs/paper_printed.yaml   # the printed P_f: fails Q_f
      hforce design -o d.yaml && hforce verify d.yaml
      hforce verify configs/stiff.yaml --json
      hforce verify configs/robot_steel.yaml     # the certified starts on the robot's loop
    """
    from hybridforce.studies.verify import verify

    _count(impacts, "--impacts")
    _count(starts, "--starts")
    budget = _Budget(max_memory)
    budget.add((impacts + starts) * _VERIFY_PER_RUN, f"--impacts {impacts} and --starts {starts}")
    budget.check()
    with _input_errors():
        cfg = load_config(config)
    if cfg.box is not None:
        from hybridforce.synthesis.robust import GRID, grid_surfaces, verify_box

        total = len(grid_surfaces(cfg.box, GRID)) + 10
        with _executor(jobs, scheduler) as ex, _closing(_progress("surfaces", total)) as advance:
            rb = verify_box(
                cfg, impacts=impacts, starts=starts, t_max=t_max, law=law.value, progress=advance,
                executor=ex,
            )  # fmt: skip
        _emit(
            json_, rb.to_dict, lambda plain: report.robust_tables(rb, plain=plain, command="verify")
        )
        raise typer.Exit(0 if rb.ok else 1)
    stages = _StageProgress()
    try:
        with _executor(jobs, scheduler) as ex:
            rep = verify(
                cfg, impacts=impacts, starts=starts, t_max=t_max, law=law.value,
                with_rate_min=True, progress=stages, executor=ex,
            )  # fmt: skip
    finally:
        stages.close()
    _emit(json_, rep.to_dict, lambda plain: report.verify_tables(rep, plain=plain))
    raise typer.Exit(0 if rep.ok else 1)


# ---------------------------------------------------------------------------
# basin


@app.command("report", short_help="One self-contained HTML design report for a reviewer.")
def report_cmd(
    config: Path | None = ConfigArg,
    output: Path = typer.Option(
        ..., "-o", "--output", help="The HTML file to write.", parser=_out_path, metavar="FILE"
    ),
    sweep_file: Path | None = typer.Option(
        None,
        "--sweep",
        help="Add the Table I comparison for this sweep file.",
        parser=_in_path,
        metavar="SWEEP",
        show_default=False,
    ),
    noise: bool = typer.Option(False, "--noise", help="Add a noise summary (100 runs per cell)."),
    basin: bool = typer.Option(
        False,
        "--basin",
        help="Add the basin map (both laws; 60 rows, 60 columns on x1 < 0 and 60 on x1 >= 0).",
    ),
) -> None:
    """Write one self-contained HTML report: design, checks, the Fig. 7 run, verification.

    Inline CSS, figures embedded as PNG data, nothing fetched: readable offline
    and printable. The header states the tool version, the input file's
    SHA-256 and the exact command. Exit code 0 when the design and its
    verification pass, 1 otherwise, 2 for bad input.

    \b
    Examples:
      hforce report -o report.html
      hforce report configs/robot_foam.yaml -o foam.html --basin --noise
      hforce report -o table1.html --sweep configs/table1.yaml
    """
    from hybridforce import __version__
    from hybridforce.studies import dossier

    if not _have_matplotlib():
        raise _fail(
            "hforce: error: report needs matplotlib for its figures: pip install 'hybridforce[plot]'"
        )
    _outputs(("-o", output))
    with _input_errors():
        load_config(config)
        if sweep_file is not None:
            from hybridforce.config.load import load_sweep_config

            load_sweep_config(sweep_file)
    stages = (
        ["simulate", "verify"]
        + ["basin"] * basin
        + ["noise"] * noise
        + ["sweep"] * (sweep_file is not None)
    )
    advance, close = _progress("report", len(stages))
    done = []

    def step(stage: str) -> None:
        done.append(stage)
        advance(len(done) - 1, len(stages))

    try:
        doc = dossier.build(
            config, basin_grid=60 if basin else 0, noise_runs=100 if noise else 0,
            sweep_file=sweep_file, progress=step,
        )  # fmt: skip
    finally:
        close()
    command = "hforce " + " ".join(sys.argv[1:]) if sys.argv[1:] else "hforce report"
    _write(output, html.html_report(doc, command, __version__), "report")
    raise typer.Exit(0 if doc.design.ok and doc.verify.ok else 1)


@app.command("basin", short_help="Grid of initial states: which reach f_c^d without bouncing.")
def basin_cmd(
    config: Path | None = ConfigArg,
    x1: str | None = typer.Option(
        None,
        "--x1",
        help="Range of x1 (mm), A..B.  [default: -2 d_cert..2 x1_F]",
        show_default=False,
    ),
    x2: str | None = typer.Option(
        None, "--x2", help="Range of x2 (mm/s), C..D.  [default: -2 x2*..2 x2*]", show_default=False
    ),
    grid: int = typer.Option(
        50,
        "--grid",
        help="Points per axis (N x N grid), >= 2; when the x1 range crosses the surface, "
        "N columns on x1 < 0 and --contact-grid more on x1 >= 0.",
    ),
    contact_grid: int | None = typer.Option(
        None,
        "--contact-grid",
        help="Columns of their own on the contact side 0 <= x1 <= B when A < 0 < B "
        "(0: one evenly spaced N x N grid), 0 or >= 2.  [default: N]",
        show_default=False,
    ),
    law: BasinLaw = typer.Option(
        BasinLaw("hybrid"), "--law", help=LAW_HELP + "; both: hybrid and disc side by side."
    ),
    q0: int = typer.Option(
        0, "--q0", callback=_whole(0, 1), help="Initial logic state of every run."
    ),
    t_max: float = typer.Option(
        20.0,
        "--t-max",
        help="Length of each run (s, at most 1e4); runs stop early inside a certified invariant set.",
        callback=_t_max,
    ),
    method: BasinMethod | None = typer.Option(
        None,
        "--method",
        help="exact: the continuous loop in closed form; sampled: the robot's sampled loop "
        "(noise-free; the file's filter, bias, delay, u_max and mass), a grid row at a time.  "
        "[default: sampled when the file sets controller.rate, else exact]",
        show_default=False,
    ),
    rate: float | None = typer.Option(
        None,
        "--rate",
        help="Controller rate (Hz) of --method sampled.  [default: the file's controller.rate, else 1000]",
        callback=lambda v: v if v is None else _rate(v),
        show_default=False,
    ),
    jobs: int = _jobs_option("chunks of grid rows in parallel"),
    scheduler: str | None = _scheduler_option(),
    json_: bool = JsonOpt,
    csv_file: Path | None = _output_option(
        "--csv", "Write one row per grid point: x1, x2, bounced, jumps, converged, certified, law."
    ),
    plot_file: Path | None = _output_option(
        "--plot", "Draw the grid coloured by outcome, with the certified sets, as PNG."
    ),
    max_memory: int = MaxMemoryOpt,
) -> None:
    """Which initial states reach the force set-point without bouncing, against the certified sets.

    Simulates H_cl (exact) from every point of a grid of initial states with
    logic state q0 (N x N; when the x1 range crosses the surface, N columns on
    x1 < 0 and --contact-grid columns on x1 >= 0, so the contact side keeps its
    resolution) and sets the outcome against the design's certified
    estimates: K0 (starts whose free flight reaches the surface at impact
    velocity <= x2*) for q0 = 0, L_VF(r_max) for q0 = 1. A certified start
    that bounces is a defect: reported on stderr, exit code 1. Bad ranges or
    grid sizes: exit code 2.

    \b
    Examples:
      hforce basin --grid 200 --jobs 2 --plot basin.png
      hforce basin configs/stiff.yaml --law both --json
      hforce basin --x1 -5..1 --x2 -10..10 --q0 1 --csv basin.csv
      hforce basin robot.yaml --method sampled --rate 200 --plot basin200.png
    """
    from hybridforce.studies import basin as bs

    if grid < 2:
        raise _fail(f"hforce: error: --grid: expected a whole number >= 2, found {grid}")
    n_contact = grid if contact_grid is None else contact_grid
    if n_contact < 0 or n_contact == 1:
        raise _fail(
            f"hforce: error: --contact-grid: expected 0 or a whole number >= 2, found {n_contact}"
        )
    try:
        r1 = bs.parse_range(x1, "--x1") if x1 is not None else None
        r2 = bs.parse_range(x2, "--x2") if x2 is not None else None
    except ValueError as e:
        raise _fail(f"hforce: error: {e}") from None
    laws = ["hybrid", "disc"] if law.value == "both" else [law.value]
    jobs = _workers(jobs, grid, scheduler)
    per = _BASIN_PER_POINT + _CSV_PER_SAMPLE * (csv_file is not None)
    per += _PLOT_PER_SAMPLE * (plot_file is not None)
    budget = _Budget(max_memory)
    cols = grid + n_contact  # at most: the contact columns exist when the x1 range crosses 0
    flags = f"--grid {grid}" + (f" --contact-grid {n_contact}" if contact_grid is not None else "")
    budget.add(grid * cols * len(laws) * per, f"{flags} ({grid * cols * len(laws)} runs)")
    budget.add(_PER_WORKER * jobs * (jobs > 1), f"--jobs {jobs}")
    budget.check()
    _outputs(("--csv", csv_file), ("--plot", plot_file))
    d = _load_design(config)
    robot = None
    if method is BasinMethod.sampled or (method is None and d.robot.sampled):
        robot = d.robot.at_rate(rate if rate is not None else (d.robot.rate or 1000.0))
        if robot.contact != "kelvin-voigt":
            raise _fail(
                f"hforce: error: --method sampled: expected kelvin-voigt contact for the basin, "
                f"found environment.model {robot.contact}"
            )
    dg = bs.default_grid(d, q0, grid)
    try:
        g = bs.Grid(
            r1 if r1 is not None else dg.x1, r2 if r2 is not None else dg.x2, grid, n_contact
        )
    except ValueError as e:  # the library names its parameters; say which option set each
        name, _, rest = str(e).partition(": ")
        flag = {"x1": "--x1", "x2": "--x2", "n": "--grid", "n_contact": "--contact-grid"}.get(
            name, name
        )
        raise _fail(f"hforce: error: {flag}: {rest}") from None
    if not bs.certificate_valid(d):
        failed = ", ".join(c.name for c in d.checks if not c.passed)
        sys.stderr.write(
            f"warning: the design fails its checks ({failed}): no certified set to compare with\n"
        )
    results = []
    with (
        _executor(jobs, scheduler) as ex,
        _closing(_progress("basin", grid * len(laws))) as advance,
    ):
        for i, lw in enumerate(laws):
            results.append(
                bs.basin(
                    d,
                    g,
                    lw,
                    q0,
                    t_max=t_max,
                    progress=lambda k, n, i=i: advance(i * grid + k, grid * len(laws)),
                    robot=robot,
                    executor=ex,
                )
            )
    doc = bs.basin_doc(d, results)
    if csv_file is not None:
        _write(
            csv_file,
            formats.csv_text(bs.CSV_COLUMNS, (row for r in results for row in r.csv_rows())),
            "grid",
        )
    if plot_file is not None:
        from hybridforce.output import plots

        _plot(plot_file, lambda path: plots.plot_basin(results, design=d, path=path))
    for r in results:
        if r.defect:
            pts = "; ".join(f"({x:.6g}, {y:.6g})" for x, y in r.defect_points())
            sys.stderr.write(
                f"hforce: DEFECT: {r.law} law, q0 = {r.q0}: {r.certified_bounced} certified starts bounced and "
                f"{r.certified_not_converged} did not converge, e.g. {pts}\n"
            )
    if json_:
        sys.stdout.write(formats.to_json(doc) + "\n")
    else:
        out = _stdout()
        out.print(report.basin_table(results, d, g, q0, plain=not out.is_terminal))
    raise typer.Exit(1 if doc["defect"] else 0)


def main() -> None:
    """Entry point of the ``hforce`` console script."""
    # The modules imported so far (numpy, typer, this one) live as long as the process:
    # exempt them from every garbage collection that the command's own imports and work
    # trigger (about 15 ms of ``hforce design``; benchmarks/run.py --startup).
    import gc

    gc.freeze()
    try:
        app(prog_name="hforce")
    except SystemExit:
        # click and typer turn a closed stdout (``hforce design | head -1``) into exit code 1,
        # which here means "a check failed": a reader that stopped reading is not a verdict
        if _stdout_closed():
            _exit_broken_pipe()
        _flush_or_exit()
        raise
    _flush_or_exit()


#: The exit code when the reader of stdout goes away: a process killed by SIGPIPE, as the shell reports it.
EXIT_BROKEN_PIPE = 141


def _stdout_closed() -> bool:
    """click and typer put a ``PacifyFlushWrapper`` on stdout where it broke (EPIPE), and nowhere else."""
    return "PacifyFlushWrapper" in type(sys.stdout).__name__


def _flush_or_exit() -> None:
    """Flush stdout now, so that a reader gone away is an exit code, not a message at interpreter exit."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        _exit_broken_pipe()


def _exit_broken_pipe() -> NoReturn:
    try:  # the interpreter flushes stdout once more at exit: into /dev/null, not into the closed pipe
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.__stdout__.fileno())
    except (OSError, AttributeError, ValueError):
        pass
    raise SystemExit(EXIT_BROKEN_PIPE)


if __name__ == "__main__":  # pragma: no cover
    main()
