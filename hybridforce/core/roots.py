# Ported from SciPy, statement for statement: brentq (scipy/optimize/Zeros/brentq.c, zeros.c)
# and fminbound (scipy/optimize/_optimize.py). Copyright (c) 2001-2002 Enthought, Inc.
# 2003, SciPy Developers; BSD-3-Clause, reproduced in the NOTICE file at the top of this
# repository.
"""Scalar root finding and bounded minimisation without scipy: the same floats as scipy's.

The design (:mod:`hybridforce.synthesis.design`, :mod:`hybridforce.synthesis.certify`) needs a
bracketing root finder and a bounded 1-D minimiser, and nothing else from
scipy; importing ``scipy.optimize`` alone takes several times the start-up of
``hforce design`` (issue 14). These are faithful ports, statement for
statement, of the two scipy routines the design used:

* :func:`brentq`: ``scipy.optimize.brentq`` (``scipy/optimize/Zeros/brentq.c``
  and its Python wrapper, as in scipy >= 1.11, whose sign check cannot
  underflow): the same iteration, the same ``xtol``, ``rtol`` and ``maxiter``
  checks and meaning, the same errors.
* :func:`minimize_bounded`: ``scipy.optimize.minimize_scalar(method="bounded")``
  (``_minimize_scalar_bounded`` in ``scipy/optimize/_optimize.py``, Brent's
  bounded search, as ``fminbound``): the same steps, ``xatol`` and ``maxiter``.

Every operation is an IEEE double operation in the order scipy does it, so for
the same function the results are bit-identical (tests/test_roots.py checks
this against scipy over random functions and brackets).

References
----------
R. P. Brent, *Algorithms for Minimization Without Derivatives*, Prentice-Hall,
1973, Ch. 3-5.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["BoundedMinimum", "brentq", "minimize_bounded"]

#: The smallest ``rtol`` :func:`brentq` accepts: 4 machine epsilons, as scipy.
RTOL_MIN = 4 * 2.220446049250313e-16


def _min(a: float, b: float) -> float:
    """C's ``MIN(a, b)`` macro, ``a < b ? a : b`` (differs from :func:`min` for a NaN)."""
    return a if a < b else b


def _div(a: float, b: float) -> float:
    """C's ``a / b`` for doubles: a zero ``b`` gives +-inf or NaN, never an exception."""
    try:
        return a / b
    except ZeroDivisionError:
        if a == 0 or a != a:
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)


