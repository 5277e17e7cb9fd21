"""Verify's simulation evidence for Remark 5.2 and K0, on the batched exact engine.

Two families of runs, by exact simulation (kappa_P/kappa_F, Kelvin-Voigt
contact, no early stop, to t_max):

* :func:`impact_checks`: from (0, v), q0 = 0, for v sampled in [0, x2*], the
  first jump to q = 1 happens inside L_VF(r_max) (V_F <= r_max (1 + 1e-9)),
  the run never leaves the surface and it ends, at t_max, in q = 1 with
  |f_c - f_c_d| <= tol f_c_d;
* :func:`k0_check`: the certified starts (-d, 0), 0 < d <= d_cert, along the
  x1 axis (d_cert from :func:`~hybridforce.synthesis.certify.certified_distance`;
  when every start from rest is certified, starts spread over (0, 1000] mm).

**The evidence runs on the batched engine** (:func:`~hybridforce.simulation.batch.run_batch`,
one batch per chunk of the executor, each run to its own t_max), and is the
same, byte for byte, as running ``simulate`` run by run (kept as the reference,
:func:`runs_reference`). A batched lane equals its scalar run only to
rounding (numpy's exp is not ``math``'s), so a lane whose numbers could reach
the output is rerun on the scalar loop: one that could hold a family's worst
force error, switch ratio or impact velocity, one within rounding of a
decision (``tol``, 1 + SWITCH_TOL, x1 = 0 or r_safe for the certified set),
one that did not end at t_max. What "could" means is a per-lane bound
(:func:`final_uncertainty`): a run that has settled onto its last piece's
equilibrium ends there in both engines, bit for bit, and needs no rerun. A law
with limits (position hysteresis: its peak penetration) runs on the scalar
loop, with the peaks from ``extent``: the batch does not compute peaks.
:func:`hybridforce.studies.verify_box.verify_box` calls the same functions per surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hybridforce.core.contact import KelvinVoigt, piece_flow
from hybridforce.core.laws import switching_law
from hybridforce.simulation.batch import run_batch
from hybridforce.simulation.driver import simulate
from hybridforce.simulation.engine import build_metrics
from hybridforce.simulation.exact import ExactLoop
from hybridforce.simulation.results import Termination
from hybridforce.studies.executors import chunk_ranges, using
from hybridforce.synthesis.certify import (
    SWITCH_TOL,
    free_flight,
    lyapunov_value,
    safe_level,
    switch_time,
)
from hybridforce.synthesis.checks import Check, slack_below
from hybridforce.synthesis.design import Design

__all__ = [
    "CHECK_IMPACT",
    "CHECK_K0",
    "UNBOUNDED_REACH",
    "blocked",
    "certified_loop",
    "final_uncertainty",
    "impact_checks",
    "k0_check",
    "runs_reference",
]


CHECK_K0 = "K0: certified starts (-d, 0), 0 < d <= d_cert, do not bounce, f_c -> f_c_d"
CHECK_IMPACT = "Remark 5.2: impacts v <= x2* do not bounce, f_c -> f_c_d"


def _g(x: float) -> str:
    return f"{x:.4g}"


def _V(d: Design, x1: float, x2: float) -> float:
    """V_F at x for the design's P_f and x1_F."""
    return lyapunov_value(d.P_f, d.x1_F, x1, x2)


def _first_switch(events) -> tuple[float, float] | None:
    """The state at the first jump to q = 1, or None."""
    for e in events:
        if e.kind == "jump" and e.q == 1:
            return e.x
    return None


@dataclass(frozen=True)
class _Run:
    """What the evidence reads of one run: the fields of its Metrics it uses, and its first switch."""

    bounced: bool
    termination: str
    final_q: int
    final_state: tuple[float, float]
    final_force: float
    switch: tuple[float, float] | None  # the state at the first jump to q = 1
    impact_velocity: float | None
    limits: tuple[tuple[str, float], ...] = ()  # (Metrics field, value) of the law's limits


