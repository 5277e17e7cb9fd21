"""Lemma 5.1 and items a)-e) of Section V in closed form: P_f, Q_f, the rho and k_f intervals, the bounds.

The paper's printed formulas are garbled in places; this module implements
the corrected statement derived in ``docs/method.md`` (§2-§5, and §9 for the
differences from the printed text):

* P_f = R(beta) diag(p1, p2) R(beta)^T with beta = arctan(-k_c/b_c), p1 = 1,
  p2 = rho (eq. (10)); Q_f = -(A_F^T P_f + P_f A_F) (eq. (11)).
* The admissible rho are those with Q_f > 0. Q_f is affine in rho, so
  det Q_f is a quadratic in rho: its roots are computed exactly and polished
  by bracketing root finding, never found on a grid.
* r_max = x1_F^2 (a - c^2/b), x2* = (c/b) x1_F, and items a)-e).

The design that uses these, and its checks, is :mod:`hybridforce.synthesis.design`.

References
----------
R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation", Section V.
"""

from __future__ import annotations

import math

import numpy as np

from hybridforce.core.roots import brentq, minimize_bounded

__all__ = [
    "beta_angle",
    "best_rho",
    "decay_rate",
    "force_loop_matrix",
    "gamma1_max_of",
    "impact_velocity_bound",
    "k_f_eq12",
    "k_f_interval",
    "lyapunov_matrix",
    "min_over_level_set",
    "q_matrix",
    "r_max_of",
    "rho_for_x2_star",
    "rho_interval",
]


def beta_angle(k_c: float, b_c: float) -> float:
    """beta = arctan(-k_c / b_c) (rad), the angle of eq. (10).

    Parameters
    ----------
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm), > 0.

    Returns
    -------
    float
        beta in (-pi/2, 0).
    """
    return math.atan(-k_c / b_c)


def lyapunov_matrix(rho: float, k_c: float, b_c: float) -> np.ndarray:
    """P_f = R diag(1, rho) R^T, eq. (10), shape (2, 2).

    Its eigenvector for p2 = rho is (1/k_c, -1/b_c) up to scale: the
    direction of the switching lines, eq. (9).

    Parameters
    ----------
    rho : float
        p2/p1, with p1 = 1.
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm).

    Returns
    -------
    ndarray, shape (2, 2)
        P_f = [[a, c], [c, b]].
    """
    b = beta_angle(k_c, b_c)
    s, c = math.sin(b), math.cos(b)
    R = np.array([[-s, -c], [c, -s]])
    return R @ np.diag([1.0, rho]) @ R.T


def force_loop_matrix(k_c: float, b_c: float, k_f: float, k_v: float = 0.0) -> np.ndarray:
    """A_F of the force-controlled loop in contact, z' = A_F z (docs/method.md §2, §10).

    Parameters
    ----------
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm).
    k_f : float
        Force gain, eq. (7).
    k_v : float
        Velocity damping injected into kappa_F (N s/mm per unit mass); 0 is the paper's loop.

    Returns
    -------
    ndarray, shape (2, 2)
        [[0, 1], [-k_f k_c, -(k_f b_c + k_v)]].
    """
    return np.array([[0.0, 1.0], [-k_f * k_c, -(k_f * b_c + k_v)]])


def q_matrix(P: np.ndarray, k_c: float, b_c: float, k_f: float, k_v: float = 0.0) -> np.ndarray:
    """Q_f = -(A_F^T P_f + P_f A_F), which is eq. (11) written out (with k_v: §10).

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        P_f.
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm).
    k_f : float
        Force gain.
    k_v : float
        Velocity damping injected into kappa_F (N s/mm per unit mass); 0 is the paper's loop.

    Returns
    -------
    ndarray, shape (2, 2)
        Q_f, symmetrised.
    """
    A = force_loop_matrix(k_c, b_c, k_f, k_v)
    Q = -(A.T @ P + P @ A)
    return 0.5 * (Q + Q.T)


