"""The exact event loop for a whole batch of starts at once, as numpy arrays.

:func:`run_batch` advances the event loop of :mod:`hybridforce.simulation.engine` with
the closed-form numerics of :mod:`hybridforce.simulation.exact` for N starts of one loop
(one design, law and contact model) together: every lane is one trajectory,
and each round of the loop flows every active lane over its current piece.
The numerics are those of :func:`~hybridforce.core.closed_form.first_up_root`, written
for arrays: on each piece ``g(t) = n . x(t) + o`` is a constant plus
``e^{-dt/2} (P C(t) + Q S(t))`` (or a quadratic on the constant-acceleration
piece), its critical points are closed form (a arctan, an artanh, or a
ratio), the first bracket ``g < 0 <= g`` between them is found by the same
walk as the scalar code, and the root is located by the same safeguarded
Newton iteration (``rtsafe``), vectorised over the lanes, to a few ulps.

**The scalar engine stays the reference.** numpy's exp, atan2 and artanh
may differ from ``math``'s in the last bit, so a lane's numbers can differ
from the scalar run's by rounding. A verdict can depend on rounding only
where a decision is taken on a value that is zero to rounding: a grazing
contact (a maximum of g at 0), a start or an arrival on a guard, a tangential
flow, a force exactly at a threshold when the state arrives, a state on the
boundary of the early-stop set, two events at one instant. Every such
decision is measured against its own scale (``|g| <= 1e-9`` of the sum of the
magnitudes of its terms), and a lane that meets one is not guessed: it is
rerun, from its start, on the scalar engine (:class:`~hybridforce.simulation.exact.ExactLoop`),
and so is a lane whose root search does not converge, or that is still
running after :data:`MAX_ROUNDS` rounds (chattering towards ``j_max``). A
whole batch runs on the scalar engine when the loop has an actuator limit
(``u_max``: the saturation state machine is left to the reference), a law
without a batched jump map (:meth:`~hybridforce.core.laws.SwitchingLaw.settle_many`), or a contact model that is not affine
(Hunt-Crossley: the ``ivp`` loop, as :func:`~hybridforce.simulation.driver.verdict`).

What it returns is what the studies use (:class:`BatchResult`): the verdict
of :class:`~hybridforce.simulation.results.Verdict` (bounces, jumps, final state, final
q, termination), the counts of contact and release events, the impact
velocity, and how many pieces each lane flowed; for ``verify``'s evidence
also the state at the first jump to q = 1, the final contact flag (so the
final force) and the start of the last piece. ``t_max`` may differ per lane.
Metrics over the pieces (peak force, settling) and dense output stay with
:func:`~hybridforce.simulation.driver.simulate`.

:func:`first_up_roots` (the vectorised first upward root on one piece),
:func:`in_K0` and :func:`in_level_set` (the certified sets, for arrays of
starts) are public too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridforce.core.closed_form_arrays import TINY, LaneFlow, first_up_roots, lane_states, regime
from hybridforce.core.contact import KelvinVoigt, Unilateral, piece_flow
from hybridforce.core.laws import SwitchingLaw, switching_law
from hybridforce.core.model import Flow, Guard, LoopParams
from hybridforce.simulation.engine import StopInside, as_contact_model
from hybridforce.simulation.exact import ExactLoop
from hybridforce.simulation.results import Termination

__all__ = [
    "MAX_ROUNDS",
    "BatchResult",
    "run_batch",
]

#: Rounds of the batched loop before the lanes still running go to the scalar engine.
MAX_ROUNDS = 400

#: Termination codes of :attr:`BatchResult.termination` (:attr:`Termination.code`).
_T_MAX, _J_MAX, _NON_FINITE, _EVENT_LIMIT, _SETTLED, _BOUNCED = (t.code for t in Termination)

_MODELS = (KelvinVoigt, Unilateral)


# ---------------------------------------------------------------------------
# The batched event loop


@dataclass(frozen=True, eq=False)
class BatchResult:
    """The outcome of every lane of :func:`run_batch` (arrays of shape (N,)).

    Attributes
    ----------
    bounced : ndarray of bool
        A return to x1 < 0 after first contact (``Verdict.bounced``).
    bounces, jumps, contacts, releases, pieces : ndarray of int
        Returns to x1 < 0, jumps (the final j), contact and release events,
        and flowed pieces (the last included).
    final_x : ndarray, shape (N, 2)
        The final state.
    final_q : ndarray of int
        The final mode.
    termination : ndarray of int
        A :attr:`Termination.code`.
    impact : ndarray
        x2 at the first contact from x1 < 0 (mm/s), NaN when none.
    scalar : ndarray of bool
        The lanes that ran on the scalar engine (a decision within rounding,
        or a case the batch does not take).
    first_switch : ndarray, shape (N, 2)
        The state at the lane's first jump to q = 1 (the first ``jump``
        event with q = 1 of the scalar run), NaN when it never jumps there.
    final_contact : ndarray of bool
        The contact flag at the end: the final force is
        ``k_c x1 + b_c x2`` where it is set, 0 elsewhere (``Metrics.final_force``).
    last_x0 : ndarray, shape (N, 2)
        The state at the start of the last piece flowed (the start itself
        when none was).
    last_t0 : ndarray
        The time (s) at which the last piece starts (0 when none was flowed).
    """

    bounced: np.ndarray
    bounces: np.ndarray
    jumps: np.ndarray
    contacts: np.ndarray
    releases: np.ndarray
    pieces: np.ndarray
    final_x: np.ndarray
    final_q: np.ndarray
    termination: np.ndarray
    impact: np.ndarray
    scalar: np.ndarray
    first_switch: np.ndarray
    final_contact: np.ndarray
    last_x0: np.ndarray
    last_t0: np.ndarray

    def terminations(self) -> list[str]:
        """The termination of every lane, by name.

        Returns
        -------
        list of str
        """
        return [Termination.from_code(int(i)) for i in self.termination]


class _Table:
    """The loop's pieces and guards for one (params, law, model), by small integer ids."""

    def __init__(self, p: LoopParams, law: str, model):
        sw = switching_law(law, p)
        self.sw, self.model, self.ctrl = sw, model, sw.controllers()
        self.flows = {}
        for q in sw.modes:
            for contact in (False, True):
                self.flows[(q, contact)] = piece_flow(self.ctrl[q], model, contact, p.mass)
        self.guards: list[Guard] = []
        ids: dict[Guard, int] = {}
        self.config: dict[tuple[int, bool, bool], tuple[int, ...]] = {}
        for q in sw.modes:
            for side in (False, True):
                for contact in (False, True):
                    if contact and not side:
                        continue
                    if isinstance(model, KelvinVoigt) and side != contact:
                        continue
                    gs = model.guards(side, contact) + sw.guards(q, side, contact, model)
                    row = []
                    for gd in gs:
                        if gd not in ids:
                            ids[gd] = len(self.guards)
                            self.guards.append(gd)
                        row.append(ids[gd])
                    self.config[(q, side, contact)] = tuple(row)
        ng = len(self.guards)
        # rev[g, h + 1]: guard g watches guard h's line from the other side (h = -1: none)
        self.rev = np.zeros((ng, ng + 1), dtype=bool)
        for a, ga in enumerate(self.guards):
            for b, gb in enumerate(self.guards):
                self.rev[a, b + 1] = ga.reverse_of(gb)
        self.g_n1 = np.array([gd.n1 for gd in self.guards])
        self.g_n2 = np.array([gd.n2 for gd in self.guards])
        self.g_o = np.array([gd.o for gd in self.guards])
        self.g_jump = np.array([gd.kind == "jump" for gd in self.guards])
        self.g_q = np.array([-1 if gd.q is None else gd.q for gd in self.guards])
        self.g_side = np.array([bool(gd.side) for gd in self.guards])
        self.g_contact = np.array([bool(gd.contact) for gd in self.guards])
        self.g_kind_contact = np.array([gd.kind == "contact" for gd in self.guards])
        self.g_kind_release = np.array([gd.kind == "release" for gd in self.guards])
        self.p = p
        self.kc, self.bc = model.k_c, model.b_c
        # the law's levels (_settle), and the flows' coefficients, as numbers or (stacked) per lane
        self.levels = sw.levels()
        self.fk = {key: f.k for key, f in self.flows.items()}
        self.fd = {key: f.d for key, f in self.flows.items()}
        self.fu = {key: f.u for key, f in self.flows.items()}
        self.regimes = {key: regime(f) for key, f in self.flows.items()}
        self.multi = False

    def signature(self) -> tuple:
        """What lanes of several loops must share to advance together: guards' structure, the types."""
        gs = tuple((g.kind, g.q, g.side, g.contact) for g in self.guards)
        return (
            type(self.sw), type(self.model), tuple(self.sw.modes), tuple(self.config.items()), gs,
            self.rev.tobytes(),
        )  # fmt: skip

    def split(
        self, key, act: np.ndarray, m: np.ndarray
    ) -> list[tuple[np.ndarray, Flow | LaneFlow]]:
        """The lanes ``act[m]`` on piece ``key``, by damping regime: (their positions, as ``m``, and their flow).

        One loop has one flow per piece; lanes of several loops get their own
        coefficients, in one group per regime present among them.
        """
        if m.size == 0:
            return []
        if not self.multi:
            return [(m, self.flows[key])]
        reg = self.regimes[key][act[m]]
        # the regimes present, in order: np.unique's, at a tenth of its cost on small ints
        present = np.flatnonzero(np.bincount(reg, minlength=4))
        out = []
        for r in present:
            mm = m if present.size == 1 else m[reg == r]
            ll = act[mm]
            out.append((mm, LaneFlow(self.fk[key][ll], self.fd[key][ll], self.fu[key][ll], int(r))))
        return out


