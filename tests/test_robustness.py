"""Robustness: no input crashes or hangs ``hforce`` (docs/reliability.md).

Two hypothesis tests generate malformed YAML and bad command-line arguments
for every command and assert exit code 2, one message and no traceback, in
bounded time (a per-example deadline) and memory (peak RSS growth, and a
subprocess under an address-space limit). Then one regression test per case
of the robustness issue: YAML bounds, option ranges, resource limits, output
files, signals and the smaller defects.
"""

from __future__ import annotations

import json
import os
import re
import resource
import signal
import stat
import subprocess
import sys
import tempfile
import textwrap
import time
from datetime import timedelta
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from hybridforce.cli.app import app

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
ENV = {**os.environ, "PYTHONPATH": str(REPO), "OPENBLAS_NUM_THREADS": "1"}
posix_only = pytest.mark.skipif(os.name != "posix", reason="POSIX devices, FIFOs and signals")

WORKED = {"environment": {"k_c": 10.0, "b_c": 0.3}, "setpoint": {"f_c_d": 5.0}}
# Fast options for each command, so that a valid input would finish quickly too.
FAST = {
    "design": [],
    "simulate": ["--t-max", "1"],
    "verify": ["--impacts", "2", "--starts", "2", "--t-max", "1"],
    "basin": ["--grid", "2", "--t-max", "1"],
    "noise": ["--runs", "1", "--sigma", "0", "--law", "hybrid", "--t-max", "0.01"],
    "tune": ["--budget", "10"],
}
CONFIG_COMMANDS = list(FAST)
ALL_COMMANDS = [*CONFIG_COMMANDS, "sweep"]


def _runner() -> CliRunner:
    try:
        return CliRunner(mix_stderr=False)  # type: ignore[call-arg]
    except TypeError:
        return CliRunner()


RUNNER = _runner()


def run(*args: object):
    return RUNNER.invoke(app, [str(a) for a in args])


def assert_exit_2(result, *fragments: str) -> list[str]:
    """Exit 2, a message on stderr, no traceback, no exception other than the exit."""
    output = result.stdout + result.stderr
    assert result.exit_code == 2, (result.exit_code, output[-2000:])
    assert "Traceback" not in output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert result.stderr.strip()
    for fragment in fragments:
        assert fragment in result.stderr, (fragment, result.stderr)
    return result.stderr.splitlines()


def one_line_error(result, *fragments: str) -> str:
    lines = assert_exit_2(result, *fragments)
    assert len(lines) == 1 and lines[0].startswith("hforce: error: "), lines
    return lines[0]


def peak_rss_mib() -> float:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1 << 20) if sys.platform == "darwin" else peak / 1024


def alias_bomb(levels: int = 9, width: int = 9) -> str:
    """The issue's bomb: nine levels of nine aliases, 533 bytes, 9**9 nodes expanded."""
    lines = ["a0: &a0 [" + ", ".join(['"lol"'] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


def merge_bomb(levels: int = 8, width: int = 9) -> str:
    lines = ["m0: &m0 {x: 1, y: 2, z: 3}"]
    for i in range(1, levels):
        lines.append(f"m{i}: &m{i} {{<<: [" + ", ".join([f"*m{i - 1}"] * width) + "]}")
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def scratch():
    """A directory for the generated files and bad output paths (module-scoped for hypothesis)."""
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        (root / "a_directory").mkdir()
        (root / "a_directory" / "sub.png").mkdir()
        yield root


# --------------------------------------------------------------------------
# hypothesis: malformed YAML, every command
# --------------------------------------------------------------------------

NUMBER_KEYS = [
    ("environment", "k_c"), ("environment", "b_c"), ("setpoint", "f_c_d"), ("setpoint", "f_c_max"),
    ("controller", "k_p"), ("controller", "k_d"), ("controller", "k_f"), ("controller", "force_bandwidth"),
    ("controller", "rho"), ("controller", "margin"), ("controller", "x1_d"), ("controller", "x1_d_factor"),
    ("controller", "gamma1"), ("controller", "gamma1_position"), ("controller", "gamma2"),
    ("controller", "gamma2_position"), ("controller", "P_f"),
]  # fmt: skip
# values that no key admits: not numbers, not finite, or far outside every supported range
BAD_VALUES = st.one_of(
    st.sampled_from(
        [float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 1e20, -1e20, 10**400]
    ),
    st.sampled_from([True, False, None, [], {}, [1.0, 2.0], {"a": 1}, [[1, 2], [3]], "", "1e3"]),
    st.text(max_size=12),
    st.recursive(
        st.lists(st.floats(allow_nan=False), max_size=3),
        lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=3), inner),
        max_leaves=8,
    ),
)
BAD_MATRICES = st.sampled_from(
    ["x", 1.0, None, [], [[1.0, 2.0]], [[1.0, 2.0], [3.0, 4.0]], [[float("nan"), 0.0], [0.0, 1.0]],
     [[1e20, 0.0], [0.0, 1.0]], [[1.0, 0.0], [0.0]], [[True, 0.0], [0.0, 1.0]], {"a": 1}]
)  # fmt: skip
UNPRINTABLE = st.sampled_from(
    [chr(c) for c in [*range(0, 9), 11, 12, *range(14, 32), 127, *range(0x80, 0x85)]]
    + ["\ufffe", "\uffff"]
)


