"""Tests of hybridforce.synthesis.design: the promises of Section V, not stored digits.

The method is the corrected one of ``docs/method.md`` (cited as
"method.md §n"). Where a test compares with the paper, the golden number names its
source (Section VII's worked example, or a row of Table I). Everything else is
checked against independent computations written here: P_f and Q_f are built
from their definitions, r_max and x2* come from a numerical minimisation of
V_F on the line x1 = 0, and gamma1_max from minimising f_c over the ellipse.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize, minimize_scalar

from hybridforce import paper
from hybridforce.config.load import config_from_mapping
from hybridforce.synthesis.design import Design, design

# The worked example of Section VII: k_c 10 N/mm, b_c 0.3 N s/mm, f_c_d 5 N.
WORKED = {"k_c": 10.0, "b_c": 0.3, "f_c_d": 5.0}
# The printed P_f of Section VII: a = 2, b = 0.01, c = 0.06.
PRINTED_P_F = [[2.0, 0.06], [0.06, 0.01]]


def make(k_c: float = 10.0, b_c: float = 0.3, f_c_d: float = 5.0, **controller) -> Design:
    """The design for one environment, with any controller keys fixed."""
    mapping = {"environment": {"k_c": k_c, "b_c": b_c}, "setpoint": {"f_c_d": f_c_d}}
    if controller:
        mapping["controller"] = controller
    return design(config_from_mapping(mapping, "<test>"))


def check(d: Design, fragment: str):
    """The one check whose name contains ``fragment``."""
    found = [c for c in d.checks if fragment in c.name]
    assert len(found) == 1, f"{fragment!r} names {[c.name for c in found]}"
    return found[0]


def failed(d: Design) -> list[str]:
    return [c.name for c in d.checks if not c.passed]


# --------------------------------------------------------------------------
# Independent constructions (from the definitions, not from design.py)
# --------------------------------------------------------------------------


def own_P(rho: float, k_c: float, b_c: float) -> np.ndarray:
    """P_f with eigenvalue rho along (1/k_c, -1/b_c) (eq. (9)) and 1 across it (eq. (10))."""
    v = np.array([1.0 / k_c, -1.0 / b_c])
    v /= np.linalg.norm(v)
    u = np.array([-v[1], v[0]])
    return np.outer(u, u) + rho * np.outer(v, v)


def own_Q(P: np.ndarray, k_c: float, b_c: float, k_f: float) -> np.ndarray:
    """Q_f = -(A_F^T P_f + P_f A_F) for the force loop in contact (method.md §2)."""
    A = np.array([[0.0, 1.0], [-k_f * k_c, -k_f * b_c]])
    return -(A.T @ P + P @ A)


def lam_min(M: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(M)[0])


def is_pd(M: np.ndarray) -> bool:
    return lam_min(M) > 0.0


def own_decay(rho: float, k_c: float, b_c: float, k_f: float) -> float:
    """lambda_min(Q_f) / lambda_max(P_f) for P_f(rho)."""
    P = own_P(rho, k_c, b_c)
    return lam_min(own_Q(P, k_c, b_c, k_f)) / float(np.linalg.eigvalsh(P)[-1])


def V_F(P: np.ndarray, x1_F: float, x1: float, x2: float) -> float:
    """V_F(x) = z^T P_f z, z = x - (x1_F, 0), as a sum of squares in P_f's eigenbasis (no cancellation)."""
    lam, U = np.linalg.eigh(P)
    return float(lam @ (U.T @ np.array([x1 - x1_F, x2])) ** 2)


def numerical_r_max_x2_star(P: np.ndarray, x1_F: float) -> tuple[float, float, float]:
    """(min, argmin, resolution) over x2 of V_F(0, x2), by scipy's minimize_scalar.

    ``resolution`` is the relative accuracy to which any minimiser comparing
    values of V_F can locate the argmin: V_F(0, x2* + d) - r_max = b d^2 must
    exceed the rounding of V_F, ~ eps r_max. For stiff, lightly damped
    environments it exceeds 1e-6 (k_c 1000, b_c 0.01: ~1e-5).
    """
    res = minimize_scalar(lambda x2: V_F(P, x1_F, 0.0, x2), options={"xtol": 1e-14})
    x2 = float(res.x)
    resolution = math.sqrt(np.finfo(float).eps * float(res.fun) / float(P[1, 1])) / abs(x2)
    return float(res.fun), x2, resolution


