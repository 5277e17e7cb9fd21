"""Tests of the ``hforce`` command line: every command's help, every exit code.

Exit codes (hybridforce.cli.app): 0 all checks pass, 1 a check failed, 2 bad input
or usage. Data goes to stdout, messages to stderr: the tests read the two
streams separately.
"""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hybridforce import paper
from hybridforce.cli.app import app
from hybridforce.config.load import load_config

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"
BAD_FILES = sorted(DATA.glob("bad_*.yaml"))

WORKED_YAML = "environment:\n  k_c: 10.0\n  b_c: 0.3\nsetpoint:\n  f_c_d: 5.0\n"
# Section VII's printed P_f (a = 2, b = 0.01, c = 0.06) with its k_f = 40: Q_f is indefinite
PRINTED_P_F_YAML = WORKED_YAML + "controller:\n  k_f: 40\n  P_f: [[2, 0.06], [0.06, 0.01]]\n"
CONTROLLER_KEYS = ("k_p", "k_d", "k_f", "x1_d", "gamma1", "gamma2")


def _runner() -> CliRunner:
    """A runner whose result has separate ``stdout`` and ``stderr``.

    click >= 8.2 (vendored by typer >= 0.26) always keeps them apart and has no
    ``mix_stderr``; older click needs ``mix_stderr=False``.
    """
    try:
        return CliRunner(mix_stderr=False)  # type: ignore[call-arg]
    except TypeError:
        return CliRunner()


RUNNER = _runner()


def run(*args: str):
    return RUNNER.invoke(app, [str(a) for a in args])


