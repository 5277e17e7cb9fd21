"""Tests of hybridforce.config: the YAML loader, its messages, and atomic writes.

Each ``tests/data/bad_*.yaml`` starts with one ``# expect: <message>`` line per
problem the loader must report, in order, written as ``str(Problem)`` without
the leading ``<file>:``.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hybridforce.config import load as config_module
from hybridforce.config import model
from hybridforce.config import schema as config_schema
from hybridforce.config.load import (
    config_from_mapping,
    config_to_mapping,
    dump_config_yaml,
    load_config,
)
from hybridforce.config.model import Config, ControllerSpec, default_config
from hybridforce.config.schema import SUPPORTED_RANGES
from hybridforce.core.laws import LAWS
from hybridforce.errors import ConfigError, Problem
from hybridforce.io import write_text_atomic

DATA = Path(__file__).parent / "data"
CONFIGS = Path(__file__).parents[1] / "configs"
BAD_FILES = sorted(DATA.glob("bad_*.yaml"))

MINIMAL = {"environment": {"k_c": 10, "b_c": 0.3}, "setpoint": {"f_c_d": 5}}


def problems_of(path: str | os.PathLike[str]) -> list[Problem]:
    """The problems load_config reports for ``path`` (it must raise)."""
    with pytest.raises(ConfigError) as info:
        load_config(path)
    return info.value.problems


def expected_messages(path: Path) -> list[str]:
    """The ``# expect:`` lines at the top of a bad file."""
    prefix = "# expect: "
    lines = path.read_text(encoding="utf-8").splitlines()
    return [line.removeprefix(prefix) for line in lines if line.startswith(prefix)]


def write(tmp_path: Path, text: str, name: str = "input.yaml") -> Path:
    """Write a YAML text to a temporary file and return its path."""
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------
# Bad files: every problem, with its exact message
# --------------------------------------------------------------------------


@pytest.mark.parametrize("path", BAD_FILES, ids=lambda p: p.stem)
def test_bad_file_reports_exactly_its_expected_messages(path: Path) -> None:
    expected = expected_messages(path)
    assert expected, f"{path.name} carries no '# expect:' line"
    problems = problems_of(str(path))
    assert [str(p).removeprefix(f"{path}:").lstrip() for p in problems] == expected
    assert all(p.source == str(path) for p in problems)
    assert all("\n" not in str(p) for p in problems)