def _from_result(r, metrics: tuple[str, ...]) -> _Run:
    """The :class:`_Run` of a SimulationResult (the reference path)."""
    m = r.metrics
    return _Run(
        m.bounced, m.termination, m.final_q, m.final_state, m.final_force, _first_switch(r.events),
        m.impact_velocity, tuple((k, getattr(m, k)) for k in metrics),
    )  # fmt: skip


def _from_loop(run, metrics: tuple[str, ...]) -> _Run:
    """The :class:`_Run` of a finished :class:`~hybridforce.simulation.exact.ExactLoop`: the numbers ``simulate`` reports.

    ``simulate`` builds its Metrics from the same loop (``build_metrics``):
    the final force is the model's at the final state, the peaks come from
    ``extent``; only what the law's limits name is computed (not the settling
    time, most of a run's cost).
    """
    values = {}
    if metrics:
        pen, peak, low = run.extent()
        values = {"peak_penetration": pen, "peak_force": peak}
        values["min_contact_force"] = low if math.isfinite(low) else None
        if not set(metrics) <= set(values):
            full = build_metrics(run, None)
            values = {k: getattr(full, k) for k in metrics}
    return _Run(
        run.bounces > 0, run.termination, run.q, (run.x1, run.x2),
        run.model.force(run.x1, run.x2, run.contact), _first_switch(run.events), run.impact,
        tuple((k, values[k]) for k in metrics),
    )  # fmt: skip


def _settled(m: _Run, d: Design, tol: float, r_safe: float | None) -> bool:
    """At t_max, q = 1 and |f_c - f_c_d| <= tol f_c_d, or inside the certified invariant set {V_F <= r_safe}."""
    if m.termination != "t_max" or m.final_q != 1:
        return False
    if abs(m.final_force - d.f_c_d) <= tol * d.f_c_d:
        return True
    return r_safe is not None and m.final_state[0] >= 0.0 and _V(d, *m.final_state) <= r_safe


def _safe_level(d: Design) -> float | None:
    """The level of :func:`~hybridforce.studies.frontier.safe_level`, if Lemma 5.1 holds (Q_f > 0), else None.

    Inside it, in force control, V_F decreases to 0: f_c -> f_c_d is certified
    even when the decay is too slow to show by t_max.
    """
    if not np.linalg.eigvalsh(d.Q_f)[0] > 0:
        return None
    return safe_level(d.P_f, d.k_c, d.b_c, d.f_c_d, d.gamma1, d.r_max)  # H_c: the floor is gamma1


def blocked(d: Design) -> str | None:
    """Why the simulation evidence cannot be computed for ``d``, or None.

    Parameters
    ----------
    d : Design
        The design.

    Returns
    -------
    str or None
        A "not computed: ..." reason when P_f is not finite and positive
        definite, r_max is not a positive number, or x2* is not a positive
        number (mm/s); None when the evidence can run.
    """
    ev = np.linalg.eigvalsh(d.P_f)
    if not np.all(np.isfinite(d.P_f)) or not ev[0] > 0:
        return f"not computed: P_f is not positive definite (lambda_min = {_g(float(ev[0]))}), so V_F and L_VF(r_max) are undefined"
    if not (math.isfinite(d.r_max) and d.r_max > 0):
        return f"not computed: r_max = {_g(d.r_max)} is not a positive level"
    if not (math.isfinite(d.x2_star) and d.x2_star > 0):
        return (
            f"not computed: x2* = {_g(d.x2_star)} mm/s is not a positive impact velocity (c/b <= 0)"
        )
    return None


