"""Verdicts built on the simulator: bounce tests, certified sets, frontiers.

* :func:`certified_distance` — Theorem 6.3's K0 along the x1 axis: the start
  (x1, 0) whose position-controlled free flight reaches the surface at exactly
  the admissible impact velocity x2* (method.md §6, "certified").
* :func:`frontier` — the far end of the largest no-bounce interval [-d, 0)
  (method.md §6, "simulated"). The set of bouncing starts is not an interval, so
  the search scans outward first and refines only the first bracket it finds:
  by bisection on verdicts, or, given the runs themselves (:func:`bounce_runs`),
  by :func:`refine` on the margin of the guard where the bracket's two runs part
  (:func:`parting_margins`), in a handful of runs instead of about twenty.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hybridforce.core.closed_form import guard_critical
from hybridforce.core.laws import switching_law
from hybridforce.simulation.batch import run_batch
from hybridforce.simulation.driver import simulate, verdict
from hybridforce.simulation.engine import EventLoop, StopInside, as_contact_model
from hybridforce.simulation.exact import ExactLoop
from hybridforce.simulation.sampled_batch import run_sampled
from hybridforce.synthesis.certify import free_flight_impact, safe_level

__all__ = [
    "BOUNCE_DEFINITIONS",
    "Frontier",
    "bounce_runs",
    "bounce_test",
    "bounced",
    "free_flight_impact",
    "frontier",
    "frontier_batch",
    "frontiers",
    "parting_margins",
    "refine",
    "safe_level",
    "sampled_bounce_test",
    "scan_points",
    "stop_for",
]

BOUNCE_DEFINITIONS = ("x1", "force")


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


def bounce_runs(
    design, law: str = "hybrid", contact="kelvin-voigt", t_max: float = 10.0
) -> Callable[[float], EventLoop] | None:
    """A function d -> the finished exact run from (-d, 0), q0 = 0: :func:`bounce_test`'s run, kept whole.

    Its verdict (``run.bounces > 0``) is :func:`bounce_test`'s with the
    ``x1`` definition; its pieces let :func:`refine` aim. None when the
    contact model is not affine (no closed form, no exact run).

    Parameters
    ----------
    design : Design
        The design simulated.
    law : str
        Registered law.
    contact : str or ContactModel
        Registered contact model, by name, or a model instance.
    t_max : float
        Length of each run (s).

    Returns
    -------
    callable or None
        d (mm) -> EventLoop, or None.
    """
    p = design.loop_params()
    model = as_contact_model(contact, p)
    if not model.is_affine:
        return None
    stop = stop_for(design, law)

    def run(d: float) -> EventLoop:
        return ExactLoop.start(p, (-d, 0.0), 0, law, model, t_max, 1000, stop)

    return run


def _region(piece) -> tuple:
    return piece.q, piece.side, piece.contact


def _fired(run: EventLoop, i: int):
    """The guard that ended piece ``i`` of ``run`` (one more piece follows), or None."""
    pc, nx = run.pieces[i], run.pieces[i + 1]
    guards = run.model.guards(pc.side, pc.contact) + run.sw.guards(
        pc.q, pc.side, pc.contact, run.model
    )
    if (nx.side, nx.contact) != (pc.side, pc.contact):
        cand = [
            g
            for g in guards
            if g.kind not in ("jump", "saturation") and (g.side, g.contact) == (nx.side, nx.contact)
        ]
    else:
        cand = [g for g in guards if g.kind == "jump" and g.q == nx.q]
    if not cand:
        return None
    x1, x2 = nx.x0
    return min(
        cand,
        key=lambda g: abs(g.value(x1, x2)) / (abs(g.n1 * x1) + abs(g.n2 * x2) + abs(g.o) or 1.0),
    )


def parting_margins(clean: EventLoop, bounce: EventLoop) -> tuple[float, float] | None:
    """Signed margins of two exact runs, one clean and one bouncing, at the event where they part.

    The runs follow the same regions and modes up to a piece i; at its end
    one of them fires a guard g that the other does not (it grazes g, or
    ends there). Along each run's piece i, ``g`` at the critical point that
    follows the firing run's crossing is > 0 for the run that fired and < 0
    for the other; the two values belong to one smooth function of the
    start, which changes sign at the frontier. Returned as (clean > 0,
    bounce < 0), or None when the runs part otherwise (both fire, in a
    different order) or the guard has no critical point there.

    Parameters
    ----------
    clean, bounce : EventLoop
        Finished exact runs (:func:`bounce_runs`), the first clean, the second bouncing.

    Returns
    -------
    (float, float) or None
    """
    P, Q = clean.pieces, bounce.pieces
    k = 0
    while k < len(P) and k < len(Q) and _region(P[k]) == _region(Q[k]):
        k += 1
    i = k - 1
    if i < 0 or (i + 1 < len(P)) == (i + 1 < len(Q)):
        return None
    fires, other = (bounce, clean) if i + 1 < len(Q) else (clean, bounce)
    g = _fired(fires, i)
    if g is None or not g.linear:
        return None
    pf, po = fires.pieces[i], other.pieces[i]
    n = guard_critical(pf.flow, pf.x0, g, before=pf.t1 - pf.t0)
    vf = guard_critical(pf.flow, pf.x0, g, n=n)
    vo = guard_critical(po.flow, po.x0, g, n=n)
    if vf is None or vo is None or not vf > 0.0 > vo:
        return None
    return (-vo, -vf) if fires is bounce else (vf, vo)


def refine(
    at: Callable[[float], object],
    a: float,
    b: float,
    rtol: float,
    bounced: Callable[[object], bool],
    margins: Callable[[object, object], tuple[float, float] | None],
) -> tuple[float, float, int]:
    """Shrink a bracket [a, b] (a clean or 0, b bouncing) to a relative width rtol, aimed by margins.

    Each step runs one start: where the line through the margins of the
    bracket's ends (clean > 0, bounce < 0) crosses zero, with the Illinois
    rule (an end kept twice counts half), at least rtol b / 2.5 inside the
    bracket so that an accurate aim closes it; the midpoint when the
    margins are unknown or three steps in a row did not halve the bracket.
    Every step keeps a verdict-checked bracket, so the result is as sound
    as bisection's whatever the margins are; with good ones it takes a
    handful of runs instead of log2(width / (rtol b)).

    Parameters
    ----------
    at : callable
        d -> a run (or any object) at d.
    a, b : float
        The bracket: a clean (or 0, the surface, never run), b bouncing.
    rtol : float
        Relative width to reach.
    bounced : callable
        run -> bool.
    margins : callable
        (clean run, bouncing run) -> (m_clean > 0, m_bounce < 0) or None.

    Returns
    -------
    (float, float, int)
        The final bracket (clean, bouncing) and the runs made.
    """
    ra = at(a) if a > 0.0 else None
    rb = at(b)
    runs = 1 + (ra is not None)
    if not bounced(rb) or (ra is not None and bounced(ra)):
        raise ValueError(f"[{a}, {b}] is not a bracket: its ends' verdicts are not clean, bouncing")
    slow = 0  # steps in a row that did not halve the bracket
    last = 0  # the end the last step replaced: -1 clean, +1 bouncing
    weight = 1.0
    while b - a > rtol * b:
        w0 = b - a
        m = margins(ra, rb) if ra is not None and slow < 3 else None
        if m is None:
            x, slow = 0.5 * (a + b), 0
        else:
            ma, mb = m
            if last == 1:
                ma *= weight
            elif last == -1:
                mb *= weight
            x = a + (b - a) * (ma / (ma - mb))
        delta = 0.4 * rtol * b
        x = min(max(x, a + delta), b - delta)
        r = at(x)
        runs += 1
        side = 1 if bounced(r) else -1
        weight = weight * 0.5 if side == last else 1.0
        last = side
        if side == 1:
            b, rb = x, r
        else:
            a, ra = x, r
        slow = slow + 1 if b - a > 0.5 * w0 else 0
    return a, b, runs


def _did_bounce(run: EventLoop) -> bool:
    return run.bounces > 0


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
    run_at: Callable[[float], EventLoop] | None = None,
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
    run_at : callable, optional
        d -> the exact run (:func:`bounce_runs`; its verdict must be that
        of ``bounces``): the bracket is refined by :func:`refine` on
        :func:`parting_margins`. Without it, by bisection.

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
    if run_at is None:
        a, b, n = _bisect(bounces, last_clean, hit, rtol)
    else:
        a, b, n = refine(run_at, last_clean, hit, rtol, _did_bounce, parting_margins)
    return Frontier(a, b, runs + n, search_range)


def _bisect(bounces: Callable[[float], bool], a: float, b: float, rtol: float):
    """Bisection of the bracket [a, b] to a relative width rtol: (a, b, runs)."""
    runs = 0
    while b - a > rtol * b:
        m = 0.5 * (a + b)
        runs += 1
        if bounces(m):
            b = m
        else:
            a = m
    return a, b, runs


#: Where the batched scans of :func:`frontiers` stop to drop the searches that have found their
#: first bounce (scan points per search; the last stage runs the rest). Table I's frontiers lie
#: at 120-190 points; the points past a frontier would otherwise be half of the batch.
SCAN_STAGES = (200, None)


def frontiers(
    searches,
    contact: str = "kelvin-voigt",
    t_max: float = 10.0,
    search_range: float = 100.0,
    growth: float = 0.02,
    rtol: float = 1e-7,
) -> list[Frontier]:
    """:func:`frontier` of :func:`bounce_test` (``x1`` definition) and :func:`bounce_runs` for many searches, the same results.

    Every search's outward scan is known in advance, so the scans of all the
    searches of one law run as one batch of the batched engine (one lane per
    start, each with its own design; a lane ends at its first bounce), in
    the stages of :data:`SCAN_STAGES`: a search that has found its first
    bounce runs no further stage, so the points past it are mostly not run,
    and the verdicts are the same whatever the stages. Each
    bracket is then refined as :func:`frontier` refines it, by
    :func:`refine` on the scalar engine: a handful of runs, each aimed by
    the last. With the batched engine's verdicts equal to the scalar
    engine's (they are: lanes whose decisions are within rounding of zero
    rerun on it), each result is :func:`frontier`'s bit for bit, ``runs``
    included. A contact model that is not affine is refined by bisection.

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

    Returns
    -------
    list of Frontier, in the order of ``searches``.
    """

    searches = list(searches)
    out: list[Frontier] = [None] * len(searches)  # type: ignore[list-item]
    scans: dict[float, np.ndarray] = {}  # the laws of a row share its scale, and so its scan
    for s in searches:
        if s[2] not in scans:
            scans[s[2]] = scan_points(s[2], search_range, growth)
    pts = [scans[s[2]] for s in searches]
    verdicts: list[list[np.ndarray]] = [[] for _ in searches]
    done = [0] * len(searches)  # scan points run so far
    for end in SCAN_STAGES:  # a search leaves at its first bounce: the rest of its scan is not run
        for law in dict.fromkeys(s[1] for s in searches):
            idx = [
                i
                for i, s in enumerate(searches)
                if s[1] == law
                and done[i] < pts[i].size
                and not (verdicts[i] and verdicts[i][-1].any())
            ]
            if not idx:
                continue
            chunks = [pts[i][done[i] : end] for i in idx]
            which = np.concatenate([np.full(c.size, n) for n, c in enumerate(chunks)])
            d = np.concatenate(chunks)
            b = run_batch(
                [searches[i][0].loop_params() for i in idx], np.column_stack([-d, np.zeros(d.size)]),
                0, law=law, contact=contact, t_max=t_max, stop=[stop_for(searches[i][0], law) for i in idx],
                which=which, until_bounce=True,
            ).bounced  # fmt: skip
            for i, c, v in zip(idx, chunks, np.split(b, np.cumsum([c.size for c in chunks])[:-1])):
                verdicts[i].append(v)
                done[i] += c.size
    verdicts = [np.concatenate(v) for v in verdicts]
    for k, ((design, law, _), p, b) in enumerate(zip(searches, pts, verdicts)):
        if not b.any():
            out[k] = Frontier(search_range, None, len(p), search_range)
            continue
        j = int(np.argmax(b))
        a, hb = (float(p[j - 1]) if j else 0.0), float(p[j])
        run_at = bounce_runs(design, law, contact, t_max)
        if run_at is None:
            a, hb, n = _bisect(bounce_test(design, law, contact, t_max), a, hb, rtol)
        else:
            a, hb, n = refine(run_at, a, hb, rtol, _did_bounce, parting_margins)
        out[k] = Frontier(a, hb, j + 1 + n, search_range)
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
    d = min(h0, search_range)
    pts = [d]
    while d < search_range:  # frontier()'s steps, float for float, without a call per step
        step = growth * d
        d += step if step > h0 else h0
        if d > search_range:
            d = search_range
        pts.append(d)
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