def _dump(mapping) -> str:
    return yaml.safe_dump(mapping, default_flow_style=False, allow_unicode=True)


@st.composite
def malformed_configs(draw) -> bytes:
    """A configuration file with at least one defect that makes it bad input."""
    cfg = json.loads(json.dumps(WORKED))
    kind = draw(
        st.sampled_from(
            ["value", "unknown", "missing", "section", "unprintable", "bomb", "merge",
             "recursive", "deep", "bytes", "duplicate", "not-utf8", "random"]
        )
    )  # fmt: skip
    if kind == "value":
        section, key = draw(st.sampled_from(NUMBER_KEYS))
        cfg.setdefault(section, {})[key] = draw(BAD_MATRICES if key == "P_f" else BAD_VALUES)
        return _dump(cfg).encode()
    if kind == "unknown":
        name = draw(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=10))
        where = draw(st.sampled_from(["", "environment", "setpoint", "controller"]))
        known = {"", "environment", "setpoint", "controller", "k_c", "b_c", "f_c_d", "f_c_max"}
        known |= {k for _, k in NUMBER_KEYS}
        if name in known:
            name += "_x"
        (cfg if not where else cfg.setdefault(where, {}))[name] = 1.0
        return _dump(cfg).encode()
    if kind == "missing":
        section, key = draw(
            st.sampled_from(
                [("environment", "k_c"), ("environment", "b_c"), ("setpoint", "f_c_d"),
                 ("environment", None), ("setpoint", None)]
            )
        )  # fmt: skip
        if key is None:
            del cfg[section]
        else:
            del cfg[section][key]
        return _dump(cfg).encode()
    if kind == "section":
        section = draw(st.sampled_from(["environment", "setpoint", "controller"]))
        cfg[section] = draw(st.sampled_from([[], [1, 2], "text", 3.0, True]))
        return _dump(cfg).encode()
    text = _dump(cfg)
    if kind == "unprintable":
        at = draw(st.integers(0, len(text)))
        return (text[:at] + draw(UNPRINTABLE) + text[at:]).encode("utf-8", "surrogatepass")
    if kind == "bomb":
        return (text + alias_bomb(draw(st.integers(5, 9)), draw(st.integers(7, 9)))).encode()
    if kind == "merge":
        return (text + merge_bomb(draw(st.integers(6, 8)), draw(st.integers(8, 9)))).encode()
    if kind == "recursive":
        return (text + "loop: &loop [1, *loop]\n").encode()
    if kind == "deep":
        depth = draw(st.sampled_from([50, 500, 5000]))
        return (text + "controller:\n  k_p: " + "[" * depth + "]" * depth + "\n").encode()
    if kind == "bytes":
        return draw(st.binary(max_size=200)) + b"\x00"
    if kind == "duplicate":
        return (text + "environment:\n  k_c: 10.0\n  b_c: 0.3\n").encode()
    if kind == "not-utf8":
        at = draw(st.integers(0, len(text)))
        raw = text.encode()
        return raw[:at] + draw(st.sampled_from([b"\xff", b"\xc3", b"\xb5", b"\xe2\x82"])) + raw[at:]
    return draw(st.text(max_size=200)).encode("utf-8", "surrogatepass") + b"\x07"