class _Tally:
    """Outcomes of a family of runs indexed by one parameter (v or d): what failed, and the worst cases."""

    def __init__(
        self, d: Design, tol: float, symbol: str, unit: str, law: str = "hybrid", limits=()
    ):
        self.d, self.tol, self.symbol, self.unit = d, tol, symbol, unit
        # only H_c promises a switch inside L_VF(r_max) (Remark 5.2); other laws switch elsewhere
        self.switch_inside = law == "hybrid"
        self.limits = list(limits)
        self.limit_max = {metric: -math.inf for _, metric, _ in self.limits}
        self.limit_at = {metric: math.nan for _, metric, _ in self.limits}
        self.r_safe = _safe_level(d)
        self.bounced: list[float] = []
        self.unsettled: list[float] = []
        self.no_switch: list[float] = []
        self.outside: list[float] = []
        self.slow = 0
        self.worst_err, self.worst_err_at = -math.inf, math.nan
        self.worst_ratio, self.worst_ratio_at = -math.inf, math.nan
        self.max_impact = 0.0

    def add(self, at: float, m: _Run) -> None:
        d = self.d
        values = dict(m.limits)
        for _, metric, _ in self.limits:
            value = values[metric]
            if value > self.limit_max[metric]:
                self.limit_max[metric], self.limit_at[metric] = value, at
        x = m.switch
        if not self.switch_inside:
            pass
        elif x is None:
            self.no_switch.append(at)
        else:
            ratio = _V(d, *x) / d.r_max
            if ratio > self.worst_ratio:
                self.worst_ratio, self.worst_ratio_at = ratio, at
            if ratio > 1.0 + SWITCH_TOL:
                self.outside.append(at)
        if m.bounced:
            self.bounced.append(at)
        err = abs(m.final_force - d.f_c_d) / d.f_c_d
        if err > self.worst_err or not math.isfinite(err):
            self.worst_err, self.worst_err_at = err, at
        if not _settled(m, d, self.tol, self.r_safe):
            self.unsettled.append(at)
        elif err > self.tol:
            self.slow += 1
        if m.impact_velocity is not None:
            self.max_impact = max(self.max_impact, m.impact_velocity)

    def _at(self, x: float) -> str:
        return f"{self.symbol} = {_g(x)} {self.unit}"

    def switch_detail(self, tried: str) -> str:
        bad = (
            f"{len(self.no_switch)} never switch to q = 1 (first at {self._at(self.no_switch[0])}); "
            if self.no_switch
            else ""
        ) + (
            f"{len(self.outside)} switch outside L_VF(r_max) (first at {self._at(self.outside[0])}); "
            if self.outside
            else ""
        )
        sep = "" if not tried else ": " if bad else "; "
        return f"{tried}{sep}{bad}worst V_F/r_max at the switch {_g(self.worst_ratio)} at {self._at(self.worst_ratio_at)}"

    def landing_check(self, name: str, n: int, t_max: float, tried: str, extra: str = "") -> Check:
        """'No bounce and f_c -> f_c_d' over the family, with its worst case."""
        fails = sorted(
            set(self.bounced) | set(self.unsettled) | set(self.outside) | set(self.no_switch)
        )
        err = f"worst |f_c - f_c_d|/f_c_d at t = {_g(t_max)} s is {_g(self.worst_err)} at {self._at(self.worst_err_at)}"
        if fails:
            bad = (
                (
                    f"{len(self.bounced)} bounce (first at {self._at(self.bounced[0])}); "
                    if self.bounced
                    else ""
                )
                + (
                    f"{len(self.unsettled)} miss f_c_d at t = {_g(t_max)} s (first at {self._at(self.unsettled[0])}); "
                    if self.unsettled
                    else ""
                )
                + (
                    f"{len(self.outside) + len(self.no_switch)} do not switch inside L_VF(r_max); "
                    if self.outside or self.no_switch
                    else ""
                )
            )
            detail = f"{tried}: {bad}{err}"
        else:
            detail = f"{tried}: none bounces; {err}{extra}"
        if self.slow:
            detail += f"; {self.slow} of {n} end outside the tolerance but inside the certified invariant set V_F <= {_g(self.r_safe)} (slow decay, convergence by Lemma 5.1)"
        bound = f"0 of {n} bounce, switch outside L_VF(r_max) or miss f_c_d (|f_c - f_c_d| <= {self.tol:g} f_c_d at t_max, or inside the certified set)"
        margin = -len(fails) / n if fails and n else None  # minus the fraction that fail
        return Check(name, not fails, float(len(fails)), bound, detail, margin=margin)

    def limit_checks(self, tried: str) -> list[Check]:
        """One check per limit of the law (e.g. peak penetration below phi2), with its worst case."""
        out = []
        for name, metric, bound in self.limits:
            worst = self.limit_max[metric]
            detail = f"{tried}: largest {metric} {_g(worst)} at {self._at(self.limit_at[metric])}"
            margin = slack_below(worst, bound) if math.isfinite(worst) else None
            out.append(
                Check(name, bool(worst < bound), worst, f"< {_g(bound)}", detail, margin=margin)
            )
        return out

    def evidence(self) -> dict:
        return {
            "bounced": self.bounced, "missed_set_point": self.unsettled, "no_switch": self.no_switch,
            "switch_outside": self.outside, "worst_force_error": self.worst_err, "worst_force_error_at": self.worst_err_at,
            "worst_switch_ratio": self.worst_ratio, "worst_switch_at": self.worst_ratio_at,
            "converged_by_invariant_set": self.slow, "max_impact_velocity": self.max_impact,
        }  # fmt: skip


