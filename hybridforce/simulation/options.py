"""How one run is made: the options every simulation method takes besides the loop and the start.

One frozen value, :class:`RunOptions`, documents them once. Every method of
:data:`hybridforce.simulation.driver.METHODS` and the robot loop take
``(params, x0, q0, options, **changes)``: ``changes`` are fields of
:class:`RunOptions` to change (a misspelt field is a ``TypeError``), and each
method reads the fields that apply to it. It is a named tuple, not a frozen
dataclass: a study makes one per run, and a frozen dataclass's ``__init__``
costs a call per field (17 here) on the scalar engine's hottest path.
"""

from __future__ import annotations

from typing import Any, NamedTuple

__all__ = ["RunOptions", "run_options"]


class RunOptions(NamedTuple):
    """The options of one run (units: mm, s, N).

    Attributes
    ----------
    law : str
        A registered switching law (:data:`hybridforce.core.laws.LAWS`):
        ``hybrid`` (H_c, Section IV), ``disc`` (Section III), ``threshold``,
        ``position-hysteresis``.
    contact : str or ContactModel
        A registered contact model by name (``kelvin-voigt``, eq. (5);
        ``unilateral``; ``hunt-crossley``), or a model instance. A model that
        is not affine has no closed form: ``exact`` runs it on ``ivp``.
    t_max : float
        Final flow time (s).
    j_max : int
        Jump limit; reaching it ends the run as Zeno/chattering.
    dense : bool
        Also return samples for plotting (the continuous methods).
    f_c_max : float or None
        Maximum allowed force (N), for the ``exceeds_f_c_max`` verdict.
    stop : StopInside or None
        Early stop inside a certified invariant set, for verdict-only analyses.
    rate : float
        Controller rate (Hz) of the ``sampled`` method without a robot.
    sigma, sigma_x : float
        Standard deviations of the force (N) and position (mm) measurement noise
        of the sampled loops.
    seed : int
        Noise seed.
    robot : Robot or None
        The robot around a sampled loop (its mass, rate, delay, filter, bias, u_max).
    record : bool
        The robot loop keeps its samples (for dense output and plots).
    record_from : float
        The robot loop records only samples from this time on (s).
    stop_settled : tuple or None
        The robot loop stops once settled: (f_c_d, band, hold time).
    stop_on_bounce : bool
        The robot loop stops at its first bounce.
    fast : bool
        The robot loop skips the samples it can prove change nothing.
    """

    law: str = "hybrid"
    contact: Any = "kelvin-voigt"
    t_max: float = 10.0
    j_max: int = 1000
    dense: bool = True
    f_c_max: float | None = None
    stop: Any = None
    rate: float = 1000.0
    sigma: float = 0.0
    sigma_x: float = 0.0
    seed: int = 0
    robot: Any = None
    record: bool = True
    record_from: float = 0.0
    stop_settled: tuple[float, float, float] | None = None
    stop_on_bounce: bool = False
    fast: bool = True


def run_options(options: RunOptions | None, changes: dict[str, Any]) -> RunOptions:
    """``options`` (default :class:`RunOptions`) with ``changes`` applied.

    Parameters
    ----------
    options : RunOptions or None
        The options to start from.
    changes : dict
        Fields to change.

    Returns
    -------
    RunOptions

    Raises
    ------
    TypeError
        A change that names no field.
    """
    if options is None:
        return RunOptions(**changes)
    return options._replace(**changes) if changes else options
