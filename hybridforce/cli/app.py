"""The ``hforce`` command line: the typer app, and errors as exit codes.

Exit codes: 0 all checks pass (or the run did what was asked), 1 a check
failed (or the arm bounced, chattered or exceeded f_c_max), 2 bad input or
usage, 141 stdout closed by its reader. Data goes to stdout, progress and
errors to stderr.

Each command family has a module (:mod:`.design`, :mod:`.simulate`,
:mod:`.sweep`, :mod:`.noise`, :mod:`.verify`, :mod:`.report`, :mod:`.basin`)
whose command imports the library in its body. They share :mod:`.options`
(every shared option declared once), :mod:`.console` (stdout, stderr, exit 2
for bad input), :mod:`.files` (the files read and written) and
:mod:`.budget` (limits, budgets, the executor). This module registers the
commands in the order ``hforce --help`` lists them.
"""

from __future__ import annotations

import os
import sys
from typing import NoReturn, get_origin

import typer
import typer.core

from hybridforce.cli import (
    basin,
    design,
    export,
    identify,
    noise,
    report,
    simulate,
    sweep,
    tune,
    verify,
)
from hybridforce.errors import ClusterError, ConfigError, UsageError

__all__ = ["COMMANDS", "EXIT_BROKEN_PIPE", "DeferredCoercion", "app", "main"]