#: Tables of recent loops, by (params, law, contact name): a study's batches reuse them.
_TABLES: dict = {}


def _table(p: LoopParams, law: str, model, contact) -> _Table:
    """:class:`_Table` of a loop, memoised when the contact model is given by name (tables are never changed)."""
    if not isinstance(contact, str):
        return _Table(p, law, model)
    key = (p, law, contact)
    tab = _TABLES.get(key)
    if tab is None:
        if len(_TABLES) >= 256:
            _TABLES.clear()
        tab = _TABLES[key] = _Table(p, law, model)
    return tab


def _stacked(tabs: list[_Table], which: np.ndarray) -> _Table:
    """One table for lanes of several loops of one signature: every number becomes an array over the lanes.

    Lane i takes the numbers of ``tabs[which[i]]``; the structure (guards,
    configurations, regimes) is the first table's, which all share.
    """
    t0 = tabs[0]
    out = object.__new__(_Table)
    out.__dict__.update(t0.__dict__)
    out.multi = True

    def lanes(values) -> np.ndarray:
        return np.asarray(values, dtype=float)[which]

    out.kc, out.bc = lanes([t.kc for t in tabs]), lanes([t.bc for t in tabs])
    out.levels = tuple(lanes([t.levels[i] for t in tabs]) for i in range(2))
    out.fk = {key: lanes([t.fk[key] for t in tabs]) for key in t0.flows}
    out.fd = {key: lanes([t.fd[key] for t in tabs]) for key in t0.flows}
    out.fu = {key: lanes([t.fu[key] for t in tabs]) for key in t0.flows}
    out.regimes = {key: np.array([t.regimes[key] for t in tabs])[which] for key in t0.flows}
    out.g_n1 = np.array([lanes([t.g_n1[g] for t in tabs]) for g in range(len(t0.guards))])
    out.g_n2 = np.array([lanes([t.g_n2[g] for t in tabs]) for g in range(len(t0.guards))])
    out.g_o = np.array([lanes([t.g_o[g] for t in tabs]) for g in range(len(t0.guards))])
    out.tabs, out.which = tabs, which
    return out