# (file, index of the problem, key, line, expected, found, hint)
CASES = [
    (
        "bad_unknown_key",
        0,
        "controller.kf",
        9,
        "a key of controller",
        "'kf'",
        "did you mean 'k_f'?",
    ),
    (
        "bad_unknown_section",
        0,
        "enviroment",
        3,
        "a section name",
        "'enviroment'",
        "did you mean 'environment'?",
    ),
    (
        "bad_unknown_section",
        1,
        "environment",
        None,
        "a mapping with k_c and b_c",
        "nothing",
        "the section is required; is 'enviroment' a misspelling?",
    ),
    (
        "bad_syntax",
        0,
        "",
        5,
        "valid YAML",
        "could not find expected ':'",
        "while scanning a simple key on line 4",
    ),
    (
        "bad_tab",
        0,
        "",
        3,
        "valid YAML",
        "character '\\t' that cannot start any token",
        "YAML indents with spaces, never tabs",
    ),
    ("bad_empty", 0, "", None, "a mapping with 'environment' and 'setpoint'", "an empty file", ""),
    (
        "bad_not_mapping",
        0,
        "",
        2,
        "a mapping with 'environment' and 'setpoint'",
        "a list of 2 items",
        "",
    ),
    (
        "bad_scalar",
        0,
        "",
        2,
        "a mapping with 'environment' and 'setpoint'",
        "'just some text' (a string)",
        "",
    ),
    (
        "bad_missing_key",
        0,
        "environment.b_c",
        3,
        "a number in [1e-06, 10000]",
        "nothing",
        "the key is required",
    ),
    (
        "bad_missing_key",
        1,
        "setpoint.f_c_d",
        5,
        "a number in [1e-06, 1e+06]",
        "nothing",
        "the key is required",
    ),
    (
        "bad_missing_section",
        0,
        "setpoint",
        None,
        "a mapping with f_c_d",
        "nothing",
        "the section is required",
    ),
    ("bad_section_not_mapping", 0, "environment", 2, "a mapping with k_c and b_c", "5", ""),
    ("bad_string", 0, "environment.k_c", 3, "a number in [0.0001, 1e+07]", "'abc' (a string)", ""),
    (
        "bad_exponent",
        0,
        "environment.k_c",
        3,
        "a number in [0.0001, 1e+07]",
        "'1e3' (a string)",
        "YAML reads this as text; write 1000.0 for a number",
    ),
    (
        "bad_list",
        0,
        "environment.k_c",
        3,
        "a number or a range [lo, hi] of two numbers (a number in [0.0001, 1e+07])",
        "a list of 3 items",
        "",
    ),
    ("bad_bool", 0, "environment.k_c", 3, "a number in [0.0001, 1e+07]", "true (a boolean)", ""),
    ("bad_null", 0, "environment.k_c", 3, "a number in [0.0001, 1e+07]", "null", ""),
    ("bad_nan", 0, "environment.k_c", 3, "a finite number", ".nan", ""),
    ("bad_inf", 0, "controller.gamma1", 9, "a finite number", "-.inf", ""),
    ("bad_inf", 1, "controller.k_p", 10, "a finite number", ".inf", ""),
    ("bad_zero", 0, "environment.b_c", 4, "a number in [1e-06, 10000]", "0", ""),
    ("bad_negative", 0, "controller.k_d", 8, "a number in [1e-06, 1e+06]", "-2", ""),
    ("bad_range", 0, "controller.rho", 9, "a number in (0, 1)", "1", ""),
    ("bad_range", 1, "controller.gamma1_position", 10, "a number in [0, 1]", "1.5", ""),
    (
        "bad_fd_ge_fmax",
        0,
        "setpoint.f_c_max",
        7,
        "a number greater than setpoint.f_c_d = 5",
        "5",
        "",
    ),
    (
        "bad_conflict",
        0,
        "controller.force_bandwidth",
        10,
        "only one of controller.k_f, controller.force_bandwidth",
        "controller.k_f (line 9) and controller.force_bandwidth (line 10)",
        "both set the force gain k_f",
    ),
    (
        "bad_conflict",
        1,
        "controller.margin",
        13,
        "only one of controller.rho, controller.margin, controller.P_f",
        "controller.rho (line 11), controller.P_f (line 12) and controller.margin (line 13)",
        "each one chooses P_f",
    ),
    (
        "bad_pf_shape",
        0,
        "controller.P_f",
        8,
        "a symmetric 2x2 matrix [[a, c], [c, b]]",
        "a row of 3 entries (row 0)",
        "",
    ),
    (
        "bad_pf_asym",
        0,
        "controller.P_f",
        8,
        "a symmetric matrix",
        "P_f[0][1] = 0.06 but P_f[1][0] = 0.07",
        "",
    ),
    (
        "bad_duplicate_key",
        0,
        "environment.k_c",
        5,
        "each key at most once",
        "'k_c' again",
        "first given on line 3; the last one would win",
    ),
]


@pytest.mark.parametrize(("name", "index", "key", "line", "expected", "found", "hint"), CASES)
def test_problem_fields(name, index, key, line, expected, found, hint) -> None:
    path = DATA / f"{name}.yaml"
    problem = problems_of(path)[index]
    assert (problem.key, problem.line) == (key, line)
    assert (problem.expected, problem.found, problem.hint) == (expected, found, hint)
    assert problem.source == str(path)


def test_every_problem_of_a_file_is_reported_at_once() -> None:
    problems = problems_of(DATA / "bad_many.yaml")
    keys = [p.key for p in problems]
    assert keys == [
        "environment.k_c",
        "environment.b_c",
        "environment.k_C",
        "setpoint.f_c_max",
        "controller.k_p",
        "controller.k_d",
        "controller.x1_d_factor",
        "controller.P_f[0][1]",
        "controller.rho",
        "colour",
    ]
    assert all(p.line is not None for p in problems)
    assert [p.line for p in problems] == sorted(p.line for p in problems)


def test_config_error_is_a_value_error_listing_every_problem() -> None:
    with pytest.raises(ValueError) as info:
        load_config(DATA / "bad_range.yaml")
    assert str(info.value).count("\n") == 1
    assert isinstance(info.value, ConfigError)