def assert_level_set_bounds(d: Design) -> None:
    """r_max, x2* and gamma1_max of ``d`` against the numerical optimisations."""
    r_max, x2_star, resolution = numerical_r_max_x2_star(d.P_f, d.x1_F)
    assert d.r_max == pytest.approx(r_max, rel=1e-6)
    assert d.x2_star == pytest.approx(x2_star, rel=max(1e-6, 3.0 * resolution))
    # conditioning-free: the design's x2* attains the numerical minimum
    assert V_F(d.P_f, d.x1_F, 0.0, d.x2_star) == pytest.approx(r_max, rel=1e-12)
    by_angle, by_slsqp = numerical_gamma1_max(d.P_f, d.x1_F, d.k_c, d.b_c, r_max)
    assert d.gamma1_max == pytest.approx(by_angle, rel=1e-6)
    # gamma1_max = f_c_d - (a positive term) can be tiny beside f_c_d (k_c 213, b_c 0.026: 1e-4 N
    # against 37 N), and SLSQP's stopping rule is on the scale of f_c: compare on that scale too
    assert d.gamma1_max == pytest.approx(by_slsqp, rel=1e-6, abs=1e-6 * d.f_c_d)


def numerical_gamma1_max(
    P: np.ndarray, x1_F: float, k_c: float, b_c: float, r: float
) -> tuple[float, float]:
    """min f_c = k_c x1 + b_c x2 over {V_F <= r}, two ways: by the ellipse's angle, and by SLSQP.

    Both work in P_f's eigenbasis scaled to the unit circle, x = (x1_F, 0) + U diag(sqrt(r/lam)) y,
    so that the ellipse's elongation (up to 1/rho ~ 400) does not stall SLSQP.
    """
    lam, U = np.linalg.eigh(P)
    M = U @ np.diag(np.sqrt(r / lam))
    centre = np.array([x1_F, 0.0])

    def f_c(y: np.ndarray) -> float:
        x = centre + M @ y
        return float(k_c * x[0] + b_c * x[1])

    angle = lambda t: np.array([math.cos(t), math.sin(t)])  # noqa: E731
    ts = np.linspace(0.0, 2.0 * math.pi, 3601)
    i = int(np.argmin([f_c(angle(t)) for t in ts]))
    lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
    by_angle = minimize_scalar(
        lambda t: f_c(angle(t)), bounds=(lo, hi), method="bounded", options={"xatol": 1e-13}
    )

    # SLSQP on the scaled variable, with V_F(x) = r written as |y|^2 = 1, and the
    # objective shifted and scaled so that its minimum is about -1
    f0, scale = f_c(np.zeros(2)), f_c(np.zeros(2)) - by_angle.fun
    slsqp = minimize(
        lambda y: (f_c(y) - f0) / scale,
        0.9 * angle(ts[i] + 0.2),  # start off the optimum, inside the ellipse
        method="SLSQP",
        constraints=[{"type": "eq", "fun": lambda y: float(y @ y) - 1.0}],
        options={"ftol": 1e-10, "maxiter": 200},
    )
    # status 8 ("positive directional derivative in line search"): no further progress is
    # possible at this precision; accept it when the point is on the ellipse
    assert slsqp.status in (0, 8), slsqp.message
    assert abs(float(slsqp.x @ slsqp.x) - 1.0) < 1e-9
    return float(by_angle.fun), float(f0 + scale * slsqp.fun)


# --------------------------------------------------------------------------
# Invariants over the design space (hypothesis)
# --------------------------------------------------------------------------