def _quadratic_roots(a2: float, a1: float, a0: float) -> list[float]:
    """Real roots of a2 r^2 + a1 r + a0, by the cancellation-free formula."""
    if a2 == 0.0:
        return [] if a1 == 0.0 else [-a0 / a1]
    disc = a1 * a1 - 4.0 * a2 * a0
    if disc < 0.0:
        return []
    q = -0.5 * (a1 + math.copysign(math.sqrt(disc), a1))
    roots = [q / a2]
    if q != 0.0:
        roots.append(a0 / q)
    return sorted(roots)


def _admissible_intervals(breaks, ok, lo, hi) -> list[tuple[float, float]]:
    """Maximal sub-intervals of (lo, hi) between ``breaks`` whose midpoints satisfy ``ok``."""
    pts = sorted({lo, hi, *[b for b in breaks if lo < b < hi]})
    out: list[tuple[float, float]] = []
    for a, b in zip(pts[:-1], pts[1:]):
        if ok(0.5 * (a + b)):
            if out and out[-1][1] == a:
                out[-1] = (out[-1][0], b)
            else:
                out.append((a, b))
    return out


def _polish(f, r: float, lo: float, hi: float) -> float:
    """Refine a root r of f by bracketing root finding near r, inside [lo, hi]."""
    w = max(abs(r) * 1e-6, 1e-300)
    for _ in range(40):
        a, b = max(lo, r - w), min(hi, r + w)
        fa, fb = f(a), f(b)
        if fa == 0.0:
            return a
        if fb == 0.0:
            return b
        if fa * fb < 0.0:
            return brentq(f, a, b, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=200)
        if a == lo and b == hi:
            break
        w *= 4.0
    return r


def rho_interval(
    k_c: float, b_c: float, k_f: float, k_v: float = 0.0
) -> tuple[float, float] | None:
    """The admissible interval of rho = p2/p1 in (0, 1) for which Q_f > 0.

    Q_f(rho) is affine in rho, so Q_f > 0 (Q11 > 0, Q22 > 0, det > 0) is one
    quadratic and two linear conditions: their roots bound the interval
    exactly. det Q_f is concave in rho, so the admissible set is one interval
    (docs/method.md §2).

    Parameters
    ----------
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm).
    k_f : float
        Force gain.
    k_v : float
        Velocity damping injected into kappa_F (N s/mm per unit mass); 0 is the paper's loop.

    Returns
    -------
    (float, float) or None
        The widest admissible open interval (rho_lo, rho_hi), or None if there
        is none.
    """
    Q0 = q_matrix(lyapunov_matrix(0.0, k_c, b_c), k_c, b_c, k_f, k_v)
    D = q_matrix(lyapunov_matrix(1.0, k_c, b_c), k_c, b_c, k_f, k_v) - Q0

    def det(r: float) -> float:
        Q = Q0 + r * D
        return Q[0, 0] * Q[1, 1] - Q[0, 1] * Q[1, 0]

    a2 = D[0, 0] * D[1, 1] - D[0, 1] ** 2
    a1 = Q0[0, 0] * D[1, 1] + Q0[1, 1] * D[0, 0] - 2.0 * Q0[0, 1] * D[0, 1]
    a0 = Q0[0, 0] * Q0[1, 1] - Q0[0, 1] ** 2
    breaks = [_polish(det, r, 0.0, 1.0) for r in _quadratic_roots(a2, a1, a0) if 0.0 < r < 1.0]
    for i in (0, 1):
        if D[i, i] != 0.0:
            breaks.append(-Q0[i, i] / D[i, i])

    def ok(r: float) -> bool:
        Q = Q0 + r * D
        return Q[0, 0] > 0.0 and Q[1, 1] > 0.0 and det(r) > 0.0

    spans = _admissible_intervals(breaks, ok, 0.0, 1.0)
    if not spans:
        return None
    return max(spans, key=lambda s: s[1] - s[0])