# --------------------------------------------------------------------------
# Files that cannot be read
# --------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    [problem] = problems_of(path)
    assert problem == Problem(str(path), "", "an existing YAML file", "no such file")


def test_directory(tmp_path: Path) -> None:
    [problem] = problems_of(tmp_path)
    assert (problem.key, problem.expected, problem.found) == ("", "a YAML file", "a directory")


def test_unreadable_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write(tmp_path, "environment: {}\n")

    def refuse(source: str, cap: int) -> bytes:
        raise PermissionError(13, "Permission denied", source)

    monkeypatch.setattr(config_module, "_read_capped", refuse)
    [problem] = problems_of(path)
    assert problem.expected == "a readable YAML file"
    assert problem.found == "a file that cannot be read (Permission denied)"


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "latin1.yaml"
    path.write_bytes(b"environment:\n  k_c: 10.0  # \xb5m\n")
    [problem] = problems_of(path)
    assert (problem.key, problem.line, problem.expected) == ("", 2, "a UTF-8 text file")
    assert problem.found == "byte 0xb5, which is not UTF-8"


def test_zero_byte_file_is_empty(tmp_path: Path) -> None:
    [problem] = problems_of(write(tmp_path, ""))
    assert (problem.line, problem.found) == (None, "an empty file")


def test_utf8_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbf" + yaml.safe_dump(MINIMAL).encode())
    assert load_config(path).environment.k_c == 10.0


def test_two_documents_are_a_syntax_error(tmp_path: Path) -> None:
    [problem] = problems_of(
        write(tmp_path, yaml.safe_dump(MINIMAL) + "---\n" + yaml.safe_dump(MINIMAL))
    )
    assert (problem.expected, problem.line) == ("valid YAML", 6)
    assert problem.found == "another document"
    assert problem.hint == "expected a single document in the stream on line 1"


def test_python_tags_are_refused(tmp_path: Path) -> None:
    [problem] = problems_of(write(tmp_path, "environment: !!python/object/apply:os.getcwd []\n"))
    assert (problem.expected, problem.line) == ("valid YAML", 1)
    assert "could not determine a constructor" in problem.found


def test_a_duplicated_section_is_reported_once(tmp_path: Path) -> None:
    text = "environment: {k_c: 1, b_c: 1}\nenvironment: {k_c: 2, b_c: 1}\nsetpoint: {f_c_d: 1}\n"
    [problem] = problems_of(write(tmp_path, text))
    assert (problem.key, problem.line) == ("environment", 2)


# --------------------------------------------------------------------------
# Good input
# --------------------------------------------------------------------------


def test_minimal_file_loads_with_the_defaults(tmp_path: Path) -> None:
    path = write(tmp_path, "environment:\n  k_c: 10\n  b_c: 0.3\nsetpoint:\n  f_c_d: 5\n")
    cfg = load_config(str(path))
    assert cfg.controller == ControllerSpec()
    assert cfg.setpoint.f_c_max is None
    assert cfg.source == str(path)
    assert cfg.given == {"environment.k_c", "environment.b_c", "setpoint.f_c_d"}


def test_ints_become_floats() -> None:
    cfg = config_from_mapping(
        {**MINIMAL, "controller": {"k_p": 3, "P_f": [[2, 0], [0, 1]], "gamma1_position": 1}}
    )
    numbers = [
        cfg.environment.k_c,
        cfg.setpoint.f_c_d,
        cfg.controller.k_p,
        cfg.controller.gamma1_position,
    ]
    numbers += [x for row in cfg.controller.P_f for x in row]
    assert all(type(x) is float for x in numbers)
    assert cfg.controller.P_f == ((2.0, 0.0), (0.0, 1.0))


def test_given_lists_exactly_the_keys_set() -> None:
    cfg = config_from_mapping(
        {**MINIMAL, "setpoint": {"f_c_d": 5, "f_c_max": 8}, "controller": {"k_f": 40}}
    )
    assert cfg.given == {
        "environment.k_c",
        "environment.b_c",
        "setpoint.f_c_d",
        "setpoint.f_c_max",
        "controller.k_f",
    }
    assert cfg.source == "<mapping>"


