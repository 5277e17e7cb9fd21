"""Table I: the design and the no-bounce frontiers, swept over the stiffness k_c.

Each row is a design (Section V) for one k_c, and four frontier searches
(method.md §6): the certified start (free flight reaching the surface at x2*),
and the simulated no-bounce frontier for H_cl and for the discontinuous law.
Rows are independent, so chunks of rows run on any executor
(:mod:`hybridforce.studies.executors`: ``jobs > 1`` processes, or Dask); a row's
numbers never depend on where it ran.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from hybridforce import paper
from hybridforce.config.model import Config, ControllerSpec, Environment, Setpoint
from hybridforce.simulation.driver import simulate
from hybridforce.studies.executors import chunk_ranges, using
from hybridforce.studies.frontier import (
    bounce_runs,
    bounce_test,
    frontier,
    frontier_batch,
    frontiers,
    sampled_bounce_test,
)
from hybridforce.synthesis.certify import certified_distance
from hybridforce.synthesis.design import design

__all__ = [
    "DEVIATION_MARK",
    "FIG8_K_C",
    "fig8_stiffnesses",
    "LAWS",
    "Row",
    "RowSpec",
    "SweepOptions",
    "compute_row",
    "compute_rows",
    "parse_kc",
    "row_specs",
    "run_sweep_trajectories",
    "series_125",
    "sweep",
]

DEVIATION_MARK = 0.05


@dataclass(frozen=True)
class SweepOptions:
    """Everything a row needs besides k_c (units: N s/mm, N, rad/s, mm, s)."""

    b_c: float = 0.3
    f_c_d: float = 5.0
    k_p: float = 2.0
    k_d: float = 0.5
    force_bandwidth: float = 20.0
    paper_k_f: bool = True
    printed_k_f: bool = False
    contact: str = "kelvin-voigt"
    bounce: str = "x1"
    search_range: float = 100.0
    t_max: float = 10.0
    integrator: str = "exact"
    rate: float = 1000.0
    #: A fixed controller (k_p, k_d, k_f, x1_d, gamma1, gamma2) run on every row (``--design``).
    fixed: tuple[float, float, float, float, float, float] | None = None


@dataclass(frozen=True)
class RowSpec:
    """What a row is before its design: k_c (N/mm), k_f, where k_f came from, and the paper's row."""

    k_c: float
    k_f: float
    k_f_source: str
    paper: paper.TableRow | None


@dataclass(frozen=True)
class Row:
    """One row of the regenerated Table I. Frontier values are starts x1^0 < 0 (mm)."""

    k_c: float
    b_c: float
    f_c_d: float
    k_f: float
    k_f_source: str
    k_p: float
    k_d: float
    x1_d: float
    x2_star: float
    gamma1: float
    gamma2: float
    design_ok: bool
    hcl_certified: float
    hcl_simulated: float
    hcl_first_bounce: float | None
    disc_simulated: float
    disc_first_bounce: float | None
    runs: int
    paper: dict | None = None
    deviation: dict = field(default_factory=dict)
    fixed: dict | None = None

    @property
    def failed(self) -> bool:
        """The row's design fails a check: ``hforce sweep`` exits 1."""
        return not self.design_ok

    def to_dict(self) -> dict:
        return {
            "k_c": self.k_c, "b_c": self.b_c, "f_c_d": self.f_c_d, "k_f": self.k_f, "k_f_source": self.k_f_source,
            "k_p": self.k_p, "k_d": self.k_d, "x1_d": self.x1_d, "x2_star": self.x2_star,
            "gamma1": self.gamma1, "gamma2": self.gamma2, "design_ok": self.design_ok,
            "hcl_certified": self.hcl_certified, "hcl_simulated": self.hcl_simulated,
            "hcl_first_bounce": self.hcl_first_bounce, "disc_simulated": self.disc_simulated,
            "disc_first_bounce": self.disc_first_bounce, "runs": self.runs,
            "paper": self.paper, "deviation": self.deviation, "fixed": self.fixed,
        }  # fmt: skip