#: Estimated cost (s) of one evidence run, for chunk sizes only.
_RUN_COST = 0.3e-3


#: Relative bound assumed on how far a batched lane's numbers are from the scalar run's
#: (the batch's own margin is 1e-9 of a decision's scale; this is 100 times looser).
_ROUNDING = 1e-7


@dataclass(frozen=True)
class _Spec:
    """What decides an evidence run's outcome (for the lanes whose batched numbers must be confirmed)."""

    f_c_d: float
    tol: float
    r_safe: float | None
    P: np.ndarray
    x1_F: float
    r_max: float
    switch_inside: bool


def _spec(d: Design, tol: float, law: str) -> _Spec:
    return _Spec(d.f_c_d, tol, _safe_level(d), d.P_f, d.x1_F, d.r_max, law == "hybrid")


def runs_reference(args) -> list[_Run]:
    """One chunk of evidence runs by ``simulate`` (exact, no dense output): the reference path.

    Parameters
    ----------
    args : tuple
        ``(p, law, runs, ...)``, an executor task: the loop (LoopParams), the
        switching law's name, and a list of (x0, t_max) pairs, x0 = (x1, x2)
        in mm, mm/s and t_max in s; every run starts in q0 = 0. Further
        items (the batched path's spec) are ignored.

    Returns
    -------
    list of _Run
        What the evidence reads of each run (termination, final state and
        force, first switch, impact velocity, the law's limit metrics), in
        the order of ``runs``.
    """
    p, law, runs = args[:3]
    metrics = tuple(m for _, m, _ in switching_law(law, p).limits())
    return [
        _from_result(simulate(p, x0, 0, law=law, t_max=t, dense=False), metrics) for x0, t in runs
    ]


def _scalar_run(p, law: str, x0, t: float, metrics: tuple[str, ...]) -> _Run:
    """One run on the scalar event loop (:class:`~hybridforce.simulation.exact.ExactLoop`): ``simulate``'s numbers."""

    return _from_loop(ExactLoop.start(p, x0, 0, law, "kelvin-voigt", t, 1000, None), metrics)


def _ulp(x) -> np.ndarray:
    return np.spacing(np.abs(np.asarray(x, dtype=float)))


