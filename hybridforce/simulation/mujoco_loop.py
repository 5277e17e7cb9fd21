"""The MuJoCo method: a controller at the robot's rate on MuJoCo's own contact.

The plant is a MuJoCo model: a slider along the surface normal carrying the
mass, over a plane (the surface). Its contact is MuJoCo's soft constraint,
calibrated so that the force it produces is the paper's spring-damper,
f_c = k_c x1 + b_c x2, clipped at zero (MuJoCo's contact cannot pull, so the
loop compares with hforce's ``unilateral`` model). Two calibration traps are
avoided here and explained in docs/mujoco.md:

* a negative ``solref`` is stiffness and damping **per unit mass**: the
  reference acceleration is a_ref = -(s_b v + s_k r)/d, the force m d
  (a_ref - a_0); with s_k = k/m, s_b = b/m (SI) the force is k x + b v;
* the impedance d feeds the fraction d of the applied force into the contact
  force (f = k x + b v + d u): ``solimp`` is held at MuJoCo's minimum
  impedance, 1e-4, so the leak is 1e-4 u.

The controller is any object with ``reset(q0)``, ``step(f_measured, x1, x2)
-> u`` and an attribute ``mode`` (0 position control, 1 force control): the
exported controller (``hforce export --lang python``) is the one the
commands run. At each sample it is given MuJoCo's constraint force plus the
robot's bias (and noise, when asked for) as the measured force and the
slider's position and velocity, in mm, mm/s and N; it filters, decides,
computes u and saturates it itself. The command of sample k acts from
t_k + delay (the delay rounded to the physics step) and is held; before the
first command arrives the first is held, as in hforce's sampled loop.

MuJoCo integrates with its semi-implicit Euler method at a fixed step, chosen
from the contact and the rate (:func:`calibrate`): at most 1/100 of the
contact period 2 pi / sqrt(k_c / m), 1/20 of a sample, 1/20 of the damping
time m / b_c and 1/100 of the surface's time constant b_c / k_c (at an
impact the spring's force k_c v dt of the first step in contact then stays
under 1 % of the damper's b_c v; never finer than 1/1000 of the period),
with a whole number of steps per sample.
Surface crossings are located inside a step by linear interpolation
(positions are linear in a semi-implicit Euler step), and the velocity there
is interpolated between the step's two velocities; the peak force is
MuJoCo's force at every step.

Units are the paper's at the interface (mm, s, N; mass in N s^2/mm = 1000 kg)
and SI inside MuJoCo.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from hybridforce.core.model import LoopParams
from hybridforce.core.robot import Robot
from hybridforce.simulation.options import RunOptions, run_options
from hybridforce.simulation.results import Event, Termination
from hybridforce.simulation.robot_loop import RobotRun

__all__ = [
    "CONTACTS",
    "Calibration",
    "MIN_IMPEDANCE",
    "calibrate",
    "load_model",
    "mujoco_available",
    "point_mass_mjcf",
    "probe_contact",
    "run_mujoco",
]

#: MuJoCo's smallest constraint impedance (``mjMINIMP``): the leak of the applied force.
MIN_IMPEDANCE = 1e-4
#: The contact models MuJoCo's linear contact represents (it cannot pull: ``unilateral``).
CONTACTS = ("kelvin-voigt", "unilateral")
#: The radius of the tool's tip (m); it only places the tip, the contact is plane-sphere.
_TIP = 0.01
_BAND = 0.02  # the settling band, as every other method's


def mujoco_available() -> bool:
    """Whether the optional ``mujoco`` package imports.

    Returns
    -------
    bool
    """
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class Calibration:
    """The MuJoCo contact and time step that reproduce a surface (SI inside MuJoCo).

    Attributes
    ----------
    mass : float
        The moving mass (N s^2/mm, the paper's unit; kg = 1000 mass).
    k_c, b_c : float
        The surface (N/mm, N s/mm).
    solref : (float, float)
        MuJoCo's negative ``solref``: (-k/m, -b/m) in SI, stiffness and damping
        per unit mass (1/s^2, 1/s); the mm-based ratio k_c/mass is the same number.
    solimp : (float, float, float, float, float)
        ``solimp``: the impedance held at :data:`MIN_IMPEDANCE` over the whole width.
    timestep : float
        MuJoCo's step (s): a whole fraction of the sample.
    steps_per_sample : int
        Physics steps per control sample.
    limit : str
        Which bound set the step (``contact period``, ``sample``, ``damping time``,
        ``surface time constant``, ``given``).
    rate : float
        The control rate (Hz).
    """

    mass: float
    k_c: float
    b_c: float
    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]
    timestep: float
    steps_per_sample: int
    limit: str
    rate: float

    def to_dict(self) -> dict:
        """The calibration as the JSON's ``mujoco`` object.

        Returns
        -------
        dict
        """
        return {
            "timestep": self.timestep,
            "steps_per_sample": self.steps_per_sample,
            "timestep_limit": self.limit,
            "solref": list(self.solref),
            "solimp": list(self.solimp),
            "integrator": "Euler (MuJoCo's semi-implicit)",
            "contact": "plane-sphere, condim 1, margin 0",
            "mass_kg": self.mass * 1000.0,
        }


def calibrate(
    mass: float, k_c: float, b_c: float, rate: float, timestep: float | None = None
) -> Calibration:
    """The ``solref``, ``solimp`` and time step for a surface under a mass at a rate.

    Parameters
    ----------
    mass : float
        The moving mass (N s^2/mm).
    k_c, b_c : float
        The surface's stiffness (N/mm) and damping (N s/mm).
    rate : float
        The control rate (Hz).
    timestep : float, optional
        The step to use (s); rounded down to a whole fraction of the sample.

    Returns
    -------
    Calibration

    Raises
    ------
    ValueError
        For a non-positive mass, stiffness or rate.
    """
    if not (mass > 0 and k_c > 0 and rate > 0 and b_c >= 0):
        raise ValueError("mujoco: expected mass, k_c and rate > 0 and b_c >= 0")
    h = 1.0 / rate
    if timestep is not None:
        bound, limit = float(timestep), "given"
    else:
        period = 2.0 * math.pi / math.sqrt(k_c / mass)
        bounds = [(period / 100.0, "contact period"), (h / 20.0, "sample")]
        if b_c > 0:
            # explicit damping: stable and accurate well inside m / b_c; and the spring's
            # share of the force at an impact, k_c v dt, small beside the damper's b_c v
            bounds.append((mass / b_c / 20.0, "damping time"))
            # (but no finer than 1/1000 of the period: a damper too weak to matter)
            bounds.append((max(b_c / k_c / 100.0, period / 1000.0), "surface time constant"))
        bound, limit = min(bounds)
    n = max(1, int(math.ceil(h / bound * (1 - 1e-12))))
    d = MIN_IMPEDANCE
    return Calibration(
        mass=mass, k_c=k_c, b_c=b_c, solref=(-k_c / mass, -b_c / mass),
        solimp=(d, d, 0.001, 0.5, 2.0), timestep=h / n, steps_per_sample=n, limit=limit,
        rate=float(rate),
    )  # fmt: skip


def point_mass_mjcf(cal: Calibration, comments: bool = True) -> str:
    """The MJCF model of the 1-DOF loop: a slider along the normal over the surface.

    The ``hforce_surface`` default class carries the calibrated contact, so a
    user's own scene can give it to its surface and tool geoms.

    Parameters
    ----------
    cal : Calibration
        The calibration (:func:`calibrate`).
    comments : bool
        Explain the calibration in XML comments.

    Returns
    -------
    str
    """
    m_kg = cal.mass * 1000.0
    sr = f"{cal.solref[0]!r} {cal.solref[1]!r}"
    si = " ".join(repr(v) for v in cal.solimp)
    c = []
    if comments:
        c = [
            "  <!-- hforce's 1-DOF contact loop in MuJoCo (SI units: m, s, N, kg).",
            f"       Surface: k_c = {cal.k_c!r} N/mm = {cal.k_c * 1e3!r} N/m, b_c = {cal.b_c!r} "
            f"N s/mm = {cal.b_c * 1e3!r} N s/m; moving mass {m_kg!r} kg.",
            "       Trap 1: a negative solref is stiffness and damping PER UNIT MASS:",
            "         solref = (-k/m, -b/m) with k, b, m in SI, here "
            f"(-{cal.k_c * 1e3!r}/{m_kg!r}, -{cal.b_c * 1e3!r}/{m_kg!r}).",
            "         On another body the m is the contact's effective mass: recalibrate.",
            "       Trap 2: the impedance d feeds d times the applied force into the contact",
            "         force (f = k x + b v + d u): solimp holds d at MuJoCo's minimum, 1e-4,",
            "         over the whole width, so the leak is 1e-4 u.",
            "       margin 0 (no force before touching), condim 1 (a frictionless normal).",
            f"       Time step {cal.timestep!r} s: {cal.steps_per_sample} per control sample at "
            f"{cal.rate!r} Hz (bound: the {cal.limit}). -->",
        ]
    lines = [
        '<mujoco model="hforce_point_mass">',
        *c,
        f'  <option timestep="{cal.timestep!r}" gravity="0 0 0" integrator="Euler"/>',
        "  <default>",
        '    <default class="hforce_surface">',
        f'      <geom condim="1" margin="0" solref="{sr}" solimp="{si}"/>',
        "    </default>",
        "  </default>",
        "  <worldbody>",
        "    <!-- the surface: the plane z = 0; x1 > 0 is penetration -->",
        '    <geom name="surface" class="hforce_surface" type="plane" size="1 1 0.1"/>',
        f'    <body name="tool" pos="0 0 {_TIP!r}">',
        "      <!-- x1 (m) = the slider's position along -z: 0 when the tip touches -->",
        '      <joint name="x1" type="slide" axis="0 0 -1"/>',
        f'      <geom name="tip" class="hforce_surface" type="sphere" size="{_TIP!r}" '
        f'mass="{m_kg!r}"/>',
        "    </body>",
        "  </worldbody>",
        "</mujoco>",
        "",
    ]
    return "\n".join(lines)


def load_model(xml: str):
    """A MuJoCo model and data from MJCF text.

    Parameters
    ----------
    xml : str
        The MJCF.

    Returns
    -------
    (mujoco.MjModel, mujoco.MjData)
    """
    import mujoco

    m = mujoco.MjModel.from_xml_string(xml)
    return m, mujoco.MjData(m)


def probe_contact(xml: str, k_c: float, b_c: float) -> list[tuple[str, float, float]]:
    """MuJoCo's contact force in an MJCF model at a few states, beside k_c x1 + b_c x2 (+ the leak).

    The model is :func:`point_mass_mjcf`'s (a slider ``x1`` along -z). The
    probes: at rest at 0.1 and 1 mm, moving at 1 mm and 10 mm/s, and pushed
    by 10 N at 1 mm (where the expected force adds :data:`MIN_IMPEDANCE` x 10 N).

    Parameters
    ----------
    xml : str
        The MJCF.
    k_c, b_c : float
        The surface it should reproduce (N/mm, N s/mm).

    Returns
    -------
    list of (str, float, float)
        (probe, expected force, MuJoCo's force), in N.
    """
    import mujoco

    m, d = load_model(xml)
    out = []
    for name, x1, x2, u in (
        ("rest at 0.1 mm", 0.1, 0.0, 0.0), ("rest at 1 mm", 1.0, 0.0, 0.0),
        ("1 mm moving in at 10 mm/s", 1.0, 10.0, 0.0), ("1 mm pushed by 10 N", 1.0, 0.0, 10.0),
    ):  # fmt: skip
        d.qpos[0], d.qvel[0], d.qfrc_applied[0] = x1 * 1e-3, x2 * 1e-3, u
        mujoco.mj_forward(m, d)
        got = float(d.efc_force[0]) if d.nefc else 0.0
        out.append((name, max(0.0, k_c * x1 + b_c * x2) + MIN_IMPEDANCE * u, got))
    return out


def run_mujoco(
    params: LoopParams,
    robot: Robot,
    x0: tuple[float, float],
    q0: int,
    controller,
    options: RunOptions | None = None,
    *,
    timestep: float | None = None,
    progress=None,
    **changes,
) -> tuple[RobotRun, Calibration]:
    """Run a controller on the 1-DOF MuJoCo model from (x0, q0).

    Parameters
    ----------
    params : LoopParams
        The surface (k_c, b_c) and f_c_d (for the settling band); the
        controller itself is ``controller``.
    robot : Robot
        Mass, rate (required), delay and bias; the filter and u_max are the
        controller's (the exported controller has them baked in).
    x0 : (float, float)
        Initial state (mm, mm/s).
    q0 : int
        Initial mode, given to ``controller.reset``.
    controller : object
        ``reset(q0)``, ``step(f_measured, x1, x2) -> u`` (N) and ``mode``.
    options : RunOptions, optional
        t_max, j_max, the noise (sigma, sigma_x, seed: drawn as the sampled
        loop draws them), record, stop_on_bounce.
    timestep : float, optional
        MuJoCo's step (s); default :func:`calibrate`'s choice.
    progress : callable, optional
        ``progress(done, total)`` in samples, now and then.
    **changes
        Fields of ``options`` to change.

    Returns
    -------
    (RobotRun, Calibration)

    Raises
    ------
    ValueError
        Without a rate, or on a contact model MuJoCo's contact does not represent.
    """
    import mujoco

    o = run_options(options, changes)
    if robot.rate is None:
        raise ValueError("the MuJoCo method needs robot.rate (Hz)")
    if robot.contact not in CONTACTS:
        raise ValueError(
            f"the MuJoCo method models the surface with MuJoCo's linear contact; expected "
            f"contact {' or '.join(CONTACTS)}, found {robot.contact!r}"
        )
    rate = float(robot.rate)
    cal = calibrate(robot.mass, params.k_c, params.b_c, rate, timestep)
    m, d = load_model(point_mass_mjcf(cal, comments=False))
    N, dt = cal.steps_per_sample, cal.timestep
    h = 1.0 / rate
    n = int(round(o.t_max * rate))
    delay_steps = int(round(robot.delay_at(rate) / dt))
    sigma, sigma_x = o.sigma, o.sigma_x
    rng = (
        np.random.default_rng(np.random.SeedSequence([int(o.seed)])) if (sigma or sigma_x) else None
    )
    fd = params.f_c_d
    lo, hi = (1 - _BAND) * fd, (1 + _BAND) * fd
    bias = robot.bias
    record, j_max = o.record, o.j_max

    d.qpos[0] = float(x0[0]) * 1e-3
    d.qvel[0] = float(x0[1]) * 1e-3
    mujoco.mj_forward(m, d)
    controller.reset(int(q0))
    q = int(q0)

    def force() -> float:
        return float(d.efc_force[0]) if d.nefc else 0.0

    x1, x2 = float(x0[0]), float(x0[1])
    f0 = force()
    touched = x1 >= 0.0 and f0 > 0.0
    bounces = jumps = 0
    impact = None
    peak = f0
    pen = max(0.0, x1)
    low = f0 if x1 >= 0.0 and f0 > 0.0 else math.inf
    last_out = 0.0
    events: list[Event] = []
    T, X, Q, FT, FM, U = [], [], [], [], [], []
    pending: deque[tuple[int, float]] = deque()  # (first physics step it acts in, u)
    applied = None  # the command acting now (None before the first one)
    termination = Termination.T_MAX
    step_index = 0
    k = -1
    qpos, qvel, push = d.qpos, d.qvel, d.qfrc_applied
    kc, bc = params.k_c, params.b_c
    c_old = x1 >= 0.0 and kc * x1 + bc * x2 > 0.0
    while k < n:
        k += 1
        t = k * h
        if not (math.isfinite(x1) and math.isfinite(x2)):
            termination = Termination.NON_FINITE
            break
        mujoco.mj_forward(m, d)
        f_true = force()
        if not lo <= f_true <= hi:
            last_out = t
        if x1 >= 0.0 and f_true > 0.0:
            low = min(low, f_true)
        if k == n:
            if record:
                T.append(t), X.append((x1, x2)), Q.append(q), FT.append(f_true)
                FM.append(FM[-1] if FM else f_true), U.append(U[-1] if U else 0.0)
            break
        if progress is not None and not k & 255:
            progress(k, n)
        raw = f_true + bias
        x1m = x1
        if rng is not None:
            if sigma:
                raw += sigma * rng.standard_normal()
            if sigma_x:
                x1m = x1 + sigma_x * rng.standard_normal()
        u = float(controller.step(raw, x1m, x2))
        qn = int(controller.mode)
        if qn != q:
            q = qn
            jumps += 1
            events.append(Event(t, jumps, "jump", (x1, x2), q))
        if record:
            T.append(t), X.append((x1, x2)), Q.append(q), FT.append(f_true)
            FM.append(raw), U.append(u)
        if jumps >= j_max:
            termination = Termination.J_MAX
            break
        pending.append((step_index + delay_steps, u))
        if applied is None:
            applied = u
        for _ in range(N):
            while pending and pending[0][0] <= step_index:
                applied = pending.popleft()[1]
            push[0] = applied
            y_old, v_old = x1, x2
            mujoco.mj_step(m, d)
            step_index += 1
            fs = force()  # the force MuJoCo applied in this step (at its start state)
            if fs > peak:
                peak = fs
            x1 = float(qpos[0]) * 1e3
            x2 = float(qvel[0]) * 1e3
            if x1 > pen:
                pen = x1
            c_new = x1 >= 0.0 and kc * x1 + bc * x2 > 0.0
            if c_new != c_old or (y_old < 0.0) != (x1 < 0.0):
                # the crossing of x1 = 0 inside the step (x1 is linear in a semi-implicit
                # Euler step); a change of the contact force's sign, at the step's end
                cross = (y_old < 0.0) != (x1 < 0.0)
                a = -y_old / (x1 - y_old) if cross else 1.0
                tc = (step_index - 1 + a) * dt
                # the velocity at the crossing: a semi-implicit Euler step moves x1 with the
                # velocity of its middle, so the new velocity is that of t + dt / 2
                at = (0.0, x2 + (a - 0.5) * (x2 - v_old)) if cross else (x1, x2)
                if c_new and not c_old:
                    events.append(Event(tc, jumps, "contact", at, q))
                    if impact is None and cross:
                        impact = at[1]
                    touched = True
                elif c_old and not c_new:
                    events.append(Event(tc, jumps, "release", at, q))
                if cross and x1 < 0.0 and touched:
                    bounces += 1
                c_old = c_new
        if o.stop_on_bounce and bounces:
            termination = "bounced"
            break
    mujoco.mj_forward(m, d)
    final_force = force()
    settle = None
    if termination == "t_max" and lo <= final_force <= hi:
        settle = last_out + h if last_out > 0.0 or not lo <= f0 <= hi else 0.0
        settle = min(settle, n * h)
    tr = np.array(T, dtype=float)
    run = RobotRun(
        bounces=bounces, jumps=jumps, impact_velocity=impact, peak_force=peak,
        peak_penetration=pen, min_contact_force=low if math.isfinite(low) else None,
        settling_time=settle, final_x=(x1, x2), final_q=q, final_force=final_force,
        termination=termination, t=tr, x=np.array(X, dtype=float).reshape(-1, 2),
        q=np.array(Q, dtype=int), f_true=np.array(FT, dtype=float),
        f_meas=np.array(FM, dtype=float), u=np.array(U, dtype=float), events=tuple(events),
        t_end=min(max(k, 0), n) * h,
    )  # fmt: skip
    return run, cal