def test_source_is_the_path_as_given(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    write(tmp_path, yaml.safe_dump(MINIMAL), "rel.yaml")
    monkeypatch.chdir(tmp_path)
    assert load_config("rel.yaml").source == "rel.yaml"
    assert load_config(Path("rel.yaml")).source == "rel.yaml"


def test_empty_controller_section_means_all_defaults() -> None:
    cfg = config_from_mapping({**MINIMAL, "controller": None})
    assert cfg.controller == ControllerSpec()


def test_boundaries_of_the_open_and_closed_intervals() -> None:
    ok = config_from_mapping(
        {**MINIMAL, "controller": {"margin": 0, "gamma1_position": 0, "gamma2_position": 1}}
    )
    assert (ok.controller.margin, ok.controller.gamma2_position) == (0.0, 1.0)
    for key, value in [("rho", 0), ("margin", 1), ("gamma1_position", -0.1)]:
        with pytest.raises(ConfigError) as info:
            config_from_mapping({**MINIMAL, "controller": {key: value}})
        assert [p.key for p in info.value.problems] == [f"controller.{key}"]


def test_nearly_symmetric_p_f_is_symmetrised() -> None:
    cfg = config_from_mapping(
        {**MINIMAL, "controller": {"P_f": [[2.0, 0.06], [0.06 + 1e-14, 0.01]]}}
    )
    (a, c_upper), (c_lower, b) = cfg.controller.P_f
    assert c_upper == c_lower
    assert c_upper == pytest.approx(0.06, rel=1e-12)


def test_p_f_may_be_a_numpy_array() -> None:
    cfg = config_from_mapping(
        {**MINIMAL, "controller": {"P_f": np.array([[2.0, 0.06], [0.06, 0.01]])}}
    )
    assert cfg.controller.P_f == ((2.0, 0.06), (0.06, 0.01))


def test_p_f_with_a_nan_entry() -> None:
    with pytest.raises(ConfigError) as info:
        config_from_mapping({**MINIMAL, "controller": {"P_f": [[2.0, float("nan")], [0.06, 0.01]]}})
    [problem] = info.value.problems
    assert (problem.key, problem.expected, problem.found) == (
        "controller.P_f[0][1]",
        "a finite number",
        ".nan",
    )


def test_mapping_that_is_not_a_mapping() -> None:
    with pytest.raises(ConfigError) as info:
        config_from_mapping([1, 2], source="<option>")
    [problem] = info.value.problems
    assert (problem.source, problem.key, problem.found) == ("<option>", "", "a list of 2 items")


def test_load_config_none_is_the_worked_example() -> None:
    cfg = load_config(None)
    assert cfg == default_config()
    assert (cfg.environment.k_c, cfg.environment.b_c, cfg.setpoint.f_c_d) == (10.0, 0.3, 5.0)
    assert cfg.controller == ControllerSpec()
    assert (cfg.source, cfg.given) == ("<defaults>", frozenset())


# the paper's environments (the robot examples, docs/robot.md, and the follow-up paper's
# hand-tuned design, docs/suggest.md, have numbers of their own)
ENV_CONFIGS = [
    p
    for p in sorted(CONFIGS.glob("*.yaml"))
    if p.stem not in ("table1", "follow_up") and not p.stem.startswith("robot_")
]
ROBOT_CONFIGS = sorted(CONFIGS.glob("robot_*.yaml"))


@pytest.mark.parametrize("path", ENV_CONFIGS, ids=lambda p: p.stem)
def test_shipped_configs_load(path: Path) -> None:
    cfg = load_config(path)
    assert cfg.environment.b_c == pytest.approx(0.3)
    assert cfg.setpoint.f_c_d == pytest.approx(5.0)
    # Table I: k_f k_c = 400 in these rows (force-loop natural frequency 20 rad/s).
    assert cfg.controller.k_f * cfg.environment.k_c == pytest.approx(400.0)


def test_paper_example_matches_the_defaults() -> None:
    """Section VII: k_f = 40 is the default force_bandwidth^2 / k_c of the worked example."""
    paper, default = load_config(CONFIGS / "paper_example.yaml"), default_config()
    assert (paper.environment, paper.setpoint) == (default.environment, default.setpoint)
    expected_k_f = default.controller.force_bandwidth**2 / default.environment.k_c
    assert paper.controller.k_f == pytest.approx(expected_k_f)
    assert (paper.controller.k_p, paper.controller.k_d) == (2.0, 0.5)  # pinned: Section VII
    assert paper.given == {
        "environment.k_c", "environment.b_c", "setpoint.f_c_d",
        "controller.k_f", "controller.k_p", "controller.k_d",
    }  # fmt: skip


def test_schema_covers_every_dataclass_field() -> None:
    schema = {s.name: [k.name for k in s.keys] for s in config_schema.SECTIONS}
    assert schema == {
        # k_c_range and b_c_range hold the ranges that k_c and b_c may be given as
        "environment": [
            f.name for f in dataclasses.fields(model.Environment) if not f.name.endswith("_range")
        ],
        "setpoint": [f.name for f in dataclasses.fields(model.Setpoint)],
        # law_params holds the switching laws' own keys, which follow the dataclass fields
        # law_params holds the switching laws' own keys; the robot's controller keys come last
        "controller": [
            f.name
            for f in dataclasses.fields(ControllerSpec)
            if f.name not in ("law_params", "rate", "delay", "delay_samples")
        ]
        + [p.name for law in LAWS.values() for p in law.params]
        + ["rate", "delay", "delay_samples"],
        "plant": [f.name for f in dataclasses.fields(model.Plant)],
        "sensor": [f.name for f in dataclasses.fields(model.Sensor)],
        "actuator": [f.name for f in dataclasses.fields(model.Actuator)],
        "practical": [f.name for f in dataclasses.fields(model.Practical)],
    }


def test_contact_names_are_the_registry_in_the_order_messages_print() -> None:
    from hybridforce.core.contact import CONTACT_MODELS

    assert config_schema.CONTACT_NAMES == tuple(CONTACT_MODELS)
    data = {**MINIMAL, "environment": {"k_c": 10, "b_c": 0.3, "model": "hunt"}}
    with pytest.raises(ConfigError) as info:
        config_from_mapping(data)
    [problem] = info.value.problems
    assert problem.expected == "one of kelvin-voigt, unilateral, hunt-crossley"


# --------------------------------------------------------------------------
# config_to_mapping, dump_config_yaml: round trips
# --------------------------------------------------------------------------


def supported(key: str) -> st.SearchStrategy[float]:
    """Floats over the whole supported range of a key (config.SUPPORTED_RANGES)."""
    lo, hi = SUPPORTED_RANGES[key]
    return st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False)