def final_uncertainty(p, sw, b, T: np.ndarray):
    """Bounds on how far each lane's final x1, x2 and f_c may be from the scalar run's: (u1, u2, uf).

    A lane's final state is that of its last piece, x1 = x_e + D1, x2 = D2,
    flowed for tau from the piece's start (x1_0, x2_0). With E the piece's
    decay over tau (``e^{(mu - h) tau}`` overdamped, ``e^{-h tau}`` otherwise),
    |e^{-h t} C| <= E and |e^{-h t} S| <= tau E, so with A1 = |x1_0| + |x_e|
    and A2 = |x2_0| + sqrt(k) A1, |D1| <= E A1 + tau E (A2 + h A1) = M1 and
    |D2| <= E A2 + tau E (h A2 + k A1) = M2. When M1 is below an eighth of an
    ulp of x_e, x1 is x_e in both engines (the same float, with terms too
    small to move it) and u1 = 0; f_c = k_c x1 + b_c x2 is then exact too
    when b_c (|x2| + u2) is below an eighth of an ulp of k_c x1. Otherwise a
    bound is :data:`_ROUNDING` of M plus a few ulps. A lane on a k = 0 piece
    (free flight) has infinite bounds; a lane the scalar engine ran has 0.

    Parameters
    ----------
    p : LoopParams
        The loop the batch ran (Kelvin-Voigt contact).
    sw : SwitchingLaw
        Its switching law (the controllers of its modes).
    b : BatchResult
        The batch (:func:`~hybridforce.simulation.batch.run_batch`): final
        state, mode and contact, and the start (last_t0, last_x0) of each
        lane's last piece.
    T : ndarray, shape (n,)
        Each lane's final time (s).

    Returns
    -------
    (ndarray, ndarray, ndarray)
        u1 (mm), u2 (mm/s) and uf (N), each of shape (n,): 0 where the lane
        is certainly the scalar run's (and uf 0 out of contact), inf on a
        piece with no decay.
    """

    model = KelvinVoigt(p.k_c, p.b_c)
    ctrl = sw.controllers()
    n = T.shape[0]
    m1, m2 = np.full(n, np.inf), np.full(n, np.inf)
    xe_all = np.full(n, np.nan)
    x1, x2 = b.final_x[:, 0], b.final_x[:, 1]
    tau = T - b.last_t0
    a1_0, a2_0 = np.abs(b.last_x0[:, 0]), np.abs(b.last_x0[:, 1])
    for q in sw.modes:
        for contact in (False, True):
            sel = (b.final_q == q) & (b.final_contact == contact)
            f = piece_flow(ctrl[q], model, contact, p.mass)
            if not sel.any() or not f.k > 0.0:
                continue  # no decay on a k = 0 piece: the whole state is uncertain
            xe = f.u / f.k
            h = 0.5 * f.d
            rate = (math.sqrt(f.s) - h) if f.s > 0.0 else -h
            with np.errstate(over="ignore"):
                E = np.exp(rate * tau[sel])
            A1 = a1_0[sel] + abs(xe)
            A2 = a2_0[sel] + math.sqrt(f.k) * A1
            m1[sel] = E * A1 + E * tau[sel] * (A2 + h * A1)
            m2[sel] = E * A2 + E * tau[sel] * (h * A2 + f.k * A1)
            xe_all[sel] = xe
    sure1 = (m1 < _ulp(xe_all) / 8.0) & (x1 == xe_all)
    u1 = np.where(sure1, 0.0, _ROUNDING * m1 + 4.0 * _ulp(x1))
    u2 = _ROUNDING * m2 + 4.0 * _ulp(x2)
    kx = p.k_c * x1
    f = p.k_c * x1 + p.b_c * x2
    sure_f = sure1 & (p.b_c * (np.abs(x2) + u2) < _ulp(kx) / 8.0)
    uf = np.where(sure_f, 0.0, p.k_c * u1 + p.b_c * u2 + 4.0 * (_ulp(f) + _ulp(kx)))
    uf = np.where(b.final_contact, uf, 0.0)  # out of contact f_c is 0, exactly
    exact = b.scalar
    return (np.where(exact, 0.0, u1), np.where(exact, 0.0, u2), np.where(exact, 0.0, uf))