def series_125(lo: float, hi: float) -> list[float]:
    """The 1-2-5 series inside [lo, hi]: 1..500 -> 1, 2, 5, 10, ..., 500.

    Parameters
    ----------
    lo, hi : float
        The bounds, 0 < lo <= hi (each widened by a relative 1e-12).

    Returns
    -------
    list of float
        The values m 10^e (m = 1, 2, 5) in [lo, hi], ascending; empty when
        there is none.
    """
    out = []
    e = math.floor(math.log10(lo)) - 1
    while True:
        for m in (1.0, 2.0, 5.0):
            v = float(f"{m}e{e}")
            if v > hi * (1 + 1e-12):
                return out
            if v >= lo * (1 - 1e-12):
                out.append(v)
        e += 1


def parse_kc(text: str, points: int | None = None) -> list[float]:
    """Parse ``--kc``: a list ``1,5,10`` or a range ``A..B`` (1-2-5 series, or N log-spaced).

    Raises ValueError with a one-line reason for a reversed or empty range,
    or a non-positive or non-numeric value.

    Parameters
    ----------
    text : str
        The option's text: ``A,B,...`` or ``A..B`` (N/mm).
    points : int or None
        ``--points``: N log-spaced values over a range A..B (N >= 1; A alone
        for N = 1); None for the 1-2-5 series. Only with a range.

    Returns
    -------
    list of float
        The stiffnesses (N/mm), positive and finite, in the order given
        (ascending for a range).

    Raises
    ------
    ValueError
        As above, or ``points`` given with a list, or ``points`` < 1.
    """
    text = text.strip()
    if ".." in text:
        a, _, b = text.partition("..")
        try:
            lo, hi = float(a), float(b)
        except ValueError:
            raise ValueError(f"expected a range A..B of numbers, found {text!r}") from None
        if not (lo > 0 and hi > 0 and math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"expected positive stiffnesses, found {text!r}")
        if lo > hi:
            raise ValueError(f"expected A <= B in the range A..B, found {text!r} (reversed)")
        if points is not None:
            if points < 1:
                raise ValueError(f"expected --points >= 1, found {points}")
            vals = [lo] if points == 1 else [float(v) for v in np.geomspace(lo, hi, points)]
        else:
            vals = series_125(lo, hi)
        if not vals:
            raise ValueError(
                f"the range {text!r} holds no value of the 1-2-5 series; give --points N"
            )
        return vals
    if points is not None:
        raise ValueError("--points needs a range A..B for --kc")
    vals = []
    for part in text.split(","):
        try:
            v = float(part)
        except ValueError:
            raise ValueError(f"expected a number in --kc, found {part.strip()!r}") from None
        if not (v > 0 and math.isfinite(v)):
            raise ValueError(f"expected positive stiffnesses in --kc, found {part.strip()!r}")
        vals.append(v)
    if not vals:
        raise ValueError("expected at least one stiffness in --kc")
    return vals


def row_specs(k_cs: Sequence[float], opts: SweepOptions) -> list[RowSpec]:
    """k_f for each row: Table I's column where the row is the paper's, else omega^2/k_c.

    Parameters
    ----------
    k_cs : sequence of float
        The stiffnesses (N/mm).
    opts : SweepOptions
        Its b_c, f_c_d, k_p, k_d decide whether the rows are Table I's (the
        paper's constants, k_p = 2, k_d = 0.5); ``paper_k_f`` whether a paper
        row takes Table I's k_f, ``printed_k_f`` whether the printed value
        (with its misprint) rather than the text's; ``force_bandwidth`` is
        omega (rad/s) of omega^2/k_c.

    Returns
    -------
    list of RowSpec
        One per stiffness, in order; ``paper`` is the paper's row when the
        constants are Table I's and k_c is one of its rows, else None.
    """
    same_table = (
        opts.b_c == paper.TABLE_I_CONSTANTS["b_c"]
        and opts.f_c_d == paper.TABLE_I_CONSTANTS["f_c_d"]
        and opts.k_p == 2.0
        and opts.k_d == 0.5
    )
    out = []
    for k_c in k_cs:
        pr = paper.table_row(k_c)
        if pr is not None and same_table and opts.paper_k_f:
            kf = pr.k_f_printed if opts.printed_k_f else pr.k_f
            src = (
                "Table I (printed)"
                if opts.printed_k_f or kf == pr.k_f_printed
                else "text (Table I misprint 16)"
            )
            out.append(RowSpec(k_c, kf, src, pr))
        else:
            out.append(
                RowSpec(
                    k_c,
                    opts.force_bandwidth**2 / k_c,
                    f"omega^2/k_c, omega = {opts.force_bandwidth:g}",
                    pr if same_table else None,
                )
            )
    return out