finite = supported("controller.P_f[i][j]")
unit = st.floats(min_value=0.0, max_value=1.0)


def one_of_keys(**strategies: st.SearchStrategy) -> st.SearchStrategy[dict]:
    """At most one of the given keys, with a value from its strategy."""
    return st.one_of(st.just({}), *(s.map(lambda v, k=k: {k: v}) for k, s in strategies.items()))


@st.composite
def valid_mappings(draw: st.DrawFn) -> dict:
    """Mappings that config_from_mapping accepts, with random optional keys."""
    f_c_d = draw(supported("setpoint.f_c_d"))
    setpoint = {"f_c_d": f_c_d}
    if draw(st.booleans()) and f_c_d * 1.01 <= SUPPORTED_RANGES["setpoint.f_c_max"][1]:
        hi = SUPPORTED_RANGES["setpoint.f_c_max"][1] / f_c_d
        setpoint["f_c_max"] = f_c_d * draw(st.floats(min_value=1.01, max_value=min(100.0, hi)))
    a, b, c = draw(finite), draw(finite), draw(finite)
    ctl = {k: supported(k) for k in SUPPORTED_RANGES if k.startswith("controller.")}
    ctl = {k.removeprefix("controller."): v for k, v in ctl.items()}
    controller = draw(st.fixed_dictionaries({}, optional={"k_p": ctl["k_p"], "k_d": ctl["k_d"]}))
    controller |= draw(one_of_keys(k_f=ctl["k_f"], force_bandwidth=ctl["force_bandwidth"]))
    controller |= draw(one_of_keys(x1_d=ctl["x1_d"], x1_d_factor=ctl["x1_d_factor"]))
    controller |= draw(one_of_keys(gamma1=ctl["gamma1"], gamma1_position=unit))
    controller |= draw(one_of_keys(gamma2=ctl["gamma2"], gamma2_position=unit))
    controller |= draw(
        one_of_keys(
            rho=st.floats(min_value=0.0, max_value=1.0, exclude_min=True, exclude_max=True),
            margin=st.floats(min_value=0.0, max_value=1.0, exclude_max=True),
            P_f=st.just([[a, c], [c, b]]),
        )
    )
    env = {"k_c": draw(supported("environment.k_c")), "b_c": draw(supported("environment.b_c"))}
    mapping = {"environment": env, "setpoint": setpoint}
    if controller or draw(st.booleans()):
        mapping["controller"] = controller
    return mapping