def _near_max(y: np.ndarray, u: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Lanes that could hold the family's maximum of y (or tie it) once rounding is counted."""
    if not valid.any():
        return np.zeros(y.shape, dtype=bool)
    top = np.max(np.where(valid, y - u, -np.inf))
    return valid & (u > 0.0) & (y + u >= top)


def _to_confirm(p, sw, b, x0: np.ndarray, T: np.ndarray, s: _Spec) -> np.ndarray:
    """The lanes whose reported numbers or decisions could differ from the scalar run's by rounding.

    Those are rerun on the scalar loop: a lane that did not end at t_max or
    whose numbers are not finite; a lane whose force error, switch ratio or
    impact velocity could be the family's worst; a lane whose force error
    lies within its uncertainty of ``tol``, whose switch ratio lies within it
    of 1 + SWITCH_TOL, or, when the certified invariant set decides, whose
    final x1 lies within it of 0 or V_F within it of r_safe.
    """
    u1, u2, uf = final_uncertainty(p, sw, b, T)
    x1, x2 = b.final_x[:, 0], b.final_x[:, 1]
    fc = np.where(b.final_contact, p.k_c * x1 + p.b_c * x2, 0.0)
    err = np.abs(fc - s.f_c_d) / s.f_c_d
    u_err = np.where(uf > 0.0, uf / s.f_c_d + 4.0 * _ulp(err), 0.0)
    t_max = np.array([t == "t_max" for t in b.terminations()])
    redo = ~t_max | ~np.isfinite(fc) | ~np.isfinite(u_err)
    ok = t_max & np.isfinite(fc)
    redo |= _near_max(err, u_err, ok)
    redo |= ok & (u_err > 0.0) & (np.abs(err - s.tol) <= u_err)
    if s.r_safe is not None:
        decides = ok & (b.final_q == 1) & (err + u_err > s.tol)
        redo |= decides & (u1 > 0.0) & (np.abs(x1) <= u1)
        z1, z2 = np.abs(x1 - s.x1_F), np.abs(x2)
        a, c, e = abs(s.P[0, 0]), abs(s.P[0, 1]), abs(s.P[1, 1])
        mag = a * z1 * z1 + 2.0 * c * z1 * z2 + e * z2 * z2
        big = a * (z1 + u1) ** 2 + 2.0 * c * (z1 + u1) * (z2 + u2) + e * (z2 + u2) ** 2
        v = lyapunov_value(s.P, s.x1_F, x1, x2)
        redo |= decides & (np.abs(v - s.r_safe) <= (big - mag) + 1e-9 * mag)
    sw_x = b.first_switch
    has = ~np.isnan(sw_x[:, 0])
    if s.switch_inside and has.any():
        a1, a2 = np.abs(sw_x[:, 0]) + abs(s.x1_F), np.abs(sw_x[:, 1])
        mag = abs(s.P[0, 0]) * a1 * a1 + 2.0 * abs(s.P[0, 1]) * a1 * a2 + abs(s.P[1, 1]) * a2 * a2
        ratio = lyapunov_value(s.P, s.x1_F, sw_x[:, 0], sw_x[:, 1]) / s.r_max
        # a switch at the start is the start itself, bit for bit
        at_start = np.all(sw_x == x0, axis=1)
        u_r = np.where(b.scalar | at_start, 0.0, _ROUNDING * mag / s.r_max + 4.0 * _ulp(ratio))
        ok_r = has & np.isfinite(ratio)
        redo |= _near_max(ratio, u_r, ok_r) | (has & ~np.isfinite(ratio))
        redo |= ok_r & (u_r > 0.0) & (np.abs(ratio - (1.0 + SWITCH_TOL)) <= u_r)
    imp = b.impact
    has_i = ~np.isnan(imp)
    u_i = np.where(b.scalar, 0.0, _ROUNDING * np.abs(imp) + 4.0 * _ulp(imp))
    redo |= _near_max(imp, u_i, has_i & np.isfinite(imp))
    return redo


def _runs(args) -> list[_Run]:
    """One chunk of evidence runs (a task of the executor): batched, confirmed where rounding matters.

    The runs go through :func:`~hybridforce.simulation.batch.run_batch` together; the
    lanes whose numbers could reach the output through rounding
    (:func:`_to_confirm`) are rerun on the scalar loop, so the chunk's
    evidence is the reference's (:func:`runs_reference`) bit for bit. A law
    with limits (:meth:`~hybridforce.core.laws.SwitchingLaw.limits`, e.g. the peak
    penetration of position hysteresis) names peaks the batch does not
    compute: its runs all go on the scalar loop, with ``extent`` for the
    peaks (still without the settling time ``simulate`` computes).
    """

    p, law, runs, spec = args
    sw = switching_law(law, p)
    metrics = tuple(m for _, m, _ in sw.limits())
    if metrics or not runs:
        return [_scalar_run(p, law, x0, t, metrics) for x0, t in runs]
    x0 = np.array([x for x, _ in runs], dtype=float).reshape(-1, 2)
    T = np.array([t for _, t in runs], dtype=float)
    b = run_batch(p, x0, 0, law=law, t_max=T)  # Kelvin-Voigt, j_max 1000, no stop: simulate's
    redo = _to_confirm(p, sw, b, x0, T, spec)
    out = []
    for i, (x, t) in enumerate(runs):
        if redo[i]:
            out.append(_scalar_run(p, law, x, t, ()))
            continue
        x1, x2 = float(b.final_x[i, 0]), float(b.final_x[i, 1])
        contact = bool(b.final_contact[i])
        sw_i = None if math.isnan(b.first_switch[i, 0]) else tuple(map(float, b.first_switch[i]))
        imp = float(b.impact[i])
        force = p.k_c * x1 + p.b_c * x2 if contact else 0.0  # KelvinVoigt.force
        term = Termination.from_code(int(b.termination[i]))
        impact_v = None if math.isnan(imp) else imp
        out.append(
            _Run(bool(b.bounced[i]), term, int(b.final_q[i]), (x1, x2), force, sw_i, impact_v)
        )
    return out


def _simulated(
    p, law: str, runs: list, executor=None, progress=None, spec: _Spec | None = None
) -> list[_Run]:
    """The :class:`_Run` from each (x0, t_max) of ``runs``, in chunks on ``executor``, in order.

    With ``spec``, batched (:func:`_runs`); without, by ``simulate`` run by
    run (:func:`runs_reference`, the reference the batched path equals).
    """
    parts = chunk_ranges(len(runs), _RUN_COST)
    task = _runs if spec is not None else runs_reference
    with using(executor) as ex:
        done = ex.map(
            task, [(p, law, runs[a:b], spec) for a, b in parts], progress, [b - a for a, b in parts]
        )
    return [r for chunk in done for r in chunk]


def impact_checks(
    d: Design, n: int, t_max: float, tol: float, law: str = "hybrid", executor=None, progress=None,
    reference: bool = False,
) -> tuple[list[Check], dict]:  # fmt: skip
    """Remark 5.2 by simulation: impacts (0, v), v in [0, x2*], switch inside, land and regulate.

    The runs are batched (:func:`_runs`); ``reference`` runs them one by one
    through ``simulate`` instead (:func:`runs_reference`), for the tests and
    the benchmark: the checks and evidence are the same.

    Parameters
    ----------
    d : Design
        The design; its certified loop (:func:`certified_loop`) is run.
    n : int
        Number of impact velocities, evenly spaced over [0, x2*] (both ends included).
    t_max : float
        Run length (s) after the switch to kappa_F: each run lasts t_max
        plus its switch time.
    tol : float
        Force tolerance at the end, relative to f_c_d.
    law : str
        The switching law run (only ``"hybrid"`` is held to a switch inside L_VF(r_max)).
    executor : Executor, optional
        Where the chunks of runs go (:mod:`hybridforce.studies.executors`).
    progress : callable, optional
        Called as ``progress(done, total)``, in runs.
    reference : bool
        Run one by one through ``simulate`` instead of batched.

    Returns
    -------
    (list of Check, dict)
        The check :data:`CHECK_IMPACT` and one per limit of the law, and the
        evidence under the key ``impacts`` (n, the v range, t_max, tol, the
        failing velocities and the worst cases).
    """
    p = certified_loop(d)
    tally = _Tally(d, tol, "v", "mm/s", law, switching_law(law, p).limits())
    vs = [float(v) for v in np.linspace(0.0, d.x2_star, n)]
    runs = [((0.0, v), t_max + _switch_time(d, v)) for v in vs]
    spec = None if reference else _spec(d, tol, law)
    for v, r in zip(vs, _simulated(p, law, runs, executor, progress, spec)):
        tally.add(v, r)
    tried = f"{n} impact velocities v in [0, {_g(d.x2_star)}] mm/s from (0, v), q0 = 0"
    switch = "; " + tally.switch_detail("") if tally.switch_inside else ""
    check = tally.landing_check(CHECK_IMPACT, n, t_max, tried, switch)
    return [check, *tally.limit_checks(tried)], {
        "impacts": {"n": n, "v": [0.0, d.x2_star], "t_max": t_max, "tol": tol, **tally.evidence()}
    }


def certified_loop(d: Design):
    """The loop the design certifies: its mass, Kelvin-Voigt contact, no actuator limit.

    Parameters
    ----------
    d : Design
        The design.

    Returns
    -------
    LoopParams
        ``d.loop_params()`` with u_max = inf (the contact model is the caller's choice).
    """
    return replace(d.loop_params(), u_max=math.inf)


def _switch_time(d: Design, v: float) -> float:
    """Time (s) from the impact (0, v) to the switch to kappa_F (0 when it never switches)."""
    t = switch_time(certified_loop(d), v)
    return t if math.isfinite(t) else 0.0


#: Farthest start (mm) sampled when every start from rest is certified.
UNBOUNDED_REACH = 1000.0


def k0_check(
    d: Design, n: int, t_max: float, tol: float, law: str = "hybrid", executor=None, progress=None,
    reference: bool = False,
) -> tuple[list[Check], dict]:  # fmt: skip
    """K0 along the x1 axis: starts (-d, 0), 0 < d <= d_cert, land without bouncing and regulate.

    When every start from rest is certified (d_cert = inf), the starts are
    spread geometrically over (0, UNBOUNDED_REACH] mm instead. Batched, or
    one by one with ``reference``, as :func:`impact_checks`.

    Parameters
    ----------
    d : Design
        The design; its certified loop (:func:`certified_loop`) is run, and
        ``d.certified`` gives d_cert.
    n : int
        Number of starts: d = d_cert k / n, k = 1..n (or n geometric
        distances over [1e-6, 1] UNBOUNDED_REACH when d_cert is unbounded).
    t_max : float
        Run length (s) after the switch to kappa_F: each run also gets its
        free flight's arrival time and its switch time.
    tol : float
        Force tolerance at the end, relative to f_c_d.
    law : str
        The switching law run.
    executor : Executor, optional
        Where the chunks of runs go (:mod:`hybridforce.studies.executors`).
    progress : callable, optional
        Called as ``progress(done, total)``, in runs.
    reference : bool
        Run one by one through ``simulate`` instead of batched.

    Returns
    -------
    (list of Check, dict)
        The check :data:`CHECK_K0` and one per limit of the law, and the
        evidence under the key ``k0`` (n, the certified distance and its
        reason, t_max, tol, the failing distances and the worst cases); a
        failed check and {} when the design has no certified set.
    """
    p = certified_loop(d)
    cert = d.certified
    if cert is None:
        return [Check(CHECK_K0, False, None, "d_cert > 0", "not computed: no certified set")], {}
    if cert.unbounded:
        dists = np.geomspace(UNBOUNDED_REACH * 1e-6, UNBOUNDED_REACH, n)
        span = f"d in [{_g(dists[0])}, {_g(UNBOUNDED_REACH)}] mm, geometric (d_cert unbounded: {cert.reason})"
    else:
        dists = cert.distance * np.arange(1, n + 1) / n
        span = f"d in (0, {_g(cert.distance)}] mm"
    tally = _Tally(d, tol, "d", "mm", law, switching_law(law, p).limits())
    runs = []
    for dist in dists:
        # t_max counts from the switch: a far start may take long to arrive, and a slow
        # position loop long to build up gamma2
        hit = free_flight(p, float(dist))
        run_for = t_max + (0.0 if hit is None else hit[0] + _switch_time(d, hit[1]))
        runs.append(((-float(dist), 0.0), run_for))
    spec = None if reference else _spec(d, tol, law)
    for dist, r in zip(dists, _simulated(p, law, runs, executor, progress, spec)):
        tally.add(float(dist), r)
    tried = f"{n} starts (-d, 0), q0 = 0, {span} (impact velocity up to {_g(tally.max_impact)} mm/s, x2* = {_g(d.x2_star)})"
    extra = (
        f"; worst V_F/r_max at the switch {_g(tally.worst_ratio)} at d = {_g(tally.worst_ratio_at)} mm"
        if tally.switch_inside
        else ""
    )
    check = [tally.landing_check(CHECK_K0, n, t_max, tried, extra), *tally.limit_checks(tried)]
    return check, {
        "k0": {
            "n": n,
            **cert.to_dict(),
            "d_cert": None if cert.unbounded else cert.distance,
            "t_max": t_max,
            "tol": tol,
            **tally.evidence(),
        }
    }