def test_hypothesis_malformed_yaml_exits_2_in_bounded_time_and_memory(scratch: Path) -> None:
    before = peak_rss_mib()
    counter = iter(range(10**9))

    @settings(
        max_examples=150,
        deadline=timedelta(seconds=5),
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(raw=malformed_configs(), command=st.sampled_from(CONFIG_COMMANDS))
    def check(raw: bytes, command: str) -> None:
        path = scratch / f"fuzz{next(counter)}.yaml"
        path.write_bytes(raw)
        assert_exit_2(run(command, path, *FAST[command]))

    check()
    assert peak_rss_mib() - before < 400


@st.composite
def malformed_sweep_files(draw) -> bytes:
    body = {"k_c": [1.0, 10.0], "points": None}
    del body["points"]
    kind = draw(st.sampled_from(["value", "unknown", "kc", "choice", "bomb", "unprintable"]))
    if kind == "value":
        key = draw(st.sampled_from(["b_c", "f_c_d", "k_p", "k_d", "force_bandwidth", "search_range", "t_max"]))  # fmt: skip
        body[key] = draw(BAD_VALUES)
    elif kind == "unknown":
        body["no_such_key"] = 1
    elif kind == "kc":
        body["k_c"] = draw(
            st.sampled_from([[], [0.0], [-1.0], ["a"], "1..", "x..y", 5.0, {"a": 1}, [1e300]])
        )
    elif kind == "choice":
        body[draw(st.sampled_from(["contact", "bounce"]))] = draw(st.text(max_size=5))
    text = yaml.safe_dump({"sweep": body})
    if kind == "bomb":
        text += alias_bomb()
    if kind == "unprintable":
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(UNPRINTABLE) + text[at:]
    return text.encode("utf-8", "surrogatepass")


def test_hypothesis_malformed_sweep_files_exit_2(scratch: Path) -> None:
    counter = iter(range(10**9))

    @settings(max_examples=40, deadline=timedelta(seconds=5))
    @given(raw=malformed_sweep_files())
    def check(raw: bytes) -> None:
        path = scratch / f"sweep{next(counter)}.yaml"
        path.write_bytes(raw)
        assert_exit_2(run("sweep", path))

    check()


# --------------------------------------------------------------------------
# hypothesis: bad arguments, every command
# --------------------------------------------------------------------------

BAD_FLOAT = ["abc", "", "nan", "inf", "-inf", "1e400"]
BAD_TIME = [*BAD_FLOAT, "0", "-1", "1e308", "20000"]
BAD_RATE = [*BAD_FLOAT, "0", "-1", "1e9"]
BAD_NOISE = [*BAD_FLOAT, "-1"]
BAD_X0 = ["abc", "1", "1,2,3", "nan,0", "1e308,0", "0,-1e7", "", ",", "inf,inf"]
BAD_RANGE = ["1..-1", "0..0", "abc", "nan..1", "-1e308..1", "1..2..3", "", "..", "1e7..1e8"]
BAD_MEMORY = ["0", "1k", "x", "-5G", "nan", "", "1e400", "2 parsecs"]
BAD_JOBS = ["0", "-1", "x", "1000", "1.5"]


def _bad_outputs(root: Path, flags: list[str]) -> list[tuple[str, ...]]:
    out: list[tuple[str, ...]] = []
    for flag in flags:
        out += [
            (flag, ""),
            (flag, str(root / "a_directory")),
            (flag, str(root / "no" / "such" / "dir" / "f.png")),
        ]
    if "--plot" in flags:
        out += [("--plot", str(root / "x.txt")), ("--plot", str(root / "a_directory" / "sub.png"))]
    if len(flags) > 1:
        same = str(root / "same.png")
        out.append((flags[0], same, flags[-1], same))
    return out


def bad_arguments(root: Path) -> dict[str, list[tuple[str, ...]]]:
    """For each command, (option, value, ...) groups each of which is bad input by itself."""

    def opts(flag: str, values: list[str]) -> list[tuple[str, ...]]:
        return [(flag, v) for v in values]

    simulate = [
        *opts("--x0", BAD_X0), *opts("--q0", ["2", "-1", "x"]), *opts("--law", ["x", ""]),
        *opts("--contact", ["x"]), *opts("--t-max", BAD_TIME), *opts("--j-max", ["0", "-5", "1.5", "1000000"]),
        *opts("--method", ["x"]), *opts("--sigma", BAD_NOISE), *opts("--sigma-x", BAD_NOISE),
        *opts("--seed", ["-1", "x", "1.5"]), *opts("--rate", BAD_RATE), *opts("--max-memory", BAD_MEMORY),
        ("--method", "ivp", "--t-max", "5000"), ("--sigma", "1", "--rate", "1e6", "--t-max", "100"),
        ("--sigma", "1", "--method", "ivp"), ("--sigma", "1", "--t-max", "1e4", "--csv", str(root / "big.csv")),
        *_bad_outputs(root, ["--csv", "--plot"]),
    ]  # fmt: skip
    sweep = [
        *opts("--kc", ["abc", "0", "-1", "1..0.5", "1e-300..1", "1..1e300", "nan", "", "0..1", "5..", "1,,2"]),
        *opts("--points", ["0", "-1", "x"]), ("--kc", "1..10", "--points", "1000000000"),
        *opts("--bc", [*BAD_FLOAT, "-1", "0", "1e308"]), *opts("--fd", [*BAD_FLOAT, "-1", "0", "1e308"]),
        *opts("--force-bandwidth", [*BAD_FLOAT, "0", "1e308"]), *opts("--search-range", [*BAD_FLOAT, "0", "1e308"]),
        *opts("--contact", ["x"]), *opts("--bounce", ["x"]), *opts("--integrator", ["x"]),
        *opts("--rate", BAD_RATE), *opts("--jobs", BAD_JOBS), *opts("--max-memory", BAD_MEMORY),
        ("--integrator", "sampled", "--contact", "unilateral"),
        *_bad_outputs(root, ["--csv", "--markdown", "--plot"]),
    ]  # fmt: skip
    noise = [
        *opts("--sigma", ["-1", "x", "nan", "", ",", "1,inf"]), *opts("--runs", ["0", "-1", "x", "100000000"]),
        *opts("--law", ["x", "", "hybrid,x", ","]), *opts("--sigma-x", BAD_NOISE), *opts("--seed", ["-1", "x"]),
        *opts("--t-max", BAD_TIME), *opts("--rate", BAD_RATE), *opts("--x0", BAD_X0), *opts("--q0", ["2", "x"]),
        *opts("--jobs", BAD_JOBS), *opts("--max-memory", BAD_MEMORY), ("--t-max", "10000", "--rate", "10000"),
        *_bad_outputs(root, ["--csv", "--plot"]),
    ]  # fmt: skip
    verify = [
        *opts("--impacts", ["1", "0", "x", "100000000"]), *opts("--starts", ["1", "0", "x", "100000000"]),
        *opts("--t-max", BAD_TIME), *opts("--max-memory", BAD_MEMORY),
    ]  # fmt: skip
    basin = [
        *opts("--x1", BAD_RANGE), *opts("--x2", BAD_RANGE), *opts("--grid", ["1", "0", "x", "100000"]),
        *opts("--law", ["bang-bang", "x"]), *opts("--q0", ["2", "x"]), *opts("--t-max", BAD_TIME),
        *opts("--jobs", BAD_JOBS), *opts("--max-memory", BAD_MEMORY),
        *_bad_outputs(root, ["--csv", "--plot"]),
    ]  # fmt: skip
    design = [*_bad_outputs(root, ["-o"])]
    tune = [
        *opts("--budget", ["3", "x", "1000000"]), *opts("--settling-time", ["-1", "nan", "x"]),
        *opts("--damping-min", ["0", "x"]), *opts("--objective", ["speed", ""]),
        *opts("--seed", ["-1", "x"]), *_bad_outputs(root, ["-o", "--plot"]),
    ]  # fmt: skip
    configs = [
        ("",), (str(root / "a_directory"),), (str(root / "missing.yaml"),), ("/dev/zero",),
        (str(root / "bomb.yaml"),), ("--no-such-option",), ("a.yaml", "b.yaml"),
    ]  # fmt: skip
    table = {
        "simulate": simulate, "sweep": sweep, "noise": noise, "verify": verify, "basin": basin,
        "design": design, "tune": tune,
    }  # fmt: skip
    for name in ALL_COMMANDS:
        table[name] = table[name] + configs
    return table


def test_hypothesis_bad_arguments_exit_2_for_every_command(scratch: Path) -> None:
    (scratch / "bomb.yaml").write_text(alias_bomb())
    table = bad_arguments(scratch)
    before = peak_rss_mib()

    @settings(
        max_examples=200,
        deadline=timedelta(seconds=5),
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(
        case=st.sampled_from(ALL_COMMANDS).flatmap(
            lambda c: st.tuples(
                st.just(c), st.lists(st.sampled_from(table[c]), min_size=1, max_size=3)
            )
        )
    )
    def check(case) -> None:
        command, groups = case
        args = [command] + [token for group in groups for token in group]
        assert_exit_2(run(*args))

    check()
    assert peak_rss_mib() - before < 400


@pytest.mark.parametrize("command", ALL_COMMANDS)
def test_every_bad_argument_group_of_every_command_exits_2(command: str, scratch: Path) -> None:
    """Each group of the fuzz table once, so none is missed by the draw."""
    (scratch / "bomb.yaml").write_text(alias_bomb())
    for group in bad_arguments(scratch)[command]:
        started = time.monotonic()
        assert_exit_2(run(command, *group))
        assert time.monotonic() - started < 5, group


_LIMITED = textwrap.dedent(
    """
    import json, resource, sys, time
    from typer.testing import CliRunner
    from hybridforce.cli.app import app
    cases = json.loads(sys.argv[1])
    out = []
    for args in cases:
        started = time.monotonic()
        r = CliRunner().invoke(app, args)
        text = (r.stdout or "") + (getattr(r, "stderr", "") or "")
        out.append([args, r.exit_code, time.monotonic() - started, "Traceback" in text])
    print(json.dumps(out))
    """
)


@pytest.mark.skipif(not hasattr(resource, "RLIMIT_AS"), reason="needs RLIMIT_AS")
def test_nasty_inputs_under_a_1_gib_address_space_limit(tmp_path: Path) -> None:
    """`ulimit -v 1048576`: the alias bombs, /dev/zero and huge requests stay small and quick."""
    (tmp_path / "bomb.yaml").write_text(alias_bomb())
    (tmp_path / "merge.yaml").write_text(merge_bomb())
    (tmp_path / "big.yaml").write_text("a: [" + "1," * 600_000 + "1]\n")
    (tmp_path / "many.yaml").write_text("a: [" + "1," * 400_000 + "1]\n")
    (tmp_path / "deep.yaml").write_text("a: " + "[" * 20_000 + "]" * 20_000 + "\n")
    files = [
        str(tmp_path / n) for n in ("bomb.yaml", "merge.yaml", "big.yaml", "many.yaml", "deep.yaml")
    ]
    cases = [["design", f] for f in [*files, "/dev/zero"]] + [["sweep", f] for f in files]
    cases += [[c, files[0]] for c in CONFIG_COMMANDS[1:]]  # the same loader behind every command
    cases += [
        ["noise", "--runs", "100000000"], ["verify", "--impacts", "100000000"], ["basin", "--grid", "100000"],
        ["simulate", "--method", "ivp", "--t-max", "1e9"], ["sweep", "--kc", "1e-300..1"],
        ["simulate", "--sigma", "1", "--rate", "1e9"], ["noise", "--t-max", "1e9"],
    ]  # fmt: skip
    limit = 1 << 30

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    proc = subprocess.run(
        [sys.executable, "-c", _LIMITED, json.dumps(cases)],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=120,
        preexec_fn=cap,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    for args, code, seconds, traceback in json.loads(proc.stdout):
        assert code == 2 and not traceback, (args, code)
        assert seconds < 10, (args, seconds)


# --------------------------------------------------------------------------
# Part 2 regressions: YAML bounds
# --------------------------------------------------------------------------


@pytest.mark.parametrize("command", ALL_COMMANDS)
def test_alias_bomb_is_refused_before_it_expands(command: str, tmp_path: Path) -> None:
    path = tmp_path / "bomb.yaml"
    path.write_text(alias_bomb())
    assert len(path.read_bytes()) < 600
    started = time.monotonic()
    line = one_line_error(run(command, path), "at most 10000 YAML values", "aliases are expanded")
    assert time.monotonic() - started < 3
    assert line.startswith(f"hforce: error: {path}:")


def test_merge_key_bomb_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "merge.yaml"
    path.write_text(merge_bomb())
    one_line_error(run("design", path), "at most 10000 YAML values")


def test_recursive_alias_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "loop.yaml"
    path.write_text("environment: &e\n  k_c: [*e]\n  b_c: 0.3\nsetpoint:\n  f_c_d: 5\n")
    one_line_error(run("design", path), f"{path}:2:", "without recursive aliases")


@pytest.mark.parametrize(
    "byte, code", [(b"\x00", "#x0000"), (b"\x07", "#x0007")], ids=["NUL", "BEL"]
)
def test_unprintable_character_names_file_line_and_character(
    byte: bytes, code: str, tmp_path: Path
) -> None:
    path = tmp_path / "ctrl.yaml"
    path.write_bytes(b"environment:\n  k_c: 10" + byte + b"\n  b_c: 0.3\nsetpoint:\n  f_c_d: 5\n")
    line = one_line_error(run("design", path), f"{path}:2:", code, "column 10")
    assert "unprintable" in line


@pytest.mark.parametrize(
    "value",
    ["2001-13-01", "!!int abc", "!!float x", "9" * 5000],
    ids=["date", "int", "float", "digits"],
)
def test_scalar_yaml_cannot_build_is_exit_2_with_its_line(value: str, tmp_path: Path) -> None:
    path = tmp_path / "scalar.yaml"
    path.write_text(f"environment:\n  k_c: {value}\n  b_c: 0.3\nsetpoint:\n  f_c_d: 5\n")
    one_line_error(run("design", path), f"{path}:2:", "cannot be read")


def test_oversized_file_and_dev_zero_are_refused_at_once(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    big.write_text("# padding\n" * 120_000)
    for path in (big, Path("/dev/zero")):
        if not path.exists():
            continue
        started = time.monotonic()
        one_line_error(run("design", path), "at most 1 MiB")
        assert time.monotonic() - started < 3


@posix_only
def test_fifo_without_a_writer_reads_as_empty_instead_of_waiting(tmp_path: Path) -> None:
    fifo = tmp_path / "config.fifo"
    os.mkfifo(fifo)
    one_line_error(run("design", fifo), "an empty file")


@pytest.mark.parametrize(
    "key, value",
    [
        ("environment.k_c", "1.0e+200"),
        ("environment.b_c", "5.0e-324"),
        ("setpoint.f_c_d", "1.0e+308"),
        ("controller.k_p", "1.0e+308"),
        ("controller.x1_d", "1.0e+308"),
    ],
)
def test_config_values_outside_their_range_are_exit_2(key: str, value: str, tmp_path: Path) -> None:
    section, name = key.split(".")
    cfg = json.loads(json.dumps(WORKED))
    cfg.setdefault(section, {})[name] = float(value)
    path = tmp_path / "extreme.yaml"
    path.write_text(yaml.safe_dump(cfg))
    for command in ("design", "simulate"):
        assert_exit_2(run(command, path), key)


@pytest.mark.parametrize(
    "error", [OverflowError, ZeroDivisionError, FloatingPointError, ValueError]
)
def test_last_resort_handler_turns_a_numeric_error_into_one_line_exit_2(
    error: type, monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib

    design_module = importlib.import_module(
        "hybridforce.synthesis.design"
    )  # not the function of __init__

    def explode(*args, **kwargs):
        raise error("math range error")

    monkeypatch.setattr(design_module, "design", explode)
    monkeypatch.delenv("HFORCE_TRACEBACK", raising=False)
    line = one_line_error(run("design"), "numerically out of range", error.__name__)
    assert "supported ranges" in line
    monkeypatch.setenv("HFORCE_TRACEBACK", "1")
    result = run("design")
    assert isinstance(result.exception, error)


# --------------------------------------------------------------------------
# Part 2 regressions: option ranges and resource limits
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["simulate", "--x0", "1e308,0"], "--x0"),
        (["simulate", "--t-max", "1e308"], "--t-max"),
        (["simulate", "--sigma", "1", "--seed", "-1"], "--seed"),
        (["noise", "--seed", "-1"], "--seed"),
        (["simulate", "--sigma", "1", "--rate", "1e9"], "--rate"),
        (["noise", "--t-max", "1e9"], "--t-max"),
        (["sweep", "--fd", "1e308"], "--fd"),
        (["sweep", "--search-range", "1e308"], "--search-range"),
        (["sweep", "--kc", "1..1e300"], "--kc"),
        (["basin", "--x1", "-1e308..1e308"], "--x1"),
        (["simulate", "--j-max", "1000000"], "--j-max"),
        (["basin", "--jobs", "100000"], "--jobs"),
    ],
    ids=lambda v: v if isinstance(v, str) else " ".join(v),
)
def test_option_outside_its_supported_range_is_exit_2(args: list[str], fragment: str) -> None:
    started = time.monotonic()
    lines = assert_exit_2(run(*args), fragment)
    assert time.monotonic() - started < 3
    assert any("expected" in line for line in lines)


@pytest.mark.parametrize(
    "args, what, size",
    [
        (["noise", "--runs", "100000000"], "--runs 100000000", "GiB"),
        (["verify", "--impacts", "100000000"], "--impacts 100000000", "GiB"),
        (["basin", "--grid", "100000"], "--grid 100000", "TiB"),
        (["sweep", "--kc", "1..10", "--points", "1000000000"], "--points 1000000000", "TiB"),
        (
            ["simulate", "--sigma", "1", "--t-max", "10000", "--csv", "{tmp}/s.csv"],
            "--t-max 10000 at --rate 1000",
            "GiB",
        ),
    ],
    ids=["noise", "verify", "basin", "sweep", "simulate"],
)
def test_request_too_large_is_refused_up_front_with_the_memory_it_needs(
    args: list[str], what: str, size: str, tmp_path: Path
) -> None:
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    started = time.monotonic()
    one_line_error(run(*args), what, "needs about", size, "the limit is 2 GiB", "--max-memory")
    assert time.monotonic() - started < 3
    assert list(tmp_path.iterdir()) == []


def test_max_memory_sets_the_limit() -> None:
    one_line_error(run("basin", "--grid", "200", "--max-memory", "1M"), "the limit is 1 MiB")
    ok = run("basin", "--grid", "10", "--max-memory", "1M", "--json")
    assert ok.exit_code == 0, ok.stderr


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["simulate", "--method", "ivp", "--t-max", "1e9"], "--t-max"),
        (["simulate", "--method", "ivp", "--t-max", "5000"], "--method ivp"),
        (["sweep", "--kc", "1e-300..1"], "stiffnesses in"),
        (["noise", "--t-max", "10000", "--rate", "10000"], "samples per run"),
        (["sweep", "--integrator", "sampled", "--rate", "1e6", "--kc", "10"], "per frontier run"),
    ],
    ids=["ivp-1e9", "ivp-5000", "kc-tiny", "noise-samples", "sweep-samples"],
)
def test_work_that_would_run_for_hours_is_refused(args: list[str], fragment: str) -> None:
    started = time.monotonic()
    assert_exit_2(run(*args), fragment)
    assert time.monotonic() - started < 3