def _dev(value: float | None, printed: float | None) -> float | None:
    if value is None or printed is None or printed == 0:
        return None
    return (value - printed) / abs(printed)


#: The laws of Table I's simulated columns: H_cl and the discontinuous law.
LAWS = ("hybrid", "disc")


def compute_row(spec: RowSpec, opts: SweepOptions) -> Row:
    """Design one row and search its frontiers: :func:`compute_rows` of one row.

    Parameters
    ----------
    spec : RowSpec
        The row (k_c, k_f, the paper's row).
    opts : SweepOptions
        Everything else the row needs.

    Returns
    -------
    Row
        The row of Table I.
    """
    return compute_rows([spec], opts)[0]


def compute_rows(specs: Sequence[RowSpec], opts: SweepOptions) -> list[Row]:
    """Design the rows and search their frontiers.

    With the exact integrator and the paper's bounce definition, the
    frontier scans of all the rows and both laws run together on the
    batched engine, and each bracket is refined by a few aimed runs
    (:func:`hybridforce.studies.frontier.frontiers`, the results of
    :func:`~hybridforce.studies.frontier.frontier` with
    :func:`~hybridforce.studies.frontier.bounce_runs` bit for bit); otherwise row by
    row, by bisection.

    Parameters
    ----------
    specs : sequence of RowSpec
        The rows (:func:`row_specs`).
    opts : SweepOptions
        Everything else the rows need (integrator, bounce definition, contact,
        t_max, search range, ...).

    Returns
    -------
    list of Row
        The rows of Table I, in the order of ``specs``.
    """
    designed = [_designed(spec, opts) for spec in specs]
    if opts.integrator == "exact" and opts.bounce == "x1":
        found = frontiers(
            [(d, law, scale) for d, _, scale in designed for law in LAWS],
            opts.contact, opts.t_max, opts.search_range,
        )  # fmt: skip
        frs = [dict(zip(LAWS, found[2 * i : 2 * i + 2])) for i in range(len(specs))]
    else:
        frs = [_row_frontiers(d, scale, opts) for d, _, scale in designed]
    return [_row(spec, opts, *dd, fr) for spec, dd, fr in zip(specs, designed, frs)]


def _designed(spec: RowSpec, opts: SweepOptions):
    """A row's design, its certified distance, and the scale of its frontier scans."""
    cfg = Config(
        Environment(spec.k_c, opts.b_c),
        Setpoint(opts.f_c_d),
        ControllerSpec(k_p=opts.k_p, k_d=opts.k_d, k_f=spec.k_f),
        source=f"sweep k_c={spec.k_c:g}",
    )
    d = design(cfg)
    dc = certified_distance(
        d.loop_params(), d.x2_star
    ).distance  # inf when every start from rest is certified
    return d, dc, (dc if math.isfinite(dc) else opts.search_range)


def _row_frontiers(d, scale: float, opts: SweepOptions) -> dict:
    """One row's frontier searches, law by law (the ``force`` bounce, or a sampled integrator)."""
    fr = {}
    for law in LAWS:
        if opts.integrator == "exact":
            test = bounce_test(d, law, opts.contact, opts.t_max, opts.bounce)
            fr[law] = frontier(test, scale, opts.search_range)
        else:
            test = sampled_bounce_test(
                d,
                law,
                opts.rate,
                "euler" if opts.integrator == "euler" else "exact",
                opts.t_max,
                opts.bounce,
            )
            fr[law] = frontier_batch(test, scale, opts.search_range)
    return fr