def k_f_interval(
    P: np.ndarray, k_c: float, b_c: float, k_v: float = 0.0
) -> tuple[float, float] | None:
    """The exact k_f interval with Q_f > 0 for a given P_f (docs/method.md §2, §10).

    Q_f > 0 exactly when c k_f > 0, k_f > (c - b k_v)/(b b_c) and
    -(b k_c - c b_c)^2 k_f^2 + [4 c k_c (b k_v - c) - 2 (b k_c + c b_c)(c k_v - a)] k_f
    - (c k_v - a)^2 > 0 (with k_v = 0: 2 [a (b k_c + c b_c) - 2 c^2 k_c] and -a^2).

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        P_f = [[a, c], [c, b]].
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm).
    k_v : float
        Velocity damping injected into kappa_F (N s/mm per unit mass); 0 is the paper's loop.

    Returns
    -------
    (float, float) or None
        The widest open interval of k_f > 0 with Q_f > 0, or None when no
        k_f > 0 works.
    """
    a, b, c = float(P[0, 0]), float(P[1, 1]), float(P[0, 1])
    a2 = -((b * k_c - c * b_c) ** 2)
    if k_v == 0.0:
        a1 = 2.0 * (a * (b * k_c + c * b_c) - 2.0 * c * c * k_c)
        a0 = -(a * a)
    else:
        a1 = 4.0 * c * k_c * (b * k_v - c) - 2.0 * (b * k_c + c * b_c) * (c * k_v - a)
        a0 = -((c * k_v - a) ** 2)
    breaks = list(_quadratic_roots(a2, a1, a0))
    if b != 0.0:
        breaks.append((c - b * k_v) / (b * b_c))

    def ok(kf: float) -> bool:
        return bool(np.all(np.linalg.eigvalsh(q_matrix(P, k_c, b_c, kf, k_v)) > 0.0))

    hi = max([1.0, *[abs(x) for x in breaks]]) * 4.0
    spans = _admissible_intervals([x for x in breaks if x > 0], ok, 0.0, hi)
    if not spans:
        return None
    return max(spans, key=lambda s: s[1] - s[0])


def k_f_eq12(P: np.ndarray, k_c: float, b_c: float) -> float:
    """The upper bound printed as eq. (12): the vertex of the det Q_f parabola, not a root.

    Reported beside :func:`k_f_interval` for comparison only (docs/method.md §2, §9).

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        P_f = [[a, c], [c, b]].
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm).

    Returns
    -------
    float
        (-2 c^2 k_c + a b k_c + a c b_c) / (b k_c - c b_c)^2, or ``inf`` when
        the denominator vanishes.
    """
    a, b, c = float(P[0, 0]), float(P[1, 1]), float(P[0, 1])
    den = (b * k_c - c * b_c) ** 2
    return (-2.0 * c * c * k_c + a * b * k_c + a * c * b_c) / den if den > 0 else math.inf


def decay_rate(P: np.ndarray, Q: np.ndarray) -> float:
    """Guaranteed decay rate lambda_min(Q_f) / lambda_max(P_f) of V_F (1/s).

    Parameters
    ----------
    P, Q : ndarray, shape (2, 2)
        P_f and Q_f.

    Returns
    -------
    float
        The rate (1/s); negative when Q_f is not positive definite.
    """
    return float(np.linalg.eigvalsh(Q)[0] / np.linalg.eigvalsh(P)[-1])


def impact_velocity_bound(P: np.ndarray, x1_F: float) -> float:
    """x2* = (c/b) x1_F (mm/s): where L_VF(r_max) touches x1 = 0 (docs/method.md §3).

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        P_f.
    x1_F : float
        Force-loop equilibrium f_c_d / k_c (mm).

    Returns
    -------
    float
        The maximum admissible impact velocity x2* (mm/s).
    """
    return float(P[0, 1] / P[1, 1] * x1_F)


def r_max_of(P: np.ndarray, x1_F: float) -> float:
    """r_max = x1_F^2 (a - c^2/b): the largest level of V_F inside x1 >= 0 (docs/method.md §3).

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        P_f, with b = P[1, 1] != 0.
    x1_F : float
        Force-loop equilibrium f_c_d / k_c (mm).

    Returns
    -------
    float
        r_max.
    """
    a, b, c = float(P[0, 0]), float(P[1, 1]), float(P[0, 1])
    return x1_F * x1_F * (a - c * c / b)