def _pick(v, lanes):
    """A table's number for some lanes: itself (one loop), or the lanes' entries (several)."""
    return v[lanes] if isinstance(v, np.ndarray) and v.ndim else v


def _settle(tab: _Table, lanes, q, x1, x2, fc, side, initial: bool):
    """The jump map for arrays (:meth:`SwitchingLaw.settle_many`): (new q, margin, scale) of its decision."""
    return tab.sw.settle_many(q, x1, x2, fc, side, tuple(_pick(v, lanes) for v in tab.levels))


def _force(tab: _Table, lanes, x1, x2, contact):
    return np.where(contact, _pick(tab.kc, lanes) * x1 + _pick(tab.bc, lanes) * x2, 0.0)


def _scalar_fill(res: dict, lanes, loops, which, x0, q0, law, models, t_max, j_max, stops) -> None:
    """Run ``lanes`` on the scalar engine (the reference) and write their outcome into ``res``.

    Lane i is a run of ``loops[which[i]]`` with ``models[which[i]]`` and ``stops[which[i]]``.
    """
    for i in lanes:
        k = int(which[i])
        p, model, stop = loops[k], models[k], stops[k]
        loop = ExactLoop
        if not model.is_affine:
            from hybridforce.simulation.ivp import IvpLoop  # lazy: scipy.integrate costs start-up

            loop = IvpLoop
        t_end = float(t_max[i]) if np.ndim(t_max) else t_max
        run = loop.start(p, (float(x0[i, 0]), float(x0[i, 1])), int(q0[i]), law, model, t_end, j_max, stop)  # fmt: skip
        kinds = [e.kind for e in run.events]
        res["bounces"][i] = run.bounces
        res["jumps"][i] = run.j
        res["contacts"][i] = kinds.count("contact")
        res["releases"][i] = kinds.count("release")
        res["pieces"][i] = len(run.pieces)
        res["x1"][i], res["x2"][i] = run.x1, run.x2
        res["q"][i] = run.q
        res["term"][i] = Termination(run.termination).code
        res["impact"][i] = math.nan if run.impact is None else run.impact
        res["scalar"][i] = True
        up = next((e.x for e in run.events if e.kind == "jump" and e.q == 1), (math.nan, math.nan))
        res["switch"][i] = up
        res["contact"][i] = run.contact
        last = run.pieces[-1] if run.pieces else None
        res["last_x0"][i] = x0[i] if last is None else last.x0
        res["last_t0"][i] = 0.0 if last is None else last.t0


