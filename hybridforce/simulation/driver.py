"""Simulate H_cl on hybrid time: the driver, dispatching to a method by name.

As scipy's ``solve_ivp`` dispatches through ``METHODS``, :func:`simulate`
dispatches through :data:`METHODS`: ``exact`` (closed form,
:mod:`hybridforce.simulation.exact`), ``ivp`` (scipy's DOP853, :mod:`hybridforce.simulation.ivp`)
and ``sampled`` (a sampled controller, :mod:`hybridforce.studies.noise`). Each method
is a function with the signature of :func:`~hybridforce.simulation.exact.run_exact`
returning a :class:`~hybridforce.simulation.results.SimulationResult`; the continuous
methods share the event loop of :mod:`hybridforce.simulation.engine`. A new method is one
module and one entry here.

Hybrid time: a jump keeps x and t, changes q and adds one to j. Jumps have
priority on C ∩ D. A state that *arrives* in D (at the start, or at an
impact with b_c x2 >= gamma2) jumps at that instant.

The contact model is named (``kelvin-voigt``, ``unilateral``) or given as an
instance (:class:`~hybridforce.core.contact.HuntCrossley` with its k, n, alpha);
a model that is not affine has no closed form, so ``exact`` runs it on
``ivp``, and :func:`verdict` does the same. A finite ``LoopParams.u_max``
saturates the actuator, u = clip(kappa, -u_max, u_max), exactly on both
continuous methods (:mod:`hybridforce.simulation.engine`).
"""

from __future__ import annotations

from collections.abc import Callable

from hybridforce.core.model import LoopParams
from hybridforce.simulation.engine import EventLoop, as_contact_model
from hybridforce.simulation.exact import ExactLoop, run_exact
from hybridforce.simulation.options import RunOptions, run_options
from hybridforce.simulation.results import (
    SimulationResult,
    Verdict,
)
from hybridforce.simulation.sampled_batch import simulate_sampled

__all__ = ["METHODS", "simulate", "verdict"]


def _simulate_ivp(params: LoopParams, x0=(-1.0, 0.0), q0: int = 0, options=None, **changes):
    """:func:`hybridforce.simulation.ivp.simulate_ivp`, imported on first use.

    :mod:`hybridforce.simulation.ivp` imports ``scipy.integrate`` (most of the
    package's start-up time), which only this method needs.
    """
    from hybridforce.simulation.ivp import simulate_ivp

    return simulate_ivp(params, x0, q0, options, **changes)


#: Simulation methods by name: each returns a SimulationResult.
METHODS: dict[str, Callable[..., SimulationResult]] = {
    "exact": run_exact,
    "ivp": _simulate_ivp,
    "sampled": simulate_sampled,
}


def simulate(
    params: LoopParams,
    x0: tuple[float, float] = (-1.0, 0.0),
    q0: int = 0,
    options: RunOptions | None = None,
    *,
    method: str = "exact",
    **changes,
) -> SimulationResult:
    """Simulate H_cl from (x0, q0) on hybrid time.

    Parameters
    ----------
    params : LoopParams
        Plant, contact and controller numbers.
    x0 : (float, float)
        Initial position (mm) and velocity (mm/s).
    q0 : {0, 1}
        Initial logic state (0: position control, 1: force control).
    options : RunOptions, optional
        How the run is made (:class:`~hybridforce.simulation.options.RunOptions`:
        law, contact, t_max, j_max, dense, f_c_max, stop, and the sampled
        loop's rate, sigma, sigma_x, seed and robot).
    method : str
        A key of :data:`METHODS`: ``exact`` (closed form, the default),
        ``ivp`` (scipy's DOP853, :mod:`hybridforce.simulation.ivp`) or ``sampled``
        (a sampled controller with a zero-order hold,
        :mod:`hybridforce.simulation.sampled_batch`, on the robot when
        ``options.robot`` is given). A contact model that is not affine has
        no closed form: ``exact`` runs it on ``ivp``.
    **changes
        Fields of ``options`` to change, e.g. ``law="disc", t_max=20.0``.

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> from hybridforce import design, load_config, simulate
    >>> d = design(load_config(None))
    >>> simulate(d.loop_params(), (-1.0, 0.0), law="disc").metrics.bounced
    False
    """
    o = run_options(options, changes)
    if method == "exact" and not as_contact_model(o.contact, params).is_affine:
        method = "ivp"  # no closed form: the general method, cross-checked in the tests
    try:
        run = METHODS[method]
    except KeyError:
        raise ValueError(f"unknown method {method!r}; expected one of {list(METHODS)}") from None
    return run(params, x0, q0, o)


def verdict(
    params: LoopParams,
    x0: tuple[float, float],
    q0: int = 0,
    options: RunOptions | None = None,
    **changes,
) -> Verdict:
    """Run :func:`simulate` (exact) and keep only the verdict.

    The same event loop, without dense samples or metrics (which cost as much
    as the run itself), for analyses that simulate thousands of starts. A
    contact model that is not affine runs on the ``ivp`` method's loop.

    Parameters
    ----------
    params : LoopParams
        The loop.
    x0 : (float, float)
        Initial state (mm, mm/s).
    q0 : int
        Initial mode.
    options : RunOptions, optional
        How the run is made (:class:`~hybridforce.simulation.options.RunOptions`:
        law, contact, t_max, j_max, and ``stop``, the early stop inside a
        certified invariant set, ignored for a model that is not affine and
        with a u_max the set does not keep below).
    **changes
        Fields of ``options`` to change.

    Returns
    -------
    Verdict
    """
    o = run_options(options, changes)
    model = as_contact_model(o.contact, params)
    loop: type[EventLoop] = ExactLoop
    if not model.is_affine:
        from hybridforce.simulation.ivp import IvpLoop  # lazy: scipy.integrate costs start-up

        loop = IvpLoop
    run = loop.start(params, x0, q0, o.law, model, o.t_max, o.j_max, o.stop)
    return Verdict(run.bounces > 0, run.bounces, run.j, (run.x1, run.x2), run.q, run.termination)