def write(tmp_path: Path, text: str, name: str = "input.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def expected_messages(path: Path) -> list[str]:
    """The ``# expect:`` lines at the top of a bad file (``str(Problem)`` without ``<file>:``)."""
    return [
        line.removeprefix("# expect: ")
        for line in path.read_text(encoding="utf-8").splitlines()
        if line.startswith("# expect: ")
    ]


def assert_usage_error(result, *fragments: str) -> list[str]:
    """Exit 2, nothing on stdout, no traceback; the stderr lines are returned."""
    assert result.exit_code == 2, (result.exit_code, result.stdout, result.stderr)
    assert result.stdout == ""
    assert "Traceback" not in result.stderr
    assert result.exception is None or isinstance(result.exception, SystemExit)
    for fragment in fragments:
        assert fragment in result.stderr, (fragment, result.stderr)
    return result.stderr.splitlines()


# --------------------------------------------------------------------------
# Help
# --------------------------------------------------------------------------

COMMANDS = [c.name or c.callback.__name__.replace("_", "-") for c in app.registered_commands]


@pytest.mark.parametrize("argv", [[], *[[name] for name in COMMANDS]], ids=["hforce", *COMMANDS])
def test_every_command_has_help_with_examples(argv: list[str]) -> None:
    for flag in ("--help", "-h"):
        result = run(*argv, flag)
        assert result.exit_code == 0, result.stderr
        assert "Example" in result.stdout
        assert "Usage:" in result.stdout


def test_no_command_shows_help_and_is_a_usage_error() -> None:
    result = run()
    assert result.exit_code == 2
    assert "Usage:" in result.stdout + result.stderr


def test_python_dash_m_hybridforce_help() -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run(
        [sys.executable, "-m", "hybridforce", "--help"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Example" in proc.stdout
    for name in COMMANDS:
        assert name in proc.stdout


@pytest.mark.parametrize(
    "args", [["design"], ["design", "--json"], ["sweep", "--kc", "10", "--json"], ["--version"]]
)
def test_a_reader_that_goes_away_is_exit_141_not_a_failed_check(args) -> None:
    """``hforce design | head -1``: stdout closed before the first write. Exit 1 would say "a check failed"."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "hybridforce", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    proc.stdout.close()  # the command takes a few hundred ms to import: every write finds it closed
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert err == ""  # no traceback, no "Exception ignored" at exit


def _hforce_subprocess(*args: str, stdin: str = "") -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run(
        [sys.executable, "-m", "hybridforce", *args],
        input=stdin, capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip


def test_a_dash_config_is_read_from_stdin() -> None:
    text = (REPO / "configs" / "paper_example.yaml").read_text(encoding="utf-8")
    piped = _hforce_subprocess("design", "-", "--json", stdin=text)
    named = _hforce_subprocess("design", str(REPO / "configs" / "paper_example.yaml"), "--json")
    assert piped.returncode == named.returncode == 0, piped.stderr
    a, b = json.loads(piped.stdout), json.loads(named.stdout)
    a.pop("source", None), b.pop("source", None)
    assert a == b


def test_a_dash_config_with_bad_yaml_on_stdin_is_one_line_and_exit_2() -> None:
    proc = _hforce_subprocess("design", "-", stdin="environment: {k_c: -1}\n")
    assert proc.returncode == 2
    assert "k_c" in proc.stderr and "Traceback" not in proc.stderr


def test_a_dash_output_is_stdout_and_refused_where_the_report_goes() -> None:
    """``--csv -`` is stdout, never a file named "-"; the report goes to the same pipe: exit 2."""
    proc = _hforce_subprocess("simulate", "--csv", "-")
    assert proc.returncode == 2
    assert "expected a file other than stdout" in proc.stderr
    assert not (Path.cwd() / "-").exists()


# --------------------------------------------------------------------------
# design: exit 0 and its outputs
# --------------------------------------------------------------------------


def test_design_without_arguments_is_the_worked_example_beside_the_paper() -> None:
    result = run("design")
    assert result.exit_code == 0, result.stderr
    out = result.stdout
    assert "paper (Sec. VII)" in out
    # Section VII's printed values, shown in the paper column
    for printed in ("0.71", "0.79", "1.32", "2.64", "0.61", "1.98", "1.58", "4.4", "0.18"):
        assert printed in out, printed
    assert "FAIL" not in out


def test_design_json_is_one_document_with_the_documented_keys() -> None:
    result = run("design", "--json")
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)  # the whole of stdout is one JSON document
    assert set(doc["environment"]) >= {"k_c", "b_c"}
    assert set(doc["setpoint"]) >= {"f_c_d", "f_c_max"}
    assert set(doc["controller"]) >= set(CONTROLLER_KEYS)
    assert set(doc["lyapunov"]) >= {"P_f", "Q_f", "rho", "rho_interval", "beta"}
    bounds = {
        "x1_F",
        "x2_star",
        "x2_star_sup",
        "r_max",
        "gamma1_min",
        "gamma1_max",
        "x1_d_min",
        "gamma2_min",
        "gamma2_max",
        "k_f_interval",
        "k_f_eq12",
    }
    assert set(doc["bounds"]) >= bounds
    assert isinstance(doc["checks"], list) and doc["checks"]
    for c in doc["checks"]:
        assert set(c) >= {"name", "passed", "value", "bound"}
        assert isinstance(c["passed"], bool)
    assert doc["ok"] is True
    assert all(c["passed"] for c in doc["checks"])
    # the numbers are the worked example's (Section VII): gamma1_max 0.71 N, x2* 4.4 mm/s
    assert round(doc["bounds"]["gamma1_max"], 2) == paper.WORKED_EXAMPLE["gamma1_max"]
    assert round(doc["bounds"]["x2_star"], 1) == paper.WORKED_EXAMPLE["x2_star"]
    assert len(doc["lyapunov"]["P_f"]) == 2 and all(len(row) == 2 for row in doc["lyapunov"]["P_f"])


def test_design_output_file_loads_back_to_the_same_controller(tmp_path: Path) -> None:
    out = tmp_path / "out.yaml"
    first = run("design", "--json", "-o", out)
    assert first.exit_code == 0, first.stderr
    assert "wrote design" in first.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.yaml"]  # no temporary file left
    cfg = load_config(out)
    assert cfg.controller.P_f is not None
    again = run("design", out, "--json")
    assert again.exit_code == 0, again.stderr
    a, b = json.loads(first.stdout), json.loads(again.stdout)
    for key in CONTROLLER_KEYS:
        assert b["controller"][key] == pytest.approx(a["controller"][key], rel=1e-12), key
    for i in range(2):
        assert b["lyapunov"]["P_f"][i] == pytest.approx(a["lyapunov"]["P_f"][i], rel=1e-12)
    assert b["ok"] is True
    assert set(b["given"]) >= {"P_f", *CONTROLLER_KEYS}


def test_design_output_into_a_missing_directory_is_a_one_line_error(tmp_path: Path) -> None:
    target = tmp_path / "no" / "such" / "dir" / "out.yaml"
    lines = assert_usage_error(run("design", "-o", target), str(target))
    assert len(lines) == 1 and lines[0].startswith("hforce: error: ")
    assert not (tmp_path / "no").exists()


# --------------------------------------------------------------------------
# exit 1: a check fails
# --------------------------------------------------------------------------


def test_printed_P_f_fails_the_Q_f_check_with_exit_1(tmp_path: Path) -> None:
    path = write(tmp_path, PRINTED_P_F_YAML)
    result = run("design", path, "--json")
    assert result.exit_code == 1, result.stderr
    doc = json.loads(result.stdout)
    assert doc["ok"] is False
    q_checks = [c for c in doc["checks"] if "Q_f" in c["name"]]
    assert q_checks and not any(c["passed"] for c in q_checks)
    # the table says so too
    table = run("design", path)
    assert table.exit_code == 1
    assert "FAIL" in table.stdout


def test_infeasible_margin_exits_1(tmp_path: Path) -> None:
    # margin 0 asks for x2* = x2*_sup, reached only at the open end of the admissible rho interval
    path = write(tmp_path, WORKED_YAML + "controller:\n  margin: 0.0\n")
    result = run("design", path, "--json")
    assert result.exit_code == 1, result.stderr
    doc = json.loads(result.stdout)
    assert doc["ok"] is False
    failed = {c["name"] for c in doc["checks"] if not c["passed"]}
    assert any("Q_f" in n or "rho" in n for n in failed)


# --------------------------------------------------------------------------
# exit 2: bad input files
# --------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["design", "simulate"])
@pytest.mark.parametrize("path", BAD_FILES, ids=lambda p: p.stem)
def test_bad_file_is_exit_2_with_one_line_per_problem(path: Path, command: str) -> None:
    expected = expected_messages(path)
    assert expected, f"{path.name} carries no '# expect:' line"
    lines = assert_usage_error(run(command, path))
    assert len(lines) == len(expected), lines
    prefix = f"hforce: error: {path}"
    for line, message in zip(lines, expected):
        assert line.startswith(prefix), line
        assert line.removeprefix(prefix).removeprefix(":").lstrip() == message


@pytest.mark.parametrize("command", ["design", "simulate"])
def test_missing_file_is_exit_2(tmp_path: Path, command: str) -> None:
    missing = tmp_path / "missing.yaml"
    lines = assert_usage_error(run(command, missing), str(missing), "no such file")
    assert lines == [
        f"hforce: error: {missing}: expected an existing YAML file, found no such file"
    ]


# --------------------------------------------------------------------------
# simulate
# --------------------------------------------------------------------------


def test_simulate_without_arguments_exits_0() -> None:
    result = run("simulate")
    assert result.exit_code == 0, result.stderr
    assert "bounced" in result.stdout


def test_simulate_json_has_the_documented_keys() -> None:
    result = run("simulate", "--json")
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    keys = {
        "bounced", "bounces", "jumps", "impact_velocity", "peak_penetration", "peak_force", "exceeds_f_c_max",
        "force_overshoot", "settling_time", "final_state", "final_q", "final_force", "termination", "events",
        "environment", "controller",
    }  # fmt: skip
    assert set(doc) >= keys
    assert set(doc["controller"]) >= set(CONTROLLER_KEYS)
    assert set(doc["environment"]) >= {"k_c", "b_c"}
    assert doc["events"], "the worked example makes contact and switches"
    for event in doc["events"]:
        assert set(event) >= {"t", "j", "kind", "x", "q"}
        assert len(event["x"]) == 2
    # Fig. 7: from (-1, 0) the worked example does not bounce and regulates the force to f_c_d
    assert doc["bounced"] is False
    assert doc["final_force"] == pytest.approx(5.0, rel=1e-3)


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--x0", "abc"], "'abc'"),
        (["--x0", "1,2,3"], "'1,2,3'"),
        (["--law", "sideways"], "'sideways'"),
        (["--t-max", "-1"], "positive"),
        (["--q0", "3"], "1"),
        (["--contact", "foo"], "'foo'"),
        (["--method", "bar"], "'bar'"),
    ],
    ids=lambda v: v if isinstance(v, str) else " ".join(v),
)
def test_simulate_bad_option_is_exit_2_with_a_clear_message(args: list[str], fragment: str) -> None:
    result = run("simulate", *args)
    assert_usage_error(result, args[0], fragment, "Invalid value")


def test_simulate_csv_has_the_documented_header(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    result = run("simulate", "--csv", path)
    assert result.exit_code == 0, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]
    rows = list(csv.reader(io.StringIO(path.read_text(encoding="utf-8"))))
    assert rows[0] == ["t", "j", "x1", "x2", "q", "f_c"]
    assert len(rows) > 2
    t = [float(r[0]) for r in rows[1:]]
    assert t == sorted(t) and t[0] == pytest.approx(0.0, abs=1e-12)
    assert {int(r[4]) for r in rows[1:]} <= {0, 1}


@pytest.mark.parametrize("extra", [[], ["--sigma", "0.5", "--seed", "2"]], ids=["exact", "sampled"])
def test_simulate_json_arc_is_the_hybrid_time_domain(extra) -> None:
    """`arc` lists piece boundaries: a jump is two points with the same t and consecutive j."""
    result = run("simulate", "--json", *extra)
    assert result.exit_code == 0
    arc = json.loads(result.stdout)["arc"]
    t, j, q = arc["t"], arc["j"], arc["q"]
    assert len(t) == len(j) == len(q) == len(arc["x"])
    assert t == sorted(t) and t[0] == 0.0 and t[-1] == 10.0
    jumps = [k for k in range(1, len(j)) if j[k] != j[k - 1]]
    assert jumps, "the worked example switches once"
    for k in jumps:
        assert t[k] == t[k - 1] and j[k] == j[k - 1] + 1 and q[k] != q[k - 1]


def test_version() -> None:
    from hybridforce import __version__

    result = run("--version")
    assert result.exit_code == 0
    assert result.stdout.strip() == f"hforce {__version__}"


@pytest.mark.parametrize("args", [["design"], ["design", "--json"], ["simulate", "--json"]])
def test_a_closed_or_full_stdout_is_one_line_and_exit_2(args) -> None:
    """``hforce design >&-`` and ``> /dev/full``: one line on stderr, exit 2, no traceback."""
    base = [sys.executable, "-m", "hybridforce", *args]
    closed = subprocess.run(
        base, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        timeout=120, close_fds=True, preexec_fn=lambda: os.close(1),
    )  # fmt: skip
    assert closed.returncode == 2, closed.stderr
    assert closed.stderr.count("\n") == 1 and "closed" in closed.stderr
    if os.path.exists("/dev/full"):
        with open("/dev/full", "w") as full:
            r = subprocess.run(
                base, cwd=REPO, stdout=full, stderr=subprocess.PIPE, text=True, timeout=120
            )
        assert r.returncode == 2, r.stderr
        assert (
            r.stderr.count("\n") == 1
            and "No space left" in r.stderr
            and "Traceback" not in r.stderr
        )


@pytest.mark.parametrize(
    "args,fragment",
    [
        (["simulate", "--t-max", "abc"], "--t-max"),
        (["simulate", "--bogus"], "--bogus"),
        (["design", "--rate-min", "--output"], "--output"),
        (["simulate", "--law", "nope"], "--law"),
        (["design", "-o", "nodir/"], "a directory"),
        (["nocommand"], "nocommand"),
    ],
    ids=[
        "not a number",
        "unknown option",
        "missing value",
        "bad choice",
        "trailing slash",
        "unknown command",
    ],
)
def test_a_usage_error_is_one_line(args: list[str], fragment: str) -> None:
    """click prints three lines (usage, hint, error); hforce one, as for every bad input."""
    r = subprocess.run([sys.executable, "-m", "hybridforce", *args], capture_output=True,
                       text=True, timeout=60)  # fmt: skip
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hforce: error: "), lines
    assert fragment in lines[0] and "--help" in lines[0]
    if args[0] != "nocommand":  # the help it points to is the command's own
        assert f"see 'hforce {args[0]} --help'" in lines[0], lines[0]