def run_batch(
    params: LoopParams | list[LoopParams],
    x0,
    q0=0,
    *,
    law: str = "hybrid",
    contact="kelvin-voigt",
    t_max=10.0,
    j_max: int = 1000,
    stop: StopInside | None | list[StopInside | None] = None,
    which=None,
    until_bounce: bool = False,
) -> BatchResult:
    """The exact event loop from every start of ``x0`` at once: :func:`~hybridforce.simulation.driver.verdict` for a batch.

    Parameters
    ----------
    params : LoopParams or list of LoopParams
        The loop of the whole batch, or (with ``which``) the loops of its lanes.
    x0 : array_like, shape (N, 2)
        Initial states (mm, mm/s).
    q0 : int or array_like of int, shape (N,)
        Initial modes.
    law : str
        Registered law.
    contact : str or ContactModel
        Registered contact model, by name, or a model instance (one loop only).
    t_max : float or array_like, shape (N,)
        Final flow time (s), one for the batch or one per lane.
    j_max : int
        Jump limit.
    stop : StopInside or list, optional
        Early stop inside a certified invariant set (as in ``verdict``); with
        ``which``, one per loop (None: that loop has none).
    which : array_like of int, shape (N,), optional
        Lane i runs ``params[which[i]]``: several designs in one batch. Lanes
        of loops with the same structure (guards, damping regimes) advance
        together, each with its own coefficients.
    until_bounce : bool
        End a lane at its first bounce (termination ``bounced``): for
        verdicts only, since such a lane's counts and final state stop there.

    Returns
    -------
    BatchResult
        Lane i equals ``verdict(params, x0[i], q0[i], ...)`` on verdicts,
        counts and mode, and its final state to rounding (with
        ``until_bounce``, on the verdict).
    """
    x0 = np.asarray(x0, dtype=float).reshape(-1, 2)
    N = x0.shape[0]
    q0 = np.broadcast_to(np.asarray(q0, dtype=int), (N,)).copy()
    if which is None:
        loops, stops, which = [params], [stop], np.zeros(N, dtype=int)
    else:
        loops = list(params)
        stops = list(stop) if isinstance(stop, (list, tuple)) else [stop] * len(loops)
        which = np.broadcast_to(np.asarray(which, dtype=int), (N,)).copy()
        if len(stops) != len(loops):
            raise ValueError(f"{len(loops)} loops but {len(stops)} stops")
        if N and (which.min() < 0 or which.max() >= len(loops)):
            raise ValueError(f"which must index the {len(loops)} loops")
        if len(loops) > 1 and not isinstance(contact, str):
            raise ValueError("several loops take a contact model by name")
    models = [as_contact_model(contact, p) for p in loops]
    laws = [switching_law(law, p) for p in loops]  # ValueError names the registered laws
    t_max = np.asarray(t_max, dtype=float)
    t_max = float(t_max) if t_max.ndim == 0 else np.broadcast_to(t_max, (N,)).copy()
    j_max = int(j_max)
    res = dict(
        bounces=np.zeros(N, dtype=int), jumps=np.zeros(N, dtype=int), contacts=np.zeros(N, dtype=int),
        releases=np.zeros(N, dtype=int), pieces=np.zeros(N, dtype=int), x1=x0[:, 0].copy(), x2=x0[:, 1].copy(),
        q=q0.copy(), term=np.zeros(N, dtype=int), impact=np.full(N, np.nan), scalar=np.zeros(N, dtype=bool),
        switch=np.full((N, 2), np.nan), contact=np.zeros(N, dtype=bool), last_x0=x0.copy(), last_t0=np.zeros(N),
    )  # fmt: skip
    scalar_lanes: list[np.ndarray] = []
    groups: dict = {}
    for k, (p, sw, model) in enumerate(zip(loops, laws, models)):
        mine = np.nonzero(which == k)[0]
        if mine.size == 0:
            continue
        batchable = (
            type(sw).settle_many is not SwitchingLaw.settle_many
            and type(model) in _MODELS
            and p.u_max == math.inf
            and set(np.unique(q0[mine])) <= set(sw.modes)
        )
        if not batchable:
            scalar_lanes.append(mine)
            continue
        tab = _table(p, law, model, contact)
        groups.setdefault(tab.signature(), []).append((k, tab, mine))
    for members in groups.values():
        lanes = np.concatenate([mine for _, _, mine in members])
        if len(members) == 1:
            k, tab, _ = members[0]
            st = stops[k]
            stop_data = None if st is None else (st.P[0, 0], st.P[0, 1], st.P[1, 1], st.x1_F, st.r)
        else:
            local = np.concatenate(
                [np.full(mine.size, i) for i, (_, _, mine) in enumerate(members)]
            )
            tab = _stacked([t for _, t, _ in members], local)
            sts = [stops[k] for k, _, _ in members]
            stop_data = None
            if any(st is not None for st in sts):
                cols = [
                    (st.P[0, 0], st.P[0, 1], st.P[1, 1], st.x1_F, st.r)
                    if st is not None
                    else (0.0, 0.0, 0.0, 0.0, math.nan)
                    for st in sts
                ]
                stop_data = tuple(np.array([c[i] for c in cols])[local] for i in range(5))
        t_end = t_max[lanes] if np.ndim(t_max) else t_max
        out = _batch_loop(tab, x0[lanes], q0[lanes], t_end, j_max, stop_data, until_bounce)
        for name, v in out.items():
            res[name][lanes] = v
    redo = np.nonzero(res["scalar"])[0]
    scalar_lanes.append(redo)
    for lanes in scalar_lanes:
        _scalar_fill(res, lanes, loops, which, x0, q0, law, models, t_max, j_max, stops)
    return _freeze(res)


