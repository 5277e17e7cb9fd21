"""Verdicts built on the simulator: bounce tests, certified sets, frontiers.

* :func:`certified_distance` — Theorem 6.3's K0 along the x1 axis: the start
  (x1, 0) whose position-controlled free flight reaches the surface at exactly
  the admissible impact velocity x2* (method.md §6, "certified").
* :func:`frontier` — the far end of the largest no-bounce interval [-d, 0)
  (method.md §6, "simulated"). The set of bouncing starts is not an interval, so
  the search scans outward first and refines only the first bracket it finds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .certify import certified_distance as _certified_distance
from .certify import free_flight_impact, safe_level
from .laws import switching_law
from .model import LoopParams
from .simulate import StopInside, simulate, verdict

__all__ = [
    "BOUNCE_DEFINITIONS",
    "Frontier",
    "bounce_test",
    "bounced",
    "certified_distance",
    "free_flight_impact",
    "frontier",
    "frontier_batch",
    "frontiers",
    "safe_level",
    "sampled_bounce_test",
    "scan_points",
    "stop_for",
]

BOUNCE_DEFINITIONS = ("x1", "force")


def certified_distance(p: LoopParams, x2_star: float) -> float:
    """Distance d (mm) of K0 along the x1 axis; ``inf`` when every start from rest is certified.

    See :func:`hybridforce.certify.certified_distance`, which also gives the reason.

    Parameters
    ----------
    p : LoopParams
        The loop.
    x2_star : float
        The admissible impact velocity (mm/s).

    Returns
    -------
    float
        The distance (mm), ``inf`` when unbounded.
    """
    return _certified_distance(p, x2_star).distance


def stop_for(design, law: str) -> StopInside | None:
    """The early stop of :func:`safe_level` for a design, or None.

    Parameters
    ----------
    design : Design
        The design (P_f, r_max, gamma1).
    law : str
        A registered law; its force floor sets the level.

    Returns
    -------
    StopInside or None
        The stop, or None when the law has no certified invariant set.
    """
    floor = switching_law(law, design.loop_params()).force_floor()
    r = safe_level(design.P_f, design.k_c, design.b_c, design.f_c_d, floor, design.r_max)
    return None if r is None else StopInside(design.P_f, design.x1_F, r)


def bounced(result, definition: str = "x1") -> bool:
    """The bounce verdict: ``x1`` returns to x1 < 0 after first contact (the paper's),
    ``force``: the contact force turns negative (the arm would pull the surface).

    Parameters
    ----------
    result : SimulationResult
        A run.
    definition : {"x1", "force"}
        The bounce definition.

    Returns
    -------
    bool
        Whether the run bounced.
    """
    if definition == "x1":
        return result.metrics.bounced
    if definition == "force":
        return result.metrics.bounced or (
            result.metrics.min_contact_force is not None and result.metrics.min_contact_force < 0.0
        )
    raise ValueError(
        f"unknown bounce definition {definition!r}; expected one of {BOUNCE_DEFINITIONS}"
    )


def bounce_test(
    design,
    law: str = "hybrid",
    contact: str = "kelvin-voigt",
    t_max: float = 10.0,
    definition: str = "x1",
) -> Callable[[float], bool]:
    """A function d -> does the start (-d, 0), q0 = 0 bounce? (exact simulation).

    Parameters
    ----------
    design : Design
        The design simulated.
    law, contact : str
        Registered law and contact model.
    t_max : float
        Length of each run (s).
    definition : {"x1", "force"}
        The bounce definition.

    Returns
    -------
    callable
        d (mm) -> bool.
    """
    p = design.loop_params()
    stop = stop_for(design, law) if definition == "x1" or contact == "unilateral" else None

    def test(d: float) -> bool:
        if definition == "x1":
            return verdict(
                p, (-d, 0.0), 0, law=law, contact=contact, t_max=t_max, stop=stop
            ).bounced
        r = simulate(p, (-d, 0.0), 0, law=law, contact=contact, t_max=t_max, dense=False, stop=stop)
        return bounced(r, definition)

    return test


@dataclass(frozen=True)
class Frontier:
    """Result of a frontier search along the x1 axis (distances in mm, > 0).

    ``clean`` is the far end d of the largest no-bounce interval [-d, 0);
    ``first_bounce`` the nearest bouncing start found (None if none bounces
    within ``search_range``); ``runs`` the number of simulations used.
    """

    clean: float
    first_bounce: float | None
    runs: int
    search_range: float


def frontier(
    bounces: Callable[[float], bool],
    scale: float,
    search_range: float = 100.0,
    growth: float = 0.02,
    rtol: float = 1e-7,
) -> Frontier:
    """Search outward from the surface for the first bouncing start, then refine.

    Parameters
    ----------
    bounces : callable
        d -> True when the start at distance d bounces.
    scale : float
        A distance scale (mm), e.g. the certified distance; the scan starts
        at scale/20 and steps by max(scale/20, growth * d).
    search_range : float
        Largest distance tried (mm).
    growth : float
        Relative step once d >> scale: islands of bouncing starts narrower
        than this fraction of their distance can be stepped over.
    rtol : float
        Relative width of the final bracket [clean, first_bounce].

    Returns
    -------
    Frontier
        The clean distance, the first bounce and the runs used.
    """
    h0 = max(scale, 1e-12) / 20.0
    runs = 0
    last_clean = 0.0
    d = min(h0, search_range)
    hit = None
    while True:
        runs += 1
        if bounces(d):
            hit = d
            break
        last_clean = d
        if d >= search_range:
            break
        d = min(search_range, d + max(h0, growth * d))
    if hit is None:
        return Frontier(search_range, None, runs, search_range)
    a, b = last_clean, hit
    while b - a > rtol * b:
        m = 0.5 * (a + b)
        runs += 1
        if bounces(m):
            b = m
        else:
            a = m
    return Frontier(a, b, runs, search_range)


def _midpoints(a: float, b: float, rtol: float, depth: int) -> list[float]:
    """Every midpoint the next ``depth`` steps of :func:`frontier`'s bisection of [a, b] could ask about."""
    mids: list[float] = []
    level = [(a, b)]
    for _ in range(depth):
        nxt = []
        for lo, hi in level:
            if hi - lo > rtol * hi:
                m = 0.5 * (lo + hi)
                mids.append(m)
                nxt += [(lo, m), (m, hi)]
        level = nxt
    return mids


#: Lanes a batch of :func:`frontiers`' bisection aims at: more levels per batch below it, fewer above.
BISECTION_LANES = 2048


def frontiers(
    searches,
    contact: str = "kelvin-voigt",
    t_max: float = 10.0,
    search_range: float = 100.0,
    growth: float = 0.02,
    rtol: float = 1e-7,
    depth: int | None = None,
) -> list[Frontier]:
    """:func:`frontier` of :func:`bounce_test` (``x1`` definition) for many searches at once, the same results.

    Every search's outward scan is known in advance, so the scans of all the
    searches of one law run as one batch of the batched engine (one lane per
    start, each with its own design; a lane ends at its first bounce), and
    the bisections of all the brackets advance together, ``depth`` levels
    per batch (every midpoint the next ``depth`` steps could ask about).
    With the batched engine's verdicts equal to the scalar engine's (they
    are: lanes whose decisions are within rounding of zero rerun on it),
    each result is :func:`frontier`'s bit for bit, ``runs`` included.

    Parameters
    ----------
    searches : sequence of (Design, str, float)
        (design, law, scale) of each search; ``scale`` as :func:`frontier`.
    contact : str
        Registered contact model.
    t_max : float
        Length of each run (s).
    search_range, growth, rtol : float
        As :func:`frontier`.
    depth : int, optional
        Bisection levels per batch (>= 1); by default as many as keep a
        batch near :data:`BISECTION_LANES` lanes, between 2 and 6.

    Returns
    -------
    list of Frontier, in the order of ``searches``.
    """
    searches = list(searches)
    out: list[Frontier] = [None] * len(searches)  # type: ignore[list-item]
    for law in dict.fromkeys(s[1] for s in searches):
        idx = [i for i, s in enumerate(searches) if s[1] == law]
        done = _frontiers_of_law(
            [searches[i] for i in idx], law, contact, t_max, search_range, growth, rtol, depth
        )
        for i, f in zip(idx, done):
            out[i] = f
    return out


def _frontiers_of_law(searches, law, contact, t_max, search_range, growth, rtol, depth):
    """:func:`frontiers` for searches of one law (one batch per step, across the searches)."""
    from .batch import run_batch

    loops = [s[0].loop_params() for s in searches]
    stops = [stop_for(s[0], law) for s in searches]

    def verdicts(ks: list[int], ds: list[np.ndarray]) -> list[np.ndarray]:
        """Bounced or not, for the distances ``ds[n]`` of search ``ks[n]``: one batch."""
        which = np.concatenate([np.full(d.size, k) for k, d in zip(ks, ds)])
        d = np.concatenate(ds)
        x0 = np.column_stack([-d, np.zeros(d.size)])
        b = run_batch(
            loops, x0, 0, law=law, contact=contact, t_max=t_max, stop=stops, which=which,
            until_bounce=True,
        ).bounced  # fmt: skip
        return np.split(b, np.cumsum([x.size for x in ds])[:-1])

    out: list[Frontier] = [None] * len(searches)  # type: ignore[list-item]
    pts = [scan_points(s[2], search_range, growth) for s in searches]
    brackets = {}
    for k, (p, b) in enumerate(zip(pts, verdicts(list(range(len(pts))), pts))):
        if not b.any():
            out[k] = Frontier(search_range, None, len(p), search_range)
            continue
        j = int(np.argmax(b))
        brackets[k] = (float(p[j - 1]) if j else 0.0, float(p[j]), j + 1)
    while brackets:
        ks = list(brackets)
        levels = depth or min(6, max(2, int(math.log2(BISECTION_LANES / len(ks) + 1))))
        mids = [_midpoints(*brackets[k][:2], rtol, levels) for k in ks]
        for k, m, b in zip(ks, mids, verdicts(ks, [np.array(m) for m in mids])):
            said = dict(zip(m, b.tolist()))
            a, hb, runs = brackets[k]
            for _ in range(levels):  # the steps frontier() takes, on the verdicts just found
                if not hb - a > rtol * hb:
                    break
                mid = 0.5 * (a + hb)
                runs += 1
                if said[mid]:
                    hb = mid
                else:
                    a = mid
            if hb - a > rtol * hb:
                brackets[k] = (a, hb, runs)
            else:
                del brackets[k]
                out[k] = Frontier(a, hb, runs, search_range)
    return out


def scan_points(scale: float, search_range: float, growth: float = 0.02) -> np.ndarray:
    """The outward scan of :func:`frontier` as an array of distances (mm).

    Parameters
    ----------
    scale : float
        A distance scale (mm).
    search_range : float
        Largest distance (mm).
    growth : float
        Relative step far from the surface.

    Returns
    -------
    ndarray
        The scan distances (mm), increasing.
    """
    h0 = max(scale, 1e-12) / 20.0
    pts = []
    d = min(h0, search_range)
    while True:
        pts.append(d)
        if d >= search_range:
            break
        d = min(search_range, d + max(h0, growth * d))
    return np.array(pts)


def frontier_batch(
    bounces: Callable[[np.ndarray], np.ndarray],
    scale: float,
    search_range: float = 100.0,
    growth: float = 0.02,
    rounds: int = 3,
    width: int = 64,
) -> Frontier:
    """:func:`frontier` for a vectorised test: d (array) -> bounced (bool array).

    The same outward scan, evaluated at once; the first bracket is then refined
    by ``rounds`` rounds of ``width`` evenly spaced starts.

    Parameters
    ----------
    bounces : callable
        d (array, mm) -> bool array.
    scale, search_range, growth : float
        As :func:`frontier`.
    rounds, width : int
        Refinement rounds, and starts per round.

    Returns
    -------
    Frontier
    """
    pts = scan_points(scale, search_range, growth)
    b = np.asarray(bounces(pts), dtype=bool)
    runs = len(pts)
    if not b.any():
        return Frontier(search_range, None, runs, search_range)
    i = int(np.argmax(b))
    lo, hi = (pts[i - 1] if i else 0.0), pts[i]
    for _ in range(rounds):
        grid = np.linspace(lo, hi, width + 2)[1:-1]
        bb = np.asarray(bounces(grid), dtype=bool)
        runs += len(grid)
        if bb.any():
            k = int(np.argmax(bb))
            lo, hi = (grid[k - 1] if k else lo), grid[k]
        else:
            lo = grid[-1]
    return Frontier(lo, hi, runs, search_range)


def sampled_bounce_test(
    design,
    law: str = "disc",
    rate: float = 1000.0,
    integrator: str = "exact",
    t_max: float = 10.0,
    definition: str = "x1",
):
    """A vectorised d -> bounced test on the sampled loop (ZOH at ``rate``, or explicit Euler).

    Parameters
    ----------
    design : Design
        The design simulated.
    law : str
        A registered law.
    rate : float
        Controller rate (Hz).
    integrator : {"exact", "euler"}
        Flow between samples.
    t_max : float
        Length of each run (s).
    definition : {"x1", "force"}
        The bounce definition.

    Returns
    -------
    callable
        d (array, mm) -> bool array.
    """
    from .noise import run_sampled

    p = design.loop_params()

    def test(d: np.ndarray) -> np.ndarray:
        x0 = np.column_stack([-np.asarray(d, dtype=float), np.zeros(len(d))])
        r = run_sampled(
            p, x0, 0, law=law, runs=len(d), t_max=t_max, rate=rate, integrator=integrator
        )
        out = r.bounces > 0
        if definition == "force":
            out = out | (r.min_force < 0)
        return out

    return test