def in_range(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Floats in [lo, hi], uniform or log-uniform, so both ends get explored."""
    log = st.floats(math.log(lo), math.log(hi)).map(lambda e: min(max(math.exp(e), lo), hi))
    return st.one_of(st.floats(lo, hi), log)


CORNERS = [(k, b, f) for k in (0.5, 1000.0) for b in (0.01, 5.0) for f in (0.1, 50.0)]


def _with_corners(test):
    for k_c, b_c, f_c_d in CORNERS:
        test = example(k_c=k_c, b_c=b_c, f_c_d=f_c_d)(test)
    return test


@settings(max_examples=80, deadline=None)
@_with_corners
@given(k_c=in_range(0.5, 1000.0), b_c=in_range(0.01, 5.0), f_c_d=in_range(0.1, 50.0))
def test_default_design_passes_every_check(k_c: float, b_c: float, f_c_d: float) -> None:
    d = make(k_c, b_c, f_c_d)
    assert d.ok, f"k_c={k_c!r}, b_c={b_c!r}, f_c_d={f_c_d!r}: failed {failed(d)}"
    assert d.k_f == pytest.approx(
        400.0 / k_c, rel=1e-12
    )  # k_f = omega^2 / k_c, omega = 20 rad/s (method.md §4)
    assert is_pd(d.P_f)
    assert is_pd(d.Q_f)
    # and by the independent construction of Q_f from the design's P_f
    assert is_pd(own_Q(d.P_f, k_c, b_c, d.k_f))
    assert d.gamma1 < d.gamma2
    lo, hi = d.rho_interval
    assert lo < d.rho < hi


@settings(max_examples=30, deadline=None)
@_with_corners
@given(k_c=in_range(0.5, 1000.0), b_c=in_range(0.01, 5.0), f_c_d=in_range(0.1, 50.0))
def test_level_set_bounds_agree_with_numerical_minimisation(
    k_c: float, b_c: float, f_c_d: float
) -> None:
    assert_level_set_bounds(make(k_c, b_c, f_c_d))


@settings(max_examples=30, deadline=None)
@_with_corners
@given(k_c=in_range(0.5, 1000.0), b_c=in_range(0.01, 5.0), f_c_d=in_range(0.1, 50.0))
def test_margin_zero_is_infeasible_everywhere(k_c: float, b_c: float, f_c_d: float) -> None:
    # x2*_sup is reached only at the open end of the rho interval, where Q_f is
    # singular: margin = 0 must fail whatever the rounding (it used to pass for
    # about one environment in four, on the sign of a ~1e-18 eigenvalue).
    d = make(k_c, b_c, f_c_d, margin=0.0)
    assert not d.ok
    assert not check(d, "rho in admissible interval").passed
    assert d.x2_star == pytest.approx(d.x2_star_sup, rel=1e-9)


# --------------------------------------------------------------------------
# r_max, x2*, gamma1_max against independent numerics
# --------------------------------------------------------------------------

NUMERIC_CASES = [
    pytest.param(dict(WORKED), id="worked-example"),
    *[
        pytest.param(
            {"k_c": r.k_c, "b_c": 0.3, "f_c_d": 5.0, "k_f": r.k_f}, id=f"table-I-kc{r.k_c:g}"
        )
        for r in paper.TABLE_I
    ],
    pytest.param({"k_c": 0.5, "b_c": 5.0, "f_c_d": 0.1}, id="soft-damped"),
    pytest.param({"k_c": 1000.0, "b_c": 0.01, "f_c_d": 50.0}, id="stiff-light"),
]


@pytest.mark.parametrize("case", NUMERIC_CASES)
def test_r_max_x2_star_gamma1_max_match_numerical_optimisation(case: dict) -> None:
    case = dict(case)
    env = {k: case.pop(k) for k in ("k_c", "b_c", "f_c_d")}
    d = make(**env, **case)
    assert d.ok, failed(d)
    assert_level_set_bounds(d)


# --------------------------------------------------------------------------
# The admissible intervals are found by root finding, and their ends are roots
# --------------------------------------------------------------------------


def test_narrow_rho_interval_has_real_roots_as_ends_and_a_grid_misses_it() -> None:
    # method.md §4: k_c = 500, k_f = 0.8 (Table I, last row), b_c = 0.3: rho in [0.002497, 0.002503]
    k_c, b_c, k_f = 500.0, 0.3, 0.8
    d = make(k_c=k_c, b_c=b_c, k_f=k_f)
    lo, hi = d.rho_interval
    assert lo == pytest.approx(0.002497, abs=5e-7)
    assert hi == pytest.approx(0.002503, abs=5e-7)
    eps = 1e-6 * (hi - lo)
    Q = lambda rho: own_Q(own_P(rho, k_c, b_c), k_c, b_c, k_f)  # noqa: E731
    assert is_pd(Q(lo + eps)) and is_pd(Q(hi - eps))
    assert not is_pd(Q(lo - eps)) and not is_pd(Q(hi + eps))
    # 1000 equally spaced points inside (0, 1): none lands in the interval
    grid = np.linspace(0.0, 1.0, 1002)[1:-1]
    assert not np.any((grid >= lo) & (grid <= hi))
    assert not any(is_pd(Q(r)) for r in grid)
    assert d.ok, failed(d)


def test_exact_k_f_interval_for_the_chosen_P_f() -> None:
    d = make(**WORKED)
    lo, hi = d.k_f_interval
    eps = 1e-6 * (hi - lo)
    Q = lambda k_f: own_Q(d.P_f, d.k_c, d.b_c, k_f)  # noqa: E731
    assert is_pd(Q(lo + eps)) and is_pd(Q(hi - eps))
    assert not is_pd(Q(lo - eps)) and not is_pd(Q(hi + eps))
    assert lo < d.k_f < hi
    # eq. (12) is reported, lies inside, and is the parabola's vertex: the midpoint of its roots (method.md §2)
    assert lo < d.k_f_eq12 < hi
    assert d.k_f_eq12 == pytest.approx(0.5 * (lo + hi), rel=1e-9)
    # ... so, read as an upper bound "k_f < eq. (12)", it is not sufficient
    assert not is_pd(Q(0.5 * lo))


# --------------------------------------------------------------------------
# The paper's printed numbers
# --------------------------------------------------------------------------


@pytest.mark.parametrize("row", paper.TABLE_I, ids=lambda r: f"table-I-kc{r.k_c:g}")
def test_table_I_x1_d_and_x2_star_columns(row: paper.TableRow) -> None:
    # Golden numbers: Table I, row k_c (b_c 0.3, f_c_d 5), every entry printed with 4 decimals;
    # k_f from the row (40 for k_c = 10: the printed 16 is a misprint, method.md §4).
    d = make(k_c=row.k_c, b_c=0.3, f_c_d=5.0, k_f=row.k_f)
    assert d.ok, failed(d)
    for name, computed, printed in (("x1_d", d.x1_d, row.x1_d), ("x2*", d.x2_star, row.x2_star)):
        tol = max(0.005 * abs(printed), 0.5e-4)
        assert abs(computed - printed) <= tol, (
            f"Table I k_c={row.k_c:g} {name}: {computed} vs printed {printed}"
        )


@pytest.mark.parametrize(
    "attr, key",
    [
        ("gamma1_max", "gamma1_max"),  # Section VII: 0.71 N
        ("x1_d_min", "x1_d_min"),  # 0.79 mm
        ("gamma2_min", "gamma2_min"),  # 1.32 N
        ("gamma2_max", "gamma2_max"),  # 2.64 N
        ("r_max", "r_max"),  # 0.18
        ("gamma1", "gamma1"),  # picked: 0.61 N
        ("gamma2", "gamma2"),  # picked: 1.98 N
        ("x1_d", "x1_d"),  # picked: 1.58 mm
    ],
)
def test_worked_example_printed_values_to_their_digits(attr: str, key: str) -> None:
    d = make(**WORKED)
    assert round(getattr(d, attr), 2) == paper.WORKED_EXAMPLE[key]


def test_worked_example_x2_star_rounds_to_printed() -> None:
    # Section VII: "x2* = 4.4 mm/s"
    assert round(make(**WORKED).x2_star, 1) == paper.WORKED_EXAMPLE["x2_star"]


@pytest.mark.parametrize("k_f", [40.0, 16.0])
def test_printed_P_f_fails_its_own_lyapunov_check(k_f: float) -> None:
    # Section VII's a = 2, b = 0.01, c = 0.06: Q_f indefinite for k_f 40 and 16, and not eq. (9) (method.md §4)
    d = make(**WORKED, k_f=k_f, P_f=PRINTED_P_F)
    assert not d.ok
    assert not check(d, "Q_f").passed
    assert not check(d, "eq. (9)").passed
    assert not is_pd(own_Q(np.array(PRINTED_P_F), 10.0, 0.3, k_f))


def test_table_I_misprint_k_f_16_cannot_give_printed_x2_star() -> None:
    # method.md §4: with k_f = 16 for k_c = 10 the supremum of x2* is 2.2, below the printed 4.4007
    d = make(**WORKED, k_f=16.0)
    assert d.x2_star_sup == pytest.approx(2.2, abs=0.01)
    assert d.x2_star < d.x2_star_sup < 4.40


# --------------------------------------------------------------------------
# Choices of P_f: margin, rho rule
# --------------------------------------------------------------------------


def max_feasible_margin(d: Design) -> float:
    """1 - x2*(rho_hi)/x2*_sup: margins in (0, this) have an admissible rho (x2* falls with rho)."""
    P_hi = own_P(d.rho_interval[1], d.k_c, d.b_c)
    return 1.0 - (P_hi[0, 1] / P_hi[1, 1] * d.x1_F) / d.x2_star_sup


@pytest.mark.parametrize("margin", [1e-9, 0.05, 0.08])
def test_feasible_margin_places_x2_star_and_passes(margin: float) -> None:
    d = make(**WORKED, margin=margin)
    assert d.x2_star == pytest.approx((1.0 - margin) * d.x2_star_sup, rel=1e-9)
    assert d.ok, failed(d)


@pytest.mark.parametrize("margin", [0.0, 0.1, 0.5])
def test_infeasible_margin_fails_a_Q_f_or_rho_check(margin: float) -> None:
    # Worked example: admissible rho gives x2* in (0.915, 1) x2*_sup, so margin = 0 (the open end)
    # and margin >= 0.085 have no admissible P_f: "infeasible, exit 1".
    d = make(**WORKED, margin=margin)
    assert max_feasible_margin(d) == pytest.approx(0.0846, abs=1e-4)
    assert d.x2_star == pytest.approx(
        (1.0 - margin) * d.x2_star_sup, rel=1e-9
    )  # placed, not clamped
    assert not d.ok
    assert not check(d, "Q_f").passed or not check(d, "rho in admissible").passed


def test_gamma1_above_its_bound_fails_and_is_not_clamped() -> None:
    g1_max = make(**WORKED).gamma1_max
    asked = g1_max + 0.05
    d = make(**WORKED, gamma1=asked)
    assert d.gamma1 == pytest.approx(asked, rel=1e-15, abs=0.0)
    assert not check(d, "gamma1 in [gamma1_min, gamma1_max]").passed
    assert not d.ok


@pytest.mark.parametrize(
    "env",
    [
        pytest.param(dict(WORKED), id="worked-example"),
        pytest.param({"k_c": 500.0, "b_c": 0.3, "f_c_d": 5.0, "k_f": 0.8}, id="table-I-kc500"),
        pytest.param({"k_c": 1.0, "b_c": 0.3, "f_c_d": 5.0, "k_f": 430.0}, id="table-I-kc1"),
    ],
)
def test_default_rho_maximises_decay_rate(env: dict) -> None:
    # method.md §4: rho is the admissible rho maximising lambda_min(Q_f)/lambda_max(P_f)
    env = dict(env)
    d = make(**env)
    lo, hi = d.rho_interval
    best = own_decay(d.rho, d.k_c, d.b_c, d.k_f)
    assert d.decay_rate == pytest.approx(best, rel=1e-9)
    for step in (-0.01, 0.01):
        assert own_decay(d.rho + step * (hi - lo), d.k_c, d.b_c, d.k_f) < best


@pytest.mark.parametrize(
    "env",
    [
        pytest.param(dict(WORKED), id="worked-example"),
        pytest.param({"k_c": 500.0, "b_c": 0.3, "f_c_d": 5.0, "k_f": 0.8}, id="table-I-kc500"),
        pytest.param({"k_c": 0.5, "b_c": 5.0, "f_c_d": 0.1}, id="soft-damped"),
        pytest.param({"k_c": 1000.0, "b_c": 0.01, "f_c_d": 50.0}, id="stiff-light"),
    ],
)
def test_design_round_trips_through_its_config_mapping(env: dict) -> None:
    d = make(**env)
    d2 = design(config_from_mapping(d.to_config_mapping(), "<round trip>"))
    assert d2.ok, failed(d2)
    assert "P_f" in d2.given
    for key, value in d.controller_dict().items():
        assert getattr(d2, key) == pytest.approx(value, rel=1e-12), key
    np.testing.assert_allclose(d2.P_f, d.P_f, rtol=1e-12, atol=0)
    np.testing.assert_allclose(d2.Q_f, d.Q_f, rtol=1e-12, atol=1e-12 * np.abs(d.Q_f).max())
    for key in ("x2_star", "r_max", "gamma1_max", "x1_d_min", "gamma2_min", "gamma2_max"):
        assert getattr(d2, key) == pytest.approx(getattr(d, key), rel=1e-12), key