def gamma1_max_of(P: np.ndarray, k_c: float, b_c: float, f_c_d: float, r_max: float) -> float:
    """gamma1_max = f_c_d - sqrt(r_max w^T P_f^{-1} w), w = (k_c, b_c): item b).

    The minimum of f_c over L_VF(r_max) (docs/method.md §3).

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        P_f, positive definite.
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm).
    f_c_d : float
        Desired contact force (N).
    r_max : float
        The largest level of V_F inside x1 >= 0 (negative values count as 0).

    Returns
    -------
    float
        gamma1_max (N).
    """
    w = np.array([k_c, b_c])
    return float(f_c_d - math.sqrt(max(r_max, 0.0) * float(w @ np.linalg.solve(P, w))))


def best_rho(
    k_c: float, b_c: float, k_f: float, span: tuple[float, float], k_v: float = 0.0
) -> float:
    """The rho in ``span`` that maximises lambda_min(Q_f)/lambda_max(P_f) (docs/method.md §4).

    Parameters
    ----------
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm).
    k_f : float
        Force gain.
    span : (float, float)
        The interval searched, normally :func:`rho_interval`.
    k_v : float
        Velocity damping injected into kappa_F (N s/mm per unit mass); 0 is the paper's loop.

    Returns
    -------
    float
        The maximising rho (bounded 1-D search).
    """
    lo, hi = span

    def neg(r: float) -> float:
        P = lyapunov_matrix(r, k_c, b_c)
        return -decay_rate(P, q_matrix(P, k_c, b_c, k_f, k_v))

    return float(minimize_bounded(neg, (lo, hi), xatol=(hi - lo) * 1e-10).x)


def rho_for_x2_star(k_c: float, b_c: float, x1_F: float, target: float) -> float | None:
    """The rho in (0, 1) with x2*(rho) = target, or None (x2* falls as rho grows).

    Parameters
    ----------
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm).
    x1_F : float
        Force-loop equilibrium f_c_d / k_c (mm).
    target : float
        The x2* wanted (mm/s).

    Returns
    -------
    float or None
        The rho, or None when ``target`` is outside the range of x2* on (0, 1).
    """

    def f(r: float) -> float:
        return impact_velocity_bound(lyapunov_matrix(r, k_c, b_c), x1_F) - target

    lo, hi = 1e-15, 1.0 - 1e-15
    if f(lo) * f(hi) > 0.0:
        return None
    return float(brentq(f, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=200))


def _ellipse(P: np.ndarray, r: float, n: int = 721) -> tuple[np.ndarray, np.ndarray]:
    """Points z on z^T P z = r, and the angles that parametrise them."""
    L = np.linalg.cholesky(P)
    th = np.linspace(0.0, 2.0 * math.pi, n)
    u = np.vstack([np.cos(th), np.sin(th)]) * math.sqrt(max(r, 0.0))
    return np.linalg.solve(L.T, u), th


def min_over_level_set(P: np.ndarray, r: float, w: np.ndarray) -> float:
    """min of w . z over the ellipse z^T P z <= r, by sampling and 1-D refinement.

    Used to check L_VF(r_max) and ell_gamma1 numerically, independently of the
    closed forms of item b) and r_max.

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        A positive definite matrix (P_f).
    r : float
        The level (negative values count as 0).
    w : ndarray, shape (2,)
        The linear function's coefficients, e.g. (1, 0) for x1, (k_c, b_c) for f_c.

    Returns
    -------
    float
        The minimum of w . z, z relative to the ellipse's centre.
    """
    L = np.linalg.cholesky(P)
    sr = math.sqrt(max(r, 0.0))

    def val(t: float) -> float:
        z = np.linalg.solve(L.T, np.array([math.cos(t), math.sin(t)]) * sr)
        return float(w @ z)

    z, th = _ellipse(P, r)
    vals = w @ z
    i = int(np.argmin(vals))
    a, b = th[max(i - 1, 0)], th[min(i + 1, len(th) - 1)]
    res = minimize_bounded(val, (a, b), xatol=1e-13)
    return float(min(res.fun, vals[i]))
