"""Verify a box of surfaces: one controller checked on a grid and on random surfaces of the box.

:func:`verify_box` is ``hforce verify`` on a file whose environment is a box
(``k_c: [lo, hi]``): every design check on every surface of a
:func:`~hybridforce.synthesis.robust.grid_surfaces` grid plus random ones, and
the simulation evidence of :mod:`hybridforce.studies.evidence` on each, with
the robot's when the file has one. The synthesis of that controller is
:func:`hybridforce.synthesis.robust.robust_design`; this module only checks it.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from hybridforce.config.model import Config
from hybridforce.studies.evidence import impact_checks, k0_check
from hybridforce.studies.executors import chunk_ranges, using
from hybridforce.studies.robotcheck import check_work, robot_cases, robot_evidence
from hybridforce.synthesis.checks import Check
from hybridforce.synthesis.design import design
from hybridforce.synthesis.robust import (
    GRID,
    RobustDesign,
    config_at,
    coverage,
    design_at,
    grid_surfaces,
    robust_design,
)

__all__ = ["verify_box"]


#: Estimated cost (s) of one surface of verify_box per evidence run, for chunk sizes only.
_SURFACE_COST = 0.5e-3
#: Starts and impacts each surface runs on the robot's loop.
_ROBOT_RUNS = 5


def _surfaces(args) -> list[tuple[float, list[Check]]]:
    """One chunk of surfaces of :func:`verify_box`: (x2*, checks) of each (a task of the executor)."""
    cfg, r, fixed, surfaces, impacts, starts, t_max, tol, law = args
    out = []
    for k, b in surfaces:
        d = design(config_at(cfg, k, b)) if fixed else design_at(cfg, r, k, b)
        checks = list(d.checks)
        if d.ok:
            checks += impact_checks(d, impacts, t_max, tol, law)[0]
            checks += k0_check(d, starts, t_max, tol, law)[0]
            if not d.robot.ideal:
                checks += robot_evidence(d, law=law, n=_ROBOT_RUNS)[0]
        out.append((d.x2_star, checks))
    return out


def verify_box(
    cfg: Config,
    *,
    n: int = GRID,
    random: int = 10,
    seed: int = 0,
    impacts: int = 21,
    starts: int = 21,
    t_max: float = 20.0,
    tol: float = 1e-3,
    law: str = "hybrid",
    progress=None,
    executor=None,
) -> RobustDesign:
    """Check a controller against every surface of a box: design checks and simulation.

    The controller is the file's: as given when it fixes k_f, x1_d, gamma1
    and gamma2 (each surface then takes the default P_f rule), otherwise
    completed by :func:`robust_design`. Every surface of the N x N grid and ``random``
    surfaces drawn log-uniformly in the box (seeded) gets its own P_f
    (:func:`design_at`), the checks of Section V, and the simulation checks
    of :func:`hybridforce.studies.verify.verify` (certified impacts and starts, exact),
    plus the robot's when the file describes one. Each check reports its
    coverage and its worst surface.

    Parameters
    ----------
    cfg : Config
        A configuration with a box.
    n : int
        Grid surfaces per axis.
    random : int
        Random surfaces inside the box.
    seed : int
        Seed of the random surfaces.
    impacts, starts : int
        Impact velocities and starts simulated per surface.
    t_max : float
        Length of each run (s).
    tol : float
        Force tolerance, relative to f_c_d.
    law : str
        The switching law simulated.
    progress : callable, optional
        ``progress(done, total)`` over the surfaces, as chunks of them complete.
    executor : Executor, optional
        Where the chunks of surfaces go (:mod:`hybridforce.studies.executors`;
        default: this process); the robust design itself runs here.

    Returns
    -------
    RobustDesign
        With the checks over every surface tried.
    """
    ctl = cfg.controller
    fixed = all(getattr(ctl, k) is not None for k in ("k_f", "x1_d", "gamma1", "gamma2"))
    if fixed:  # the file's controller, as given: each surface with the default P_f rule
        keys = {k: getattr(ctl, k) for k in ("k_p", "k_d", "k_f", "x1_d", "gamma1", "gamma2")}
        r = RobustDesign(
            cfg.box, n, "the file's controller, checked on every surface (P_f by the default rule)",
            keys, None, (), source=cfg.source,
        )  # fmt: skip
    else:
        r = robust_design(cfg, n)
        if r.controller is None:
            return r
    (k_lo, k_hi), (b_lo, b_hi) = r.box
    rng = np.random.default_rng(np.random.SeedSequence([int(seed)]))
    extra = [
        (float(np.exp(rng.uniform(math.log(k_lo), math.log(k_hi)))), float(np.exp(rng.uniform(math.log(b_lo), math.log(b_hi)))))
        for _ in range(random)
    ]  # fmt: skip
    surfaces = grid_surfaces(r.box, n) + extra
    k0, b0 = cfg.environment.k_c, cfg.environment.b_c  # the nominal surface
    nominal = design(config_at(cfg, k0, b0)) if fixed else design_at(cfg, r, k0, b0)
    if not nominal.robot.ideal and nominal.certified is not None:  # refused up front, not midway
        cases = robot_cases(nominal, _ROBOT_RUNS, _ROBOT_RUNS)
        if cases:
            what = "the robot checks of every surface"
            check_work(nominal, nominal.robot, cases, what, len(surfaces))
    parts = chunk_ranges(len(surfaces), _SURFACE_COST * (impacts + starts))
    work = [(cfg, r, fixed, surfaces[a:b], impacts, starts, t_max, tol, law) for a, b in parts]
    with using(executor) as ex:
        done = ex.map(_surfaces, work, progress, [b - a for a, b in parts])
    rows: dict = {}
    x2s = []
    for (k, b), (x2_star, checks) in zip(surfaces, (s for chunk in done for s in chunk)):
        if math.isfinite(x2_star):
            x2s.append(x2_star)
        rows[(k, b)] = checks
    names = list(dict.fromkeys(c.name for cs in rows.values() for c in cs))
    cover = f"grid:{len(surfaces) - random}+random:{random}"
    out = [coverage(name, rows, cover) for name in names]
    return replace(
        r, checks=tuple(out), objective=r.objective + f"; verified on {len(surfaces)} surfaces",
        x2_star_worst=r.x2_star_worst if r.x2_star_worst is not None else min(x2s, default=None),
        surfaces=tuple((k, b, tuple(cs)) for (k, b), cs in rows.items()),
    )  # fmt: skip