def _row(spec: RowSpec, opts: SweepOptions, d, dc: float, scale: float, fr: dict) -> Row:
    """The row of Table I from its design and frontiers."""
    neg = lambda v: None if v is None else -v  # noqa: E731
    pr = spec.paper
    pdict = None
    dev = {}
    if pr is not None:
        pdict = {
            "x1_d": pr.x1_d,
            "x2_star": pr.x2_star,
            "k_f": pr.k_f_printed,
            "hcl": pr.hcl,
            "disc": pr.disc,
        }
        dev = {
            "x1_d": _dev(d.x1_d, pr.x1_d),
            "x2_star": _dev(d.x2_star, pr.x2_star),
            "hcl_certified": _dev(-dc, pr.hcl),
            "hcl_simulated": _dev(-fr["hybrid"].clean, pr.hcl),
            "disc_simulated": _dev(-fr["disc"].clean, pr.disc),
        }
    fixed = None if opts.fixed is None else _fixed_row(spec.k_c, opts)
    return Row(
        fixed=fixed,
        k_c=spec.k_c, b_c=opts.b_c, f_c_d=opts.f_c_d, k_f=spec.k_f, k_f_source=spec.k_f_source, k_p=opts.k_p, k_d=opts.k_d,
        x1_d=d.x1_d, x2_star=d.x2_star, gamma1=d.gamma1, gamma2=d.gamma2, design_ok=d.ok, hcl_certified=-dc,
        hcl_simulated=-fr["hybrid"].clean, hcl_first_bounce=neg(fr["hybrid"].first_bounce),
        disc_simulated=-fr["disc"].clean, disc_first_bounce=neg(fr["disc"].first_bounce),
        runs=fr["hybrid"].runs + fr["disc"].runs, paper=pdict, deviation=dev,
    )  # fmt: skip


def _fixed_row(k_c: float, opts: SweepOptions) -> dict:
    """One fixed controller on the surface k_c: its checks, certified and simulated frontiers (mm).

    The controller is the ``--design`` file's; the surface keeps a P_f of
    its own (the default rule of :func:`hybridforce.synthesis.design.design`).
    """
    k_p, k_d, k_f, x1_d, g1, g2 = opts.fixed
    cfg = Config(
        Environment(k_c, opts.b_c),
        Setpoint(opts.f_c_d),
        ControllerSpec(k_p=k_p, k_d=k_d, k_f=k_f, x1_d=x1_d, gamma1=g1, gamma2=g2),
        source=f"sweep --design, k_c={k_c:g}",
    )
    d = design(cfg)
    failed = [c.name for c in d.checks if not c.passed]
    cert = None
    if d.ok:
        dc = certified_distance(d.loop_params(), d.x2_star).distance
        cert = -dc
    test = bounce_test(d, "hybrid", opts.contact, opts.t_max, opts.bounce)
    scale = -cert if cert is not None and math.isfinite(cert) else opts.search_range
    run_at = bounce_runs(d, "hybrid", opts.contact, opts.t_max) if opts.bounce == "x1" else None
    fr = frontier(test, scale, opts.search_range, run_at=run_at)
    return {
        "design_ok": d.ok, "failed_checks": failed, "x2_star": d.x2_star if d.ok else None,
        "hcl_certified": cert, "hcl_simulated": -fr.clean,
        "hcl_first_bounce": None if fr.first_bounce is None else -fr.first_bounce,
    }  # fmt: skip


#: Estimated cost (s) of one row, for chunk sizes only: exact frontiers, and sampled ones per sample.
_ROW_COST = 0.015
_ROW_SAMPLE_COST = 0.6e-3


def _rows_job(args) -> list[Row]:
    """One chunk of rows (a task of the executor)."""
    specs, opts = args
    return compute_rows(specs, opts)