def _freeze(res: dict) -> BatchResult:
    return BatchResult(
        bounced=res["bounces"] > 0, bounces=res["bounces"], jumps=res["jumps"], contacts=res["contacts"],
        releases=res["releases"], pieces=res["pieces"], final_x=np.column_stack([res["x1"], res["x2"]]),
        final_q=res["q"], termination=res["term"], impact=res["impact"], scalar=res["scalar"],
        first_switch=res["switch"], final_contact=res["contact"], last_x0=res["last_x0"], last_t0=res["last_t0"],
    )  # fmt: skip


def _lyapunov(stop: tuple, lanes, x1, x2):
    """V_F per lane, the arithmetic of :func:`~hybridforce.core.model.lyapunov_value`, with P_f and x1_F per lane."""
    p00, p01, p11, x1_F, _ = (_pick(v, lanes) for v in stop)
    z1 = x1 - x1_F
    return p00 * z1 * z1 + 2.0 * p01 * z1 * x2 + p11 * x2 * x2


def _batch_loop(tab: _Table, x0, q0, t_max, j_max, stop, until_bounce: bool) -> dict:
    """The rounds of the loop over all lanes; lanes it cannot decide are marked ``scalar``.

    ``stop`` is None or (P11, P12, P22, x1_F, r), numbers or arrays over
    the lanes (r = NaN: no stop for that lane).
    """
    model, sw = tab.model, tab.sw
    N = x0.shape[0]
    every = np.arange(N)
    x1, x2 = x0[:, 0].copy(), x0[:, 1].copy()
    q = q0.copy()
    # the start: classify (side, contact) as ContactModel.classify, with accel = kappa - f_c (no mass)
    kc, bc = _pick(tab.kc, every), _pick(tab.bc, every)
    fa = kc * x1 + bc * x2
    acc = np.empty(N)
    for qq in sw.modes:
        m = q == qq
        if not tab.multi:
            if m.any():
                acc[m] = tab.ctrl[qq](x1[m], x2[m], fa[m]) - fa[m]
            continue
        for i, t in enumerate(tab.tabs):
            mi = m & (tab.which == i)
            if mi.any():
                acc[mi] = t.ctrl[qq](x1[mi], x2[mi], fa[mi]) - fa[mi]
    side = np.where(x1 != 0.0, x1 > 0.0, np.where(x2 != 0.0, x2 > 0.0, acc >= 0.0))
    if isinstance(model, Unilateral):
        contact = side & np.where(fa != 0.0, fa > 0.0, kc * x2 + bc * acc >= 0.0)
    else:
        contact = side.copy()
    touched = side & contact
    fc = _force(tab, every, x1, x2, contact)
    qn, _, _ = _settle(tab, every, q, x1, x2, fc, side, True)
    j = (qn != q).astype(int)
    switch = np.full((N, 2), np.nan)  # the state at the first jump to q = 1
    up = (qn != q) & (qn == 1)
    switch[up, 0], switch[up, 1] = x1[up], x2[up]
    q = qn
    last_x0, last_t0 = x0.copy(), np.zeros(N)
    t = np.zeros(N)
    on = np.full(N, -1)  # the guard of the event just applied (-1: none)
    exact = np.ones(N, dtype=bool)  # the state is the input, bit for bit
    bounces = np.zeros(N, dtype=int)
    contacts = np.zeros(N, dtype=int)
    releases = np.zeros(N, dtype=int)
    pieces = np.zeros(N, dtype=int)
    impact = np.full(N, np.nan)
    term = np.full(N, _T_MAX)
    scalar = np.zeros(N, dtype=bool)
    active = np.ones(N, dtype=bool)
    n1g, n2g, og = tab.g_n1, tab.g_n2, tab.g_o
    for rnd in range(MAX_ROUNDS + 1):
        act = np.nonzero(active)[0]
        if act.size == 0:
            break
        if rnd == MAX_ROUNDS:  # still running (chattering): the reference finishes them
            scalar[act] = True
            active[act] = False
            break
        jm = j[act] >= j_max
        if jm.any():
            term[act[jm]] = _J_MAX
            active[act[jm]] = False
            act = act[~jm]
        if stop is not None and act.size:
            a1, a2 = x1[act], x2[act]
            v = _lyapunov(stop, act, a1, a2)
            r = _pick(stop[4], act)
            cand = (q[act] == 1) & contact[act]
            near = cand & ~exact[act] & (np.abs(v - r) <= TINY * np.abs(r))
            scalar[act[near]] = True
            st = cand & (v <= r)
            term[act[st]] = _SETTLED
            active[act[st | near]] = False
            act = act[~(st | near)]
        if act.size == 0:
            continue
        tau = np.full(act.size, np.nan)
        hit = np.full(act.size, -1)
        unsure = np.zeros(act.size, dtype=bool)
        xa1, xa2 = x1[act], x2[act]
        qa, sa, ca, oa, ea = q[act], side[act], contact[act], on[act], exact[act]
        T = (t_max[act] if np.ndim(t_max) else t_max) - t[act]
        for key, gids in tab.config.items():
            cq, cside, ccont = key
            here = np.nonzero((qa == cq) & (sa == cside) & (ca == ccont))[0]
            for m, f in tab.split((cq, ccont), act, here):
                lanes = act[m]
                y1, y2, ee, om = xa1[m], xa2[m], ea[m], oa[m]
                # _at_once: x on the guard's line (or on the reversed guard of the last event) and the flow enters
                at = np.full(m.size, -1)
                acc_f = -f.k * y1 - f.d * y2 + f.u
                for gid in gids:
                    n1, n2, o = (_pick(v[gid], lanes) for v in (n1g, n2g, og))
                    val = n1 * y1 + n2 * y2 + o
                    vmag = np.abs(n1 * y1) + np.abs(n2 * y2) + np.abs(o)
                    rev = tab.rev[gid, om + 1]
                    g1 = n1 * y2 + n2 * acc_f
                    g2 = n1 * acc_f + n2 * (-f.k * y2 - f.d * acc_f)
                    enters = np.where(g1 != 0.0, g1 > 0.0, g2 > 0.0)
                    cond = ((val == 0.0) | rev) & enters & (at < 0)
                    free = at < 0
                    # rounding: a value zero to rounding, or a tangential flow on the line
                    g1mag = np.abs(n1 * y2) + np.abs(n2) * (
                        np.abs(f.k * y1) + np.abs(f.d * y2) + np.abs(f.u)
                    )
                    shaky = (
                        ~ee
                        & free
                        & (
                            ((val != 0.0) & ~rev & (np.abs(val) <= TINY * vmag))
                            | (((val == 0.0) | rev) & (np.abs(g1) <= TINY * g1mag))
                        )
                    )
                    unsure[m[shaky]] = True
                    at = np.where(cond, gid, at)
                got = at >= 0
                tau[m[got]] = 0.0
                hit[m[got]] = at[got]
                rest = np.nonzero(~got)[0]
                if rest.size == 0:
                    continue
                mr = m[rest]
                lr = act[mr]
                fr = f.take(rest) if tab.multi else f
                r1, r2, er, onr = y1[rest], y2[rest], ee[rest], om[rest]
                tt = T[mr].copy()
                hh = np.full(rest.size, -1)
                for gid in gids:
                    # the scalar code skips the at-t=0 rounding check on the guard just fired
                    # and on its reverse: the event put the state on that line
                    ex = er | tab.rev[gid, onr + 1] | (onr == gid)
                    n1, n2, o = (_pick(v[gid], lr) for v in (n1g, n2g, og))
                    r, bad = first_up_roots(fr, r1, r2, n1, n2, o, tt, ex)
                    found = ~np.isnan(r)
                    take = found & ((r < tt) | (hh < 0))
                    tie = found & (hh >= 0) & (np.abs(r - tt) <= TINY * np.abs(tt))
                    unsure[mr[bad | tie]] = True
                    tt = np.where(take, r, tt)
                    hh = np.where(take, gid, hh)
                tau[mr] = tt
                hit[mr] = hh
        unsure |= np.isnan(tau)  # a lane no piece of the table took: never guessed
        scalar[act[unsure]] = True
        active[act[unsure]] = False
        keep = ~unsure
        act, tau, hit = act[keep], tau[keep], hit[keep]
        if act.size == 0:
            continue
        # flow every lane over its piece
        qa, ca = q[act], contact[act]
        nx1, nx2 = x1[act].copy(), x2[act].copy()
        for cq, ccont in tab.flows:
            here = np.nonzero((qa == cq) & (ca == ccont) & (tau > 0.0))[0]
            for m, f in tab.split((cq, ccont), act, here):
                nx1[m], nx2[m] = lane_states(f, x1[act[m]], x2[act[m]], tau[m])
        moved = tau > 0.0
        exact[act[moved]] = False
        last_x0[act, 0], last_x0[act, 1], last_t0[act] = x1[act], x2[act], t[act]
        pieces[act] += 1
        t[act] += tau
        x1[act], x2[act] = nx1, nx2
        on[act] = hit
        bad = ~(np.isfinite(nx1) & np.isfinite(nx2))
        term[act[bad]] = _NON_FINITE
        none = ~bad & (hit < 0)
        term[act[none]] = _T_MAX
        active[act[bad | none]] = False
        ev = ~bad & ~none
        act, hit = act[ev], hit[ev]
        if act.size == 0:
            continue
        jmp = tab.g_jump[hit]
        ja, jq = act[jmp], tab.g_q[hit[jmp]]
        j[ja] += 1
        q[ja] = jq
        up = ja[(jq == 1) & np.isnan(switch[ja, 0])]
        switch[up, 0], switch[up, 1] = x1[up], x2[up]
        reg = ~jmp
        ra, rh = act[reg], hit[reg]
        if ra.size == 0:
            continue
        was_side = side[ra].copy()
        side[ra] = tab.g_side[rh]
        contact[ra] = tab.g_contact[rh]
        bnc = was_side & ~side[ra] & touched[ra]
        bounces[ra[bnc]] += 1
        if until_bounce and bnc.any():  # the verdict is known: the lane ends here
            term[ra[bnc]] = _BOUNCED
            active[ra[bnc]] = False
        kc = tab.g_kind_contact[rh]
        contacts[ra[kc]] += 1
        releases[ra[tab.g_kind_release[rh]]] += 1
        first_impact = kc & ~was_side & np.isnan(impact[ra])
        impact[ra[first_impact]] = x2[ra[first_impact]]
        touched[ra[kc]] = True
        fc = _force(tab, ra, x1[ra], x2[ra], contact[ra])
        qn, margin, scale = _settle(tab, ra, q[ra], x1[ra], x2[ra], fc, side[ra], False)
        shaky = ~exact[ra] & (np.abs(margin) <= TINY * scale)
        scalar[ra[shaky]] = True
        active[ra[shaky]] = False
        jumped = qn != q[ra]
        j[ra[jumped]] += 1
        up = ra[jumped & (qn == 1)]
        up = up[np.isnan(switch[up, 0])]
        switch[up, 0], switch[up, 1] = x1[up], x2[up]
        q[ra] = qn
    return dict(
        bounces=bounces, jumps=j, contacts=contacts, releases=releases, pieces=pieces, x1=x1, x2=x2, q=q,
        term=term, impact=impact, scalar=scalar, contact=contact, switch=switch, last_x0=last_x0,
        last_t0=last_t0,
    )  # fmt: skip


# ---------------------------------------------------------------------------
# Certified sets for arrays of starts
