"""hybridforce.core.roots is scipy's brentq and bounded minimize_scalar, float for float.

Each property draws a smooth function and a bracket (or bounds) and runs the
port and scipy side by side: the points at which each evaluates f, and what
each returns or raises, must be identical (floats compared bit for bit).
scipy is a dependency of the package, so these tests may import it; the
design itself no longer does (tests/test_startup.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.optimize import brentq as scipy_brentq
from scipy.optimize import minimize_scalar

from hybridforce.core.roots import RTOL_MIN, BoundedMinimum, brentq, minimize_bounded

coef = st.floats(-10.0, 10.0, allow_nan=False)
ends = st.floats(-50.0, 50.0, allow_nan=False)


@st.composite
def smooth(draw):
    """A smooth function of x: a cubic plus a scaled sine, exp or tanh term."""
    c0, c1, c2, c3, amp = (draw(coef) for _ in range(5))
    w = draw(st.floats(0.01, 5.0))
    kind = draw(st.sampled_from(["sin", "exp", "tanh", "poly"]))

    def f(x: float) -> float:
        base = c0 + x * (c1 + x * (c2 + x * c3 * 1e-2))
        if kind == "sin":
            return base + amp * math.sin(w * x)
        if kind == "exp":
            return base + amp * math.exp(-w * x * x)
        if kind == "tanh":
            return base + amp * math.tanh(w * x)
        return base

    return f


def _same(x: float, y: float) -> bool:
    return float(x).hex() == float(y).hex()


def _run(solver, f, *args, **kw):
    """(evaluation points, result or (exception type, message))."""
    seen: list[float] = []

    def g(x):
        seen.append(float(x))
        return f(x)

    try:
        out = solver(g, *args, **kw)
    except (ValueError, RuntimeError) as exc:
        out = (type(exc), str(exc))
    return seen, out


TOLS = st.sampled_from(
    [
        {},  # scipy's defaults
        {"xtol": 1e-300, "rtol": RTOL_MIN, "maxiter": 200},  # the design's
        {"xtol": 1e-15, "rtol": 1e-15},  # certify.k0_boundary's
        {"xtol": 1e-6, "rtol": 1e-3, "maxiter": 5},
        {"maxiter": 0},
    ]
)


@given(f=smooth(), a=ends, b=ends, tols=TOLS)
def test_brentq_is_scipys_brentq(f, a, b, tols) -> None:
    seen, out = _run(brentq, f, a, b, **tols)
    seen_sp, out_sp = _run(scipy_brentq, f, a, b, **tols)
    assert [x.hex() for x in seen] == [x.hex() for x in seen_sp]
    if isinstance(out_sp, tuple):
        assert out == out_sp
    else:
        assert isinstance(out, float) and _same(out, out_sp)


@given(f=smooth(), a=ends, b=ends)
def test_brentq_finds_a_bracketed_root(f, a, b) -> None:
    """With a sign change, the root is within the tolerance of a sign change of f."""
    assume(f(a) * f(b) < 0)
    x = brentq(f, a, b, xtol=1e-12, maxiter=500)
    assert min(a, b) <= x <= max(a, b)
    tol = 1e-12 + 2 * RTOL_MIN * abs(x)
    assert f(x) == 0 or f(x - 2 * tol) * f(x + 2 * tol) <= 0 or abs(f(x)) < 1e-9


def test_brentq_divides_by_zero_as_c_does(monkeypatch) -> None:
    """A zero divisor inside the step gives inf or NaN (then a bisection), never an exception."""
    import hybridforce.core.roots as roots

    zero_divisors = []
    div = roots._div
    monkeypatch.setattr(roots, "_div", lambda a, b: zero_divisors.append(b == 0) or div(a, b))

    def f(x: float) -> float:  # found by hypothesis: dblk underflows to 0
        return x * -4.935003271212731e-129 - math.exp(-3.0 * x * x)

    x = brentq(f, 0.0, -10.0)
    assert any(zero_divisors)
    assert _same(x, scipy_brentq(f, 0.0, -10.0))


def test_brentq_sign_check_does_not_underflow() -> None:
    """f(a) f(b) underflows to 0 here, yet both are positive: a sign error (scipy >= 1.11)."""
    with pytest.raises(ValueError, match="different signs"):
        brentq(lambda x: 1e-200, 0.0, 1.0)
    with pytest.raises(ValueError, match="different signs"):
        scipy_brentq(lambda x: 1e-200, 0.0, 1.0)
    assert brentq(lambda x: 1e-200 if x == 0.0 else -1e-200, 0.0, 1.0) > 0.0


def test_brentq_without_a_sign_change_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="f\\(a\\) and f\\(b\\) must have different signs"):
        brentq(lambda x: x * x + 1.0, -1.0, 2.0)


def test_brentq_returns_an_end_where_f_is_zero() -> None:
    assert brentq(lambda x: x - 1.0, 1.0, 3.0) == 1.0
    assert brentq(lambda x: x - 3.0, 1.0, 3.0) == 3.0


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"xtol": 0.0}, "xtol too small"),
        ({"xtol": -1.0}, "xtol too small"),
        ({"rtol": 1e-17}, "rtol too small"),
        ({"maxiter": -1}, "maxiter should be > 0"),
    ],
)
def test_brentq_bad_tolerances_are_value_errors(kw, message) -> None:
    with pytest.raises(ValueError, match=message):
        brentq(lambda x: x, -1.0, 1.0, **kw)
    with pytest.raises(ValueError):
        scipy_brentq(lambda x: x, -1.0, 1.0, **kw)


def test_brentq_maxiter_not_an_integer_is_a_type_error() -> None:
    with pytest.raises(TypeError):
        brentq(lambda x: x, -1.0, 1.0, maxiter=2.5)


def test_brentq_nan_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="NaN"):
        brentq(lambda x: math.nan, -1.0, 1.0)


def test_brentq_out_of_iterations_is_a_runtime_error() -> None:
    with pytest.raises(RuntimeError, match="Failed to converge after 3 iterations"):
        brentq(lambda x: x**3 - 2.0, 0.0, 10.0, maxiter=3)


BOUNDED_OPTS = st.sampled_from(
    [{}, {"xatol": 1e-13}, {"xatol": 1e-10}, {"xatol": 1e-3, "maxiter": 7}, {"maxiter": 1}]
)


@given(f=smooth(), a=ends, width=st.floats(0.0, 60.0), opts=BOUNDED_OPTS)
def test_minimize_bounded_is_scipys_bounded_minimize_scalar(f, a, width, opts) -> None:
    b = a + width
    seen, res = _run(minimize_bounded, f, (a, b), **opts)
    seen_sp, res_sp = _run(minimize_scalar, f, bounds=(a, b), method="bounded", options=opts)
    assert [x.hex() for x in seen] == [x.hex() for x in seen_sp]
    assert isinstance(res, BoundedMinimum)
    assert _same(res.x, res_sp.x) and _same(res.fun, res_sp.fun)
    assert (res.nfev, res.status, res.success) == (res_sp.nfev, res_sp.status, res_sp.success)


@given(c=st.floats(-5.0, 5.0), a=st.floats(-20.0, -6.0), b=st.floats(6.0, 20.0))
def test_minimize_bounded_finds_a_parabolas_vertex(c, a, b) -> None:
    res = minimize_bounded(lambda x: (x - c) ** 2, (a, b), xatol=1e-10)
    assert res.success and abs(res.x - c) < 1e-6 and a <= res.x <= b


@pytest.mark.parametrize(
    "bounds, message",
    [
        ((1.0, 0.0), "lower bound exceeds the upper bound"),
        ((0.0, math.inf), "must be finite scalars"),
        ((math.nan, 1.0), "must be finite scalars"),
        (("0", 1.0), "must be finite scalars"),
        ((0.0, 1.0, 2.0), "two elements"),
    ],
)
def test_minimize_bounded_bad_bounds_are_value_errors(bounds, message) -> None:
    with pytest.raises(ValueError, match=message):
        minimize_bounded(lambda x: x * x, bounds)


def test_minimize_bounded_reports_running_out_and_nan() -> None:
    assert minimize_bounded(lambda x: math.cos(x), (0.0, 6.0), maxiter=3).status == 1
    res = minimize_bounded(lambda x: math.nan, (0.0, 1.0))
    assert res.status == 2 and not res.success
    ref = minimize_scalar(lambda x: np.nan, bounds=(0.0, 1.0), method="bounded")
    assert ref.status == 2