def same_values(a: Config, b: Config) -> bool:
    """Whether two configs hold the same environment, set-point and controller."""
    return (a.environment, a.setpoint, a.controller) == (b.environment, b.setpoint, b.controller)


_EDGE = {"environment": {"k_c": 1.0, "b_c": 1.0}, "setpoint": {"f_c_d": 1.0}}


@settings(max_examples=200, deadline=None)
@given(valid_mappings())
# found by hypothesis: averaging the off-diagonal underflowed a denormal (and, before the
# supported range, overflowed near the float limit: see test_matrix_entries_out_of_range)
@example({**_EDGE, "controller": {"P_f": [[0.0, 1e12], [1e12, 0.0]]}})
@example({**_EDGE, "controller": {"P_f": [[0.0, 5e-324], [5e-324, 0.0]]}})
def test_mapping_round_trip(mapping: dict) -> None:
    cfg = config_from_mapping(mapping)
    assert cfg.given == {f"{s}.{k}" for s, body in mapping.items() for k in body}
    assert same_values(config_from_mapping(config_to_mapping(cfg)), cfg)
    only_given = config_to_mapping(cfg, only_given=True)
    assert only_given == {s: body for s, body in mapping.items() if body}
    assert config_from_mapping(only_given) == dataclasses.replace(cfg)


def test_matrix_entries_out_of_range() -> None:
    """P_f entries near the float limit are refused up front (they overflowed the average)."""
    big = 8.98846567431158e307
    with pytest.raises(ConfigError) as info:
        config_from_mapping({**_EDGE, "controller": {"P_f": [[0.0, big], [big, 0.0]]}})
    assert [p.key for p in info.value.problems] == ["controller.P_f[0][1]", "controller.P_f[1][0]"]
    assert "[-1e+12, 1e+12]" in info.value.problems[0].expected


@settings(max_examples=100, deadline=None)
@given(valid_mappings())
def test_yaml_round_trip(mapping: dict) -> None:
    cfg = config_from_mapping(mapping)
    text = dump_config_yaml(config_to_mapping(cfg))
    assert text.startswith("# ")
    assert same_values(config_from_mapping(yaml.safe_load(text)), cfg)


def test_config_to_mapping_of_the_defaults() -> None:
    mapping = config_to_mapping(default_config())
    assert mapping["environment"] == {"k_c": 10.0, "b_c": 0.3}
    assert mapping["setpoint"] == {"f_c_d": 5.0}
    assert "k_f" not in mapping["controller"]
    assert mapping["controller"]["force_bandwidth"] == 20.0
    assert config_to_mapping(default_config(), only_given=True) == {
        "environment": {"k_c": 10.0, "b_c": 0.3},
        "setpoint": {"f_c_d": 5.0},
    }


def test_config_to_mapping_drops_overridden_defaults() -> None:
    cfg = config_from_mapping(
        {
            **MINIMAL,
            "controller": {
                "k_f": 40,
                "x1_d": 1.58,
                "gamma1": 0.61,
                "gamma2": 1.98,
                "P_f": [[2, 0.06], [0.06, 0.01]],
            },
        }
    )
    controller = config_to_mapping(cfg)["controller"]
    assert not {"force_bandwidth", "x1_d_factor", "gamma1_position", "gamma2_position"} & set(
        controller
    )
    assert controller["P_f"] == [[2.0, 0.06], [0.06, 0.01]]