# --------------------------------------------------------------------------
# Part 3 regressions: output files
# --------------------------------------------------------------------------


def _mknod_null(path: Path) -> None:
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except (PermissionError, OSError, AttributeError) as exc:
        pytest.skip(f"cannot create a device here: {exc}")


@posix_only
def test_a_device_named_as_output_stays_a_device(tmp_path: Path) -> None:
    """`mknod d c 1 3; hforce simulate --csv d` used to replace d with a regular file."""
    device = tmp_path / "d"
    _mknod_null(device)
    result = run("simulate", "--csv", device, "--json")
    assert result.exit_code == 0, result.stderr
    assert stat.S_ISCHR(device.stat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


@posix_only
def test_dev_stdout_on_a_device_is_written_in_place(tmp_path: Path) -> None:
    """`hforce simulate --csv /dev/stdout --json >/dev/null` used to replace /dev/null.

    The same, with stdout on a null device made in tmp_path, so that a
    regression could only ever replace that one.
    """
    device = tmp_path / "null"
    _mknod_null(device)
    with open(device, "wb") as out:
        proc = subprocess.run(
            [sys.executable, "-m", "hybridforce", "simulate", "--csv", "/dev/stdout", "--json"],
            stdout=out,
            stderr=subprocess.PIPE,
            text=True,
            env=ENV,
            timeout=60,
        )
    assert proc.returncode == 0, proc.stderr
    assert stat.S_ISCHR(device.stat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["null"]


@posix_only
def test_dev_stdout_on_a_pipe_is_refused_since_the_report_goes_there() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "hybridforce", "simulate", "--csv", "/dev/stdout", "--json"],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=60,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    assert "found stdout" in proc.stderr and "Traceback" not in proc.stderr


@posix_only
def test_a_fifo_named_as_output_is_written_in_place(tmp_path: Path) -> None:
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    try:
        result = run("design", "-o", fifo, "--json")
        assert result.exit_code == 0, result.stderr
        os.set_blocking(reader, False)
        data = os.read(reader, 1 << 16)
    finally:
        os.close(reader)
    assert data.startswith(b"# hforce design")
    assert stat.S_ISFIFO(fifo.stat().st_mode)


@pytest.mark.parametrize(
    "args",
    [
        ["sweep", "--kc", "10", "--csv", "{t}/t", "--markdown", "{t}/t"],
        ["simulate", "--csv", "{t}/x.png", "--plot", "{t}/x.png"],
        ["basin", "--csv", "{t}/b.png", "--plot", "{t}/./b.png"],
        ["noise", "--csv", "{t}/link.png", "--plot", "{t}/real.png"],
    ],
    ids=["sweep", "simulate", "basin-spelling", "noise-symlink"],
)
def test_the_same_output_file_twice_is_exit_2_before_any_work(
    args: list[str], tmp_path: Path
) -> None:
    (tmp_path / "real.png").write_bytes(b"old")
    (tmp_path / "link.png").symlink_to(tmp_path / "real.png")
    args = [a.replace("{t}", str(tmp_path)) for a in args]
    started = time.monotonic()
    one_line_error(run(*args), "expected a file no other option writes")
    assert time.monotonic() - started < 3
    assert (tmp_path / "real.png").read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.png", "real.png"]


_KILLED_CLI = textwrap.dedent(
    """
    import sys, time
    from hybridforce import io
    def slow_fsync(fd):
        print("writing", flush=True)
        time.sleep(60)
    io.os.fsync = slow_fsync
    from hybridforce.cli.app import main
    sys.argv = ["hforce", "basin", "--grid", "4", "--t-max", "1", "--csv", sys.argv[1]]
    main()
    """
)


@posix_only
def test_sigterm_during_a_cli_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    target = tmp_path / "grid.csv"
    proc = subprocess.Popen(
        [sys.executable, "-c", _KILLED_CLI, str(target)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    assert proc.stdout is not None
    assert proc.stdout.readline() == "writing\n"
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == -signal.SIGTERM
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "args, module, name",
    [
        (["noise", "--plot", "{t}/x.txt"], "hybridforce.studies.noise", "noise_study"),
        (["basin", "--csv", "{t}/no/such/b.csv"], "hybridforce.studies.basin", "basin"),
        (["sweep", "--markdown", "{t}"], "hybridforce.studies.sweep", "sweep"),
        (["simulate", "--plot", "{t}/fig.pdf"], "hybridforce.simulation.driver", "simulate"),
        (["design", "-o", "{t}/no/such/d.yaml"], "hybridforce.synthesis.design", "design"),
    ],
    ids=["noise", "basin", "sweep", "simulate", "design"],
)
def test_output_paths_are_checked_before_any_work(
    args: list[str], module: str, name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib

    def never(*a, **k):
        raise AssertionError("the work started before the output paths were checked")

    monkeypatch.setattr(importlib.import_module(module), name, never)
    args = [a.replace("{t}", str(tmp_path)) for a in args]
    one_line_error(run(*args), args[1])


# --------------------------------------------------------------------------
# Part 4 regressions: smaller defects
# --------------------------------------------------------------------------


def test_j_max_is_the_switch_limit_of_the_noisy_loop() -> None:
    result = run("simulate", "--sigma", "1", "--law", "threshold", "--j-max", "1", "--json")
    assert result.exit_code == 1, result.stderr
    doc = json.loads(result.stdout)
    assert doc["j_max"] == 1 and doc["jumps"] == 1
    assert doc["termination"] == "j_max"
    assert doc["arc"]["t"][-1] < 10.0


def test_noisy_loop_reports_divergence_as_non_finite() -> None:
    result = run("simulate", "--sigma", "1e308", "--json")
    assert result.exit_code == 1, result.stderr
    doc = json.loads(result.stdout)
    assert doc["termination"] == "non_finite"
    assert "non-finite" in doc["message"]
    noise = run(
        "noise", "--sigma", "1e308", "--law", "hybrid", "--runs", "3", "--t-max", "1", "--json"
    )
    assert noise.exit_code == 1, noise.stderr
    assert json.loads(noise.stdout)["results"][0]["diverged_rate"] == 1.0


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--bc", "-1"], "--bc"),
        (["--fd", "0"], "--fd"),
        (["--force-bandwidth", "0"], "--force-bandwidth"),
        (["--search-range", "0"], "--search-range"),
    ],
)
def test_sweep_messages_name_the_option_as_typed(args: list[str], flag: str) -> None:
    line = one_line_error(run("sweep", *args), f"hforce: error: {flag}: expected a number in [")
    assert "--b-c" not in line and "--f-c-d" not in line


@pytest.mark.parametrize("command", ALL_COMMANDS)
def test_an_empty_config_name_is_named_as_such_not_as_a_directory(command: str) -> None:
    lines = assert_exit_2(run(command, ""), "empty string")
    assert not any("directory" in line for line in lines)
    if command != "verify":  # verify writes no file
        flag = "-o" if command in ("design", "tune") else "--csv"
        lines = assert_exit_2(run(command, flag, ""), "empty")
        assert not any("directory" in line for line in lines)


def test_basin_law_both_top_level_describes_the_whole_run() -> None:
    result = run("basin", "--grid", "6", "--law", "both", "--json")
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    by = doc["by_law"]
    assert doc["law"] == "both" and set(by) == {"hybrid", "disc"}
    for key in ("no_bounce_fraction", "success_fraction", "certified_fraction"):
        assert doc[key] == pytest.approx((by["hybrid"][key] + by["disc"][key]) / 2)
    for key in ("certified_bounced", "certified_not_converged"):
        assert doc[key] == by["hybrid"][key] + by["disc"][key]
    assert "hybrid: " in doc["certified_set"] and "disc: " in doc["certified_set"]
    single = json.loads(run("basin", "--grid", "6", "--json").stdout)
    assert single["law"] == "hybrid"
    assert single["no_bounce_fraction"] == single["by_law"]["hybrid"]["no_bounce_fraction"]


def _usage_line(command: str) -> str:
    """The row of ``command`` in docs/commands.md's table of every command and option."""
    text = (DOCS / "commands.md").read_text(encoding="utf-8")
    [line] = [ln for ln in text.splitlines() if ln.startswith(f"| `hforce {command} ")]
    return line


@pytest.mark.parametrize("command", ALL_COMMANDS)
def test_commands_page_usage_line_names_every_option(command: str) -> None:
    import typer.main

    group = typer.main.get_command(app)
    cmd = group.commands[command]  # type: ignore[attr-defined]
    usage = _usage_line(command)
    for param in cmd.params:
        names = [o for o in param.opts if o.startswith("-")]
        if not names or "--help" in names:
            continue
        assert any(re.search(rf"{re.escape(n)}(?![\w-])", usage) for n in names), (command, names)


def _json_section(command: str) -> set[str]:
    """Every identifier inside backticks in docs/json.md's section on ``command``."""
    text = (DOCS / "json.md").read_text(encoding="utf-8")
    [section] = [
        part for part in text.split("\n## ")[1:] if part.startswith(f"`hforce {command} --json`")
    ]
    return {w for span in re.findall(r"`([^`]*)`", section) for w in re.findall(r"\w+", span)}


@pytest.mark.parametrize(
    "command, args, nested",
    [
        ("design", [], []),
        ("simulate", ["--t-max", "2"], []),
        ("simulate", ["--t-max", "2", "--sigma", "0.5"], []),
        ("sweep", ["--kc", "10"], ["rows"]),
        ("noise", ["--runs", "2", "--t-max", "1", "--sigma", "1", "--law", "hybrid"], ["results"]),
        ("verify", ["--impacts", "2", "--starts", "2", "--t-max", "2"], []),
        ("basin", ["--grid", "3", "--t-max", "1", "--law", "both"], ["by_law"]),
        ("tune", ["--budget", "10"], []),
    ],
    ids=["design", "simulate", "sampled", "sweep", "noise", "verify", "basin", "tune"],
)
def test_json_page_documents_every_json_key(
    command: str, args: list[str], nested: list[str]
) -> None:
    result = run(command, *args, "--json")
    assert result.exit_code in (0, 1), result.stderr
    doc = json.loads(result.stdout)
    documented = _json_section(command)
    missing = [k for k in doc if k not in documented]
    for key in nested:
        inner = doc[key]
        item = inner[0] if isinstance(inner, list) else next(iter(inner.values()))
        missing += [f"{key}.{k}" for k in item if k not in documented]
    assert not missing, f"docs/json.md's section on {command} lacks {missing}"


def test_reliability_page_states_the_promises() -> None:
    part = (DOCS / "reliability.md").read_text(encoding="utf-8")
    part = part.split("## What the tool promises", 1)[1].split("\n## ", 1)[0]
    for phrase in (
        "--max-memory",
        "SIGTERM",
        "SIGKILL",
        ".NAME.XXXXXXXX.tmp",
        "1 MiB",
        "10,000",
        "exit 2",
    ):
        assert phrase in part, phrase