def brentq(
    f: Callable[[float], float],
    a: float,
    b: float,
    xtol: float = 2e-12,
    rtol: float = RTOL_MIN,
    maxiter: int = 100,
) -> float:
    """A root of f in [a, b] by Brent's method, exactly as ``scipy.optimize.brentq``.

    Parameters
    ----------
    f : callable
        A continuous function of one float returning a float; f(a) and f(b)
        must not have the same sign.
    a, b : float
        The bracket's ends.
    xtol, rtol : float
        The root returned is within ``xtol + rtol * |x|`` of a true root;
        ``xtol > 0``, ``rtol >= 4 eps``.
    maxiter : int
        The most iterations (>= 0).

    Returns
    -------
    float
        The root, the same float scipy returns.

    Raises
    ------
    ValueError
        If ``xtol <= 0``, ``rtol < 4 eps`` or ``maxiter < 0``; if f(a) and
        f(b) have the same sign ("f(a) and f(b) must have different signs");
        or if f returns NaN.
    RuntimeError
        If the iteration has not converged after ``maxiter`` iterations.
    """
    maxiter = operator.index(maxiter)
    if xtol <= 0:
        raise ValueError(f"xtol too small ({xtol:g} <= 0)")
    if rtol < RTOL_MIN:
        raise ValueError(f"rtol too small ({rtol:g} < {RTOL_MIN:g})")
    if maxiter < 0:
        raise ValueError("maxiter should be > 0")

    def fun(x: float) -> float:
        fx = f(x)
        if math.isnan(fx):
            raise ValueError(f"The function value at x={x} is NaN; solver cannot continue.")
        return float(fx)

    xtol, rtol = float(xtol), float(rtol)
    xpre, xcur = float(a), float(b)
    xblk = fblk = spre = scur = 0.0
    fpre = fun(xpre)
    fcur = fun(xcur)
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    if math.copysign(1.0, fpre) == math.copysign(1.0, fcur):  # C's signbit: no underflow
        raise ValueError("f(a) and f(b) must have different signs")
    for _ in range(maxiter):
        if fpre != 0 and fcur != 0 and (math.copysign(1.0, fpre) != math.copysign(1.0, fcur)):
            xblk = xpre
            fblk = fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate
                stry = _div(-fcur * (xcur - xpre), fcur - fpre)
            else:  # extrapolate
                dpre = _div(fpre - fcur, xpre - xcur)
                dblk = _div(fblk - fcur, xblk - xcur)
                stry = _div(-fcur * (fblk * dblk - fpre * dpre), dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < _min(abs(spre), 3 * abs(sbis) - delta):  # good short step
                spre = scur
                scur = stry
            else:  # bisect
                spre = scur = sbis
        else:  # bisect
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = fun(xcur)
    raise RuntimeError(f"Failed to converge after {maxiter} iterations.")


@dataclass(frozen=True)
class BoundedMinimum:
    """The result of :func:`minimize_bounded`, as scipy's ``OptimizeResult``.

    Attributes
    ----------
    x : float
        The minimiser found.
    fun : float
        f(x).
    nfev : int
        Function evaluations.
    status : int
        0 converged, 1 ``maxiter`` evaluations reached, 2 a NaN was met.
    """

    x: float
    fun: float
    nfev: int
    status: int

    @property
    def success(self) -> bool:
        """The search converged (``status == 0``)."""
        return self.status == 0


def _sign(v: float) -> float:
    """``np.sign(v) + (v == 0)``: 1 for v >= 0, -1 for v < 0, NaN for NaN."""
    if v != v:
        return v
    return -1.0 if v < 0 else 1.0


def _maximum(a: float, b: float) -> float:
    """``np.maximum(a, b)``: the larger, NaN if either is NaN."""
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


def minimize_bounded(
    f: Callable[[float], float],
    bounds: tuple[float, float],
    xatol: float = 1e-5,
    maxiter: int = 500,
) -> BoundedMinimum:
    """A local minimum of f on [x1, x2], exactly as ``minimize_scalar(method="bounded")``.

    Brent's bounded search (golden sections and parabolic steps), the
    algorithm of scipy's ``_minimize_scalar_bounded`` and ``fminbound``.

    Parameters
    ----------
    f : callable
        A function of one float returning a float. It is called with Python
        floats (scipy passes numpy float64 from the second call on: the
        same values, but a float64 divides by zero without raising).
    bounds : (float, float)
        Finite bounds (x1, x2), x1 <= x2.
    xatol : float
        Absolute tolerance in x.
    maxiter : int
        The most function evaluations.

    Returns
    -------
    BoundedMinimum
        The minimiser, f at it and the evaluation count, the same floats
        scipy returns.

    Raises
    ------
    ValueError
        If ``bounds`` is not two finite numbers with x1 <= x2.
    """
    if len(bounds) != 2:
        raise ValueError("bounds must have two elements.")
    x1, x2 = bounds
    try:
        finite = math.isfinite(x1) and math.isfinite(x2)
    except TypeError:
        finite = False
    if not finite:
        raise ValueError("Optimization bounds must be finite scalars.")
    if x1 > x2:
        raise ValueError("The lower bound exceeds the upper bound.")
    maxfun = maxiter
    flag = 0
    sqrt_eps = math.sqrt(2.2e-16)
    golden_mean = 0.5 * (3.0 - math.sqrt(5.0))
    a, b = float(x1), float(x2)
    fulc = a + golden_mean * (b - a)
    nfc = xf = fulc
    rat = e = 0.0
    x = xf
    fx = float(f(x))
    num = 1
    fu = math.inf
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        golden = True
        if abs(e) > tol1:  # a parabolic fit
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            r = e
            e = rat
            if (abs(p) < abs(0.5 * q * r)) and (p > q * (a - xf)) and (p < q * (b - xf)):
                rat = (p + 0.0) / q
                x = xf + rat
                if ((x - a) < tol2) or ((b - x) < tol2):
                    rat = tol1 * _sign(xm - xf)
            else:
                golden = True
        if golden:  # a golden-section step
            e = a - xf if xf >= xm else b - xf
            rat = golden_mean * e
        x = xf + _sign(rat) * _maximum(abs(rat), tol1)
        fu = float(f(x))
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if (fu <= fnfc) or (nfc == xf):
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif (fu <= ffulc) or (fulc == xf) or (fulc == nfc):
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= maxfun:
            flag = 1
            break
    if math.isnan(xf) or math.isnan(fx) or math.isnan(fu):
        flag = 2
    return BoundedMinimum(x=xf, fun=fx, nfev=num, status=flag)