def test_dump_accepts_numpy_values_and_tuples() -> None:
    mapping = {
        **MINIMAL,
        "controller": {"k_f": np.float64(40.0), "P_f": ((2.0, 0.06), (0.06, 0.01))},
    }
    mapping["environment"] = {"k_c": np.int64(10), "b_c": np.float32(0.5)}
    text = dump_config_yaml(mapping, header=("a design", "second line"))
    assert text.startswith("# a design\n# second line\n")
    cfg = config_from_mapping(yaml.safe_load(text))
    assert (cfg.environment.k_c, cfg.environment.b_c, cfg.controller.k_f) == (10.0, 0.5, 40.0)
    assert cfg.controller.P_f == ((2.0, 0.06), (0.06, 0.01))


def test_dumped_yaml_loads_from_a_file(tmp_path: Path) -> None:
    cfg = load_config(CONFIGS / "very_stiff.yaml")
    path = tmp_path / "out.yaml"
    write_text_atomic(path, dump_config_yaml(config_to_mapping(cfg, only_given=True)))
    text = path.read_text(encoding="utf-8")
    assert "k_c: 500.0  # N/mm" in text
    again = load_config(path)
    assert same_values(again, cfg) and again.given == cfg.given


# --------------------------------------------------------------------------
# write_text_atomic
# --------------------------------------------------------------------------


def test_write_text_atomic_creates_and_replaces(tmp_path: Path) -> None:
    path = tmp_path / "out.yaml"
    write_text_atomic(path, "first\n")
    write_text_atomic(str(path), "second\n")
    assert path.read_text(encoding="utf-8") == "second\n"
    assert os.listdir(tmp_path) == ["out.yaml"]


@pytest.mark.skipif(os.name != "posix", reason="POSIX permission bits")
def test_write_text_atomic_keeps_permissions(tmp_path: Path) -> None:
    path = tmp_path / "out.yaml"
    path.write_text("old\n")
    path.chmod(0o640)
    write_text_atomic(path, "new\n")
    assert path.stat().st_mode & 0o777 == 0o640


def test_write_text_atomic_follows_a_symlink(tmp_path: Path) -> None:
    target = tmp_path / "target.yaml"
    target.write_text("old\n")
    link = tmp_path / "link.yaml"
    try:
        link.symlink_to(target)
    except OSError:
        pytest.skip("no symlinks here")
    write_text_atomic(link, "new\n")
    assert link.is_symlink() and target.read_text() == "new\n"


def test_failure_while_encoding_leaves_the_old_file(tmp_path: Path) -> None:
    path = tmp_path / "out.yaml"
    path.write_text("old\n", encoding="utf-8")
    with pytest.raises(UnicodeEncodeError):
        write_text_atomic(path, "half written\n" + "\udc80")  # a lone surrogate cannot be encoded
    assert path.read_text(encoding="utf-8") == "old\n"
    assert os.listdir(tmp_path) == ["out.yaml"]


@pytest.mark.parametrize("step", ["fsync", "replace"])
def test_failure_before_the_rename_leaves_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, step: str
) -> None:
    path = tmp_path / "out.yaml"
    path.write_text("old\n", encoding="utf-8")

    def fail(*args: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, step, fail)
    with pytest.raises(OSError, match="No space left"):
        write_text_atomic(path, "new\n" * 1000)
    monkeypatch.undo()
    assert path.read_text(encoding="utf-8") == "old\n"
    assert os.listdir(tmp_path) == ["out.yaml"]


def test_shipped_sweep_file_loads() -> None:
    from hybridforce.config.sweep_file import load_sweep_config

    spec = load_sweep_config(CONFIGS / "table1.yaml")
    assert spec["k_c"] == [1.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0]  # Table I's rows


def test_sweep_file_problems_are_all_reported(tmp_path: Path) -> None:
    from hybridforce.config.sweep_file import load_sweep_config

    f = tmp_path / "s.yaml"
    f.write_text("sweep:\n  k_c: [1, -5]\n  b_cc: 0.3\n  contact: rubber\n")
    with pytest.raises(ConfigError) as e:
        load_sweep_config(f)
    keys = [p.key for p in e.value.problems]
    assert keys == ["sweep.k_c[1]", "sweep.b_cc", "sweep.contact"]
    assert "did you mean 'b_c'?" in str(e.value)


@pytest.mark.parametrize("path", ROBOT_CONFIGS, ids=lambda p: p.stem)
def test_shipped_robot_configs_load_and_describe_a_robot(path: Path) -> None:
    cfg = load_config(path)
    assert not cfg.robot.ideal and cfg.robot.rate is not None