class _Commands(typer.core.TyperGroup):
    """The command group, with a last-resort handler: no exception escapes as a traceback.

    Every input is checked where it enters (options in cli/options.py, files in config/);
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
                "keep the inputs inside their supported ranges (docs/configuration.md)"
            )
        except ClusterError as e:
            _last_resort(f"hforce: error: {e.about}: {' '.join(str(e).splitlines())}")
        except _broken_pool() as e:
            _last_resort(f"hforce: error: a worker process died ({e}); try fewer --jobs")

    def parse_args(self, ctx, args):
        _defer_coercion(self.get_params(ctx))
        return super().parse_args(ctx, args)

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        """click's main, with a usage error as one line: ``hforce: error: ...``, exit code 2.

        click prints a usage error on three lines (usage, a hint, the error) and
        typer, on a terminal, in a box; a bad option is bad input like any other,
        so it is one line, naming the option, as every other error of hforce.
        """
        # typer carries its own copy of click: its exception classes, by name
        bases = {c.__name__: c for c in typer.BadParameter.__mro__}
        usage_error, click_error = bases["UsageError"], bases["ClickException"]
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            rv = super().main(*args, standalone_mode=False, **kwargs)
        except usage_error as e:
            if type(e).__name__ == "NoArgsIsHelpError":  # bare ``hforce``: the help, exit 2
                e.show()
                sys.exit(e.exit_code)
            where = e.ctx.command_path if e.ctx is not None else "hforce"
            if where == "hforce":  # an option's missing value is reported from the group
                given = args[0] if args else sys.argv[1:]
                named = [a for a in given if a in {c[0] for c in COMMANDS}]
                where = f"hforce {named[0]}" if named else where
            message = " ".join(e.format_message().split())
            sys.stderr.write(f"hforce: error: {message} (see '{where} --help')\n")
            sys.exit(2)
        except click_error as e:
            sys.stderr.write(f"hforce: error: {' '.join(e.format_message().split())}\n")
            sys.exit(e.exit_code)
        except typer.Abort:
            sys.stderr.write("hforce: aborted\n")
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)


class _Command(typer.core.TyperCommand):
    """A command whose options build typer's coercion only when needed (:class:`DeferredCoercion`).

    Used by ``hforce design``, whose start-up is a goal (issue 14); the other
    commands run for seconds, where typer's pydantic import does not count.
    """

    def parse_args(self, ctx, args):
        _defer_coercion(self.get_params(ctx))
        return super().parse_args(ctx, args)


class DeferredCoercion:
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
    """Give each typer parameter not yet coerced a :class:`DeferredCoercion`.

    A typer without these internals (older or newer than 0.2x) is left as it is.
    """
    for param in params:
        if (
            getattr(param, "_runtime_param", ...) is None
            and hasattr(param, "get_runtime_param")
            and hasattr(param, "type_descriptor")
        ):
            param._runtime_param = DeferredCoercion()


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


# ---------------------------------------------------------------------------
# the commands, in the order of ``hforce --help``: (name, function, one line of help, class)

COMMANDS = (
    ("design", design.design_cmd,
     "Section V synthesis from k_c, b_c, f_c^d, and every check it relies on.", _Command),
    ("simulate", simulate.simulate_cmd,
     "Simulate H_cl exactly on hybrid time: bounce, impact, force settling.", None),
    ("sweep", sweep.sweep_cmd,
     "Regenerate Table I (H_cl vs the disc. law) beside the printed numbers.", None),
    ("noise", noise.noise_cmd,
     "Monte Carlo study of measurement noise: what hysteresis buys.", None),
    ("verify", verify.verify_cmd,
     "Check any design: design checks plus simulation evidence (Remark 5.2).", None),
    ("tune", tune.tune_cmd, "Choose the gains for a file's environment and robot (seeded search).", None),
    ("report", report.report_cmd,
     "One self-contained HTML design report for a reviewer.", None),
    ("identify", identify.identify_cmd, "Fit the contact (k_c, b_c or Hunt-Crossley) of a force log.", None),
    ("basin", basin.basin_cmd,
     "Grid of initial states: which reach f_c^d without bouncing.", None),
    ("export", export.export_cmd, "The design's controller as Python, C or ROS 2 parameters.", None),
)  # fmt: skip
for _name, _function, _short_help, _cls in COMMANDS:
    app.command(_name, cls=_cls, short_help=_short_help)(_function)
del _name, _function, _short_help, _cls


def main() -> None:
    """Entry point of the ``hforce`` console script."""
    # The modules imported so far (numpy, typer, this one) live as long as the process:
    # exempt them from every garbage collection that the command's own imports and work
    # trigger (about 15 ms of ``hforce design``; benchmarks/run.py --startup).
    import gc

    gc.freeze()
    if sys.stdout is None:  # started with stdout closed (``hforce design >&-``)
        sys.stderr.write("hforce: error: stdout: expected an open stream, found it closed\n")
        raise SystemExit(2)
    try:
        app(prog_name="hforce")
    except OSError as e:  # stdout full (/dev/full) or broken while writing the result
        if not _is_stream_error(e):
            raise
        _stdout_failed(e)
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
    except OSError as e:
        _stdout_failed(e)


def _is_stream_error(e: OSError) -> bool:
    """An error of writing a stream (full, broken, gone), not of a file the command opened."""
    import errno

    codes = {errno.ENOSPC, errno.EPIPE, errno.EIO, errno.EBADF, errno.EFBIG}
    return e.errno in codes and getattr(e, "filename", None) is None


def _stdout_failed(e: OSError) -> NoReturn:
    """A write to stdout failed: 141 for a reader gone away, else one line and exit 2."""
    import errno

    if e.errno == errno.EPIPE:
        _exit_broken_pipe()
    try:  # nothing more into the failed stream at interpreter exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.__stdout__.fileno())
    except (OSError, AttributeError, ValueError):
        pass
    sys.stderr.write(f"hforce: error: stdout: cannot write the output ({e.strerror or e})\n")
    raise SystemExit(2)


def _exit_broken_pipe() -> NoReturn:
    try:  # the interpreter flushes stdout once more at exit: into /dev/null, not into the closed pipe
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.__stdout__.fileno())
    except (OSError, AttributeError, ValueError):
        pass
    raise SystemExit(EXIT_BROKEN_PIPE)


if __name__ == "__main__":  # pragma: no cover
    main()