def sweep(
    k_cs: Sequence[float],
    opts: SweepOptions = SweepOptions(),
    jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
    executor=None,
) -> list[Row]:
    """Regenerate Table I for the stiffnesses ``k_cs``.

    Parameters
    ----------
    k_cs : sequence of float
        Stiffnesses (N/mm).
    opts : SweepOptions
    jobs : int
        Worker processes; the rows are identical for every value.
    progress : callable, optional
        Called as progress(done, total) (in rows) as chunks of rows complete.
    executor : Executor, optional
        Where the chunks of rows run (:mod:`hybridforce.studies.executors`); wins over ``jobs``.

    Returns
    -------
    list of Row, in the order of ``k_cs``.
    """
    specs = row_specs(k_cs, opts)
    cost = _ROW_COST
    if opts.integrator != "exact":
        cost = _ROW_SAMPLE_COST * opts.t_max * opts.rate
    parts = chunk_ranges(len(specs), cost)
    with using(executor, jobs) as ex:
        done = ex.map(
            _rows_job, [(specs[a:b], opts) for a, b in parts], progress, [b - a for a, b in parts]
        )
    return [r for chunk in done for r in chunk]


#: The stiffnesses of the paper's Fig. 8 (N/mm).
FIG8_K_C = (5.0, 10.0, 25.0, 50.0)


def fig8_stiffnesses(rows: Sequence[Row]) -> list[float]:
    """The stiffnesses Fig. 8 draws for a sweep: up to four, spread over the sweep's own range.

    Parameters
    ----------
    rows : sequence of Row
        The sweep's rows (in the order run).

    Returns
    -------
    list of float
        Every row's k_c when there are at most four; else the first, the last
        and the two rows nearest the geometric thirds between them. Without
        rows, the paper's 5, 10, 25, 50 N/mm.
    """
    k = sorted({r.k_c for r in rows})
    if not k:
        return list(FIG8_K_C)
    if len(k) <= 4:
        return k
    lo, hi = math.log(k[0]), math.log(k[-1])
    picks = []
    for f in (0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0):
        target = lo + f * (hi - lo)
        best = min(k, key=lambda v: abs(math.log(v) - target))
        if best not in picks:
            picks.append(best)
    return picks


def run_sweep_trajectories(
    rows: Sequence[Row] = (), x0: tuple[float, float] | None = None, opts: SweepOptions = SweepOptions(),
    k_cs: Sequence[float] | None = None,
):  # fmt: skip
    """Fig. 8: one H_cl trajectory per stiffness, from a start its design certifies.

    The stiffnesses are :func:`fig8_stiffnesses` of the rows (the paper's
    5, 10, 25, 50 N/mm without rows). Each gets its Section V design with
    k_f = omega^2 / k_c, as the sweep's rows do; with ``opts.fixed`` (``sweep
    --design``) every stiffness runs that one fixed controller instead. The
    start is (-0.9 d_cert, 0), inside K0, unless ``x0`` is given (or the
    design certifies no start: then (-1, 0)).

    Parameters
    ----------
    rows : sequence of Row
        The sweep's rows; they choose the stiffnesses drawn.
    x0 : (float, float), optional
        One start for every run instead of the certified ones.
    opts : SweepOptions
        b_c, f_c_d, gains, the fixed controller, contact and run length.
    k_cs : sequence of float, optional
        The stiffnesses drawn, instead of the rows' choice.

    Returns
    -------
    dict
        {label: (SimulationResult, Design)}.
    """
    k_cs = list(k_cs) if k_cs is not None else fig8_stiffnesses(rows)
    out = {}
    for spec in row_specs(k_cs, opts):
        if opts.fixed is not None:
            k_p, k_d, k_f, x1_d, g1, g2 = opts.fixed
            controller = ControllerSpec(k_p=k_p, k_d=k_d, k_f=k_f, x1_d=x1_d, gamma1=g1, gamma2=g2)
        else:
            controller = ControllerSpec(k_p=opts.k_p, k_d=opts.k_d, k_f=spec.k_f)
        d = design(Config(Environment(spec.k_c, opts.b_c), Setpoint(opts.f_c_d), controller))
        start = x0
        if start is None:
            dc = certified_distance(d.loop_params(), d.x2_star).distance if d.ok else 1.0
            start = (-0.9 * (dc if math.isfinite(dc) else 1.0), 0.0)
        tag = "" if d.ok else ", design fails"
        out[f"k_c = {spec.k_c:g} N/mm, from x1 = {start[0]:.3g} mm{tag}"] = (
            simulate(d.loop_params(), start, 0, contact=opts.contact, t_max=opts.t_max),
            d,
        )
    return out
