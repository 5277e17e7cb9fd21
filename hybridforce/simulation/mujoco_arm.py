"""The hybrid controller on an arm in MuJoCo: the loop along the normal, in task space.

:func:`run_arm` runs a controller (any object with ``reset(q0)`` and
``u = step(f_measured, x1, x2)``, e.g. hforce's Python export) on a planar
MuJoCo arm whose tool presses on a table. At each sample t_k = k h
(h = 1/rate) the loop reads

* x1 = the tool site's penetration along the table normal n = (0, 0, -1)
  (mm; 0 at the surface, positive into it) and x2 its velocity (mm/s, J q'),
* the measured force: MuJoCo's own normal contact force
  (``mj_contactForce``) plus the robot's sensor bias; the controller filters
  it, decides the mode and saturates u to u_max,

and sends the joint torques

    tau = J_n^T u + J_x^T F_x + J_a^T M_a + qfrc_bias,

with J_n = n^T J_p the normal row of the site's Jacobian (the force u along
the normal maps to torques through J^T), F_x = K_x (x_d - x) - D_x x' the
tangential PD, M_a = K_a (a_d - a) - D_a a' the tool's orientation PD, and
qfrc_bias MuJoCo's gravity and Coriolis forces (compensated; the joint
damping is not: it is the arm's). The PD's gains are critically damped at
:data:`PD_OMEGA` rad/s on each direction's inertia at the contact pose with
the other directions free, 1/(J M^-1 J^T)_ii. The torques of sample k act from
t_k + delay (the delay rounded to a physics step) and are held until the
next command arrives (before the first, the first is held); MuJoCo clamps
them to the actuators' ctrlrange (the torque limits).

Contact calibration. The tip sphere meets the table with margin 0, solimp
(1e-4, 1e-4, 0.001, 0.5, 2) (impedance d = 1e-4, so the applied force leaks
into the contact force by 1e-4) and a negative solref (-k', -b'). MuJoCo's
constraint force is then f = (k' r + b' v) / (d A + (1 - d) A_d), with A =
1/Lambda_n the exact inverse mass along the contact and A_d its
``efc_diagA``, which MuJoCo approximates from the bodies' inverse weights at
the model's reference pose (``body_invweight0``): it does not change with
the pose. The loop sets k' = k_c s, b' = b_c s (SI) with s = d A + (1 - d)
A_d at the contact pose, so the contact is exactly Kelvin-Voigt (k_c, b_c)
there and clamped at 0 (unilateral) everywhere; away from the contact pose
MuJoCo's effective stiffness changes only through d A, i.e. by 1e-4 of the
relative change of 1/Lambda_n (:attr:`ArmInfo.stiffness_spread`). Lambda_n
itself is :func:`hybridforce.core.arm.effective_mass`.

Time step: at most 1/100 of the contact period 2 pi sqrt(Lambda_n / k) and
1/20 of a control sample, and a whole fraction of the sample. Integrator
Euler: it integrates the joint damping implicitly, and the loop has no other
velocity-dependent force (the motor torques are held between samples), so
implicitfast would add only cost.

Metrics are counted as :func:`hybridforce.simulation.robot_loop.run_robot`
counts them, on the physics steps: a contact is a step where MuJoCo's normal
force turns positive, a release where it returns to 0, a bounce a return to
x1 < 0 after a contact, the impact velocity x2 at the first crossing into
x1 >= 0 (interpolated between steps), the peak force the largest force at a
step, the settling time that of the samples (2 % band of f_c_d).

Units: the loop's are hforce's (mm, mm/s, N); MuJoCo's are SI.
"""

from __future__ import annotations

import copy
import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hybridforce.core.arm import (
    NORMAL,
    TABLE_HEIGHT,
    TOOL_DOWN,
    effective_mass,
    load_model,
    require_mujoco,
    shipped_arm,
    site_id,
    solve_pose,
    tool_pose,
)
from hybridforce.core.model import LoopParams
from hybridforce.core.robot import Robot
from hybridforce.simulation.options import RunOptions, run_options
from hybridforce.simulation.results import Event, Termination
from hybridforce.simulation.robot_loop import RobotRun

__all__ = ["IMPEDANCE", "PD_OMEGA", "SOLIMP", "ArmInfo", "arm_model", "arm_task_inertia", "run_arm"]

#: The tangential and orientation PD's natural frequency (rad/s), critically damped.
PD_OMEGA = 40.0
#: MuJoCo's constraint impedance d (solimp's dmin = dmax).
IMPEDANCE = 1e-4
#: The contact's solimp: minimum impedance, so the applied force barely leaks into the contact.
SOLIMP = (IMPEDANCE, IMPEDANCE, 0.001, 0.5, 2.0)
_SETTLE_BAND = 0.02


@dataclass(frozen=True)
class ArmInfo:
    """What the arm did besides the loop's metrics (SI unless said).

    Attributes
    ----------
    at_contact : float
        Lambda_n (kg) at the first contact (at the contact pose when the tool
        never touched).
    min, max : float
        The smallest and largest Lambda_n (kg) at the samples of the run.
    design : float
        Lambda_n (kg) at the contact pose, the one the contact is calibrated at.
    drift : float
        Largest tangential error of the tool |x - x_d| (mm).
    tilt : float
        Largest orientation error of the tool |a - a_d| (rad).
    stiffness_spread : float
        Largest relative change of MuJoCo's effective contact stiffness over the
        samples' Lambda_n, relative to k_c (the d A term of the calibration).
    timestep : float
        MuJoCo's time step (s).
    substeps : int
        Physics steps per control sample.
    torque_saturated : bool
        Whether a commanded torque reached an actuator's limit.
    """

    at_contact: float
    min: float
    max: float
    design: float
    drift: float
    tilt: float
    stiffness_spread: float
    timestep: float
    substeps: int
    torque_saturated: bool

    def to_dict(self) -> dict:
        """The JSON form: ``{"effective_mass": {"at_contact", "min", "max", ...}, ...}``.

        Masses are in kg and in hforce's N s^2/mm (``*_plant``).

        Returns
        -------
        dict
        """
        return {
            "effective_mass": {
                "unit": "kg",
                "at_contact": self.at_contact,
                "min": self.min,
                "max": self.max,
                "design_pose": self.design,
            },
            "tangential_drift_mm": self.drift,
            "orientation_error_rad": self.tilt,
            "stiffness_spread": self.stiffness_spread,
            "timestep": self.timestep,
            "substeps": self.substeps,
            "torque_saturated": self.torque_saturated,
        }


def arm_model(model: Any = None) -> Any:
    """A fresh MjModel: from a path, a copy of a given model, or the shipped arm.

    Parameters
    ----------
    model : str, Path, mujoco.MjModel or None
        The arm.

    Returns
    -------
    mujoco.MjModel
    """
    if model is None:
        return load_model(shipped_arm())
    if isinstance(model, (str, Path)):
        return load_model(model)
    return copy.deepcopy(model)


def arm_task_inertia(model: Any, pose: Any, site: str = "tool") -> np.ndarray:
    """The task-space inertia (J M^-1 J^T)^-1 (SI) of the rows (normal, x, angle about y) at a pose.

    Its normal entry is the mass the normal sees when the tangential position
    and the angle are held rigidly; 1/(its inverse's normal entry) is Lambda_n.

    Parameters
    ----------
    model : mujoco.MjModel
        The arm.
    pose : array_like
        The pose (rad).
    site : str
        The tool site.

    Returns
    -------
    numpy.ndarray
        3 x 3 (kg, kg m, kg m^2).
    """
    mujoco = require_mujoco()
    data = mujoco.MjData(model)
    data.qpos[:] = np.asarray(pose, dtype=float)
    mujoco.mj_forward(model, data)
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    sid = site_id(model, site)
    return _task_inertia(mujoco, model, data, _rows(mujoco, model, data, sid, jacp, jacr))


def _rows(mujoco, m, data, sid, jacp, jacr) -> np.ndarray:
    """The site's Jacobian rows: normal (along NORMAL), tangential x, angle about y."""
    mujoco.mj_jacSite(m, data, jacp, jacr, sid)
    n = np.asarray(NORMAL)
    return np.vstack([n @ jacp, jacp[0], jacr[1]])


def _task_inertia(mujoco, m, data, rows) -> np.ndarray:
    """(rows M^-1 rows^T)^-1: the task-space inertia of the three rows."""
    minv_rt = np.zeros((3, m.nv))
    mujoco.mj_solveM(m, data, minv_rt, rows)
    return np.linalg.inv(rows @ minv_rt.T)


def run_arm(
    params: LoopParams,
    robot: Robot,
    x0: tuple[float, float],
    q0: int,
    controller: Any,
    options: RunOptions | None = None,
    *,
    model: Any = None,
    site: str = "tool",
    pose: Any = None,
    timestep: float | None = None,
    friction: float | None = None,
    joint_damping: float | None = None,
    pd_on: str = "free",
    progress: Any = None,
    **changes,
) -> tuple[RobotRun, ArmInfo]:
    """Run a controller on the arm from (x0, q0); the loop of the module's docstring.

    Parameters
    ----------
    params : LoopParams
        The design's loop: its k_c, b_c (the table's contact) and f_c_d (the
        settling band).
    robot : Robot
        Rate (required), delay and sensor bias; its mass, filter and u_max are
        the controller's business (it filters and saturates).
    x0 : (float, float)
        The start along the normal: x1 (mm; negative: above the table) and x2
        (mm/s; positive: towards it). The tool starts vertical, at the contact
        pose's tangential position, with joint velocities J^-1 (0, x2, 0).
    q0 : int
        The controller's initial mode.
    controller : object
        ``reset(q0)`` and ``u = step(f_measured, x1, x2)`` (mm, mm/s, N), with
        an attribute ``mode`` (0 position, 1 force control). It is reset here.
    options : RunOptions, optional
        ``t_max``, ``j_max`` (the run stops at that many switches),
        ``stop_on_bounce``, ``record``.
    model : str, Path, mujoco.MjModel or None
        The arm (default the shipped one); a model given is copied, not changed.
    site : str
        The tool site.
    pose : array_like, optional
        The contact pose (rad): the tool on the table. Default: the pose
        :func:`~hybridforce.core.arm.solve_pose` finds with the tool at
        x = 0.35 m, height 0.
    timestep : float, optional
        MuJoCo's step (s); default the largest within the module's rule.
    friction : float, optional
        Coulomb friction between the tip and the table (condim 3); default none
        (condim 1, a frictionless normal).
    joint_damping : float, optional
        Replaces every joint's damping (N m s/rad); default the model's.
    pd_on : {"free", "held"}
        The inertia the PD's gains are scaled on: ``free``, each direction's with
        the others free, 1/(J M^-1 J^T)_ii (the default: the lightest, so the
        sampled, delayed derivative gain stays stable); ``held``, the diagonal of
        (J M^-1 J^T)^-1 (each direction's with the others held: 7 times heavier
        for the angle on the shipped arm, docs/mujoco.md).
    progress : callable, optional
        ``progress(done, total)`` in samples, now and then.
    **changes
        Fields of ``options`` to change.

    Returns
    -------
    (RobotRun, ArmInfo)

    Raises
    ------
    ValueError
        Without a rate, or when no pose puts the tool at the start.
    """
    mujoco = require_mujoco()
    o = run_options(options, changes)
    if robot.rate is None:
        raise ValueError("the arm's loop needs robot.rate (Hz)")
    m = arm_model(model)
    sid = site_id(m, site)
    if pose is None:
        pose = solve_pose(m, 0.35, 0.0, site)
    pose = np.asarray(pose, dtype=float)
    rate = float(robot.rate)
    h = 1.0 / rate
    k_si, b_si = params.k_c * 1000.0, params.b_c * 1000.0
    lam_c = effective_mass(m, pose, site)
    period = 2.0 * math.pi * math.sqrt(lam_c / k_si)
    if timestep is None:
        timestep = min(h / 20.0, period / 100.0)
    n_sub = max(1, int(math.ceil(h / timestep - 1e-9)))
    dt = h / n_sub
    m.opt.timestep = dt
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    if joint_damping is not None:
        m.dof_damping[:] = float(joint_damping)
    if friction:
        # elliptic: the normal is its own constraint row, calibrated as without friction (a
        # pyramid's edges mix normal and friction and make the normal stiffer than k_c)
        m.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC

    # the contact: tip x table, calibrated at the contact pose
    data = mujoco.MjData(m)
    x_d, _z, _a = _site_at(mujoco, m, data, pose, site)
    cal_q = solve_pose(m, x_d, -0.001, site, guess=pose)  # 1 mm in: a contact to read A_d
    data.qpos[:] = cal_q
    data.qvel[:] = 0.0
    mujoco.mj_forward(m, data)
    if data.ncon == 0:
        raise ValueError("the tool does not touch the table at the contact pose")
    con = data.contact[0]
    a_d = float(data.efc_diagA[con.efc_address])
    geoms = (int(con.geom1), int(con.geom2))
    scale = IMPEDANCE / lam_c + (1.0 - IMPEDANCE) * a_d
    for g in geoms:
        m.geom_solref[g] = (-k_si * scale, -b_si * scale)
        m.geom_solimp[g] = SOLIMP
        m.geom_margin[g] = 0.0
        m.geom_condim[g] = 1 if not friction else 3
        m.geom_friction[g] = (friction or 0.0, 0.0, 0.0)

    # the start: tool vertical at x_d, x0[0] mm from the surface, x0[1] mm/s along n
    q_start = solve_pose(m, x_d, -float(x0[0]) / 1000.0, site, guess=pose)
    data = mujoco.MjData(m)
    data.qpos[:] = q_start
    mujoco.mj_forward(m, data)
    jacp = np.zeros((3, m.nv))
    jacr = np.zeros((3, m.nv))
    rows = _rows(mujoco, m, data, sid, jacp, jacr)
    data.qvel[:] = np.linalg.solve(rows, [float(x0[1]) / 1000.0, 0.0, 0.0])
    mujoco.mj_forward(m, data)

    # the PD's gains, on the task-space inertia at the contact pose
    # each direction's inertia with the others free, 1/(J M^-1 J^T)_ii: the lightest it can
    # be, so a sampled, delayed derivative gain on it stays well inside D h / I < 2
    lam_task = arm_task_inertia(m, pose, site)
    if pd_on not in ("free", "held"):
        raise ValueError(f"pd_on must be 'free' or 'held', not {pd_on!r}")
    free = 1.0 / np.diag(np.linalg.inv(lam_task)) if pd_on == "free" else np.diag(lam_task)
    kx, ka = free[1] * PD_OMEGA**2, free[2] * PD_OMEGA**2
    dx, da = 2.0 * free[1] * PD_OMEGA, 2.0 * free[2] * PD_OMEGA
    lo, hi = m.actuator_ctrlrange[:, 0].copy(), m.actuator_ctrlrange[:, 1].copy()
    gear = m.actuator_gear[:, 0].copy()
    act_dof = m.jnt_dofadr[m.actuator_trnid[:, 0]]

    controller.reset(int(q0))
    n = int(round(o.t_max * rate))
    delay = robot.delay_at(rate)
    d_steps = int(round(delay / dt))
    d_whole, d_frac = divmod(d_steps, n_sub)
    sent: deque[np.ndarray] = deque(maxlen=d_whole + 3)
    first: list[np.ndarray] = []
    bias = robot.bias
    fd = params.f_c_d
    lo_band, hi_band = (1 - _SETTLE_BAND) * fd, (1 + _SETTLE_BAND) * fd
    force6 = np.zeros(6)
    table = TABLE_HEIGHT

    def normal_force() -> float:
        f = 0.0
        for i in range(data.ncon):
            c = data.contact[i]
            if (c.geom1, c.geom2) == geoms or (c.geom2, c.geom1) == geoms:
                mujoco.mj_contactForce(m, data, i, force6)
                f += force6[0]
        return max(f, 0.0)

    rec = [[] for _ in range(7)]
    events: list[Event] = []
    lams: list[float] = []
    bounces = jumps = 0
    impact = None
    touched = False
    lam_touch = None
    peak = pen = 0.0
    low = math.inf
    last_out = 0.0
    drift = tilt = 0.0
    saturated = False
    termination = Termination.T_MAX
    z = float(data.site_xpos[sid, 2])
    x1 = (table - z) * 1000.0
    if abs(x1 - float(x0[0])) < 1e-6:
        x1 = float(x0[0])  # the pose solver's last 1e-10 m: a start on the surface is on it
    f_now = normal_force()
    contact = f_now > 0.0
    side = x1 >= 0.0
    if contact:
        touched = True
    f0 = f_now
    q = int(q0)
    k = 0
    x2 = 0.0

    def step_done(x1_new: float, x1_prev: float, f: float, t_now: float) -> None:
        """After a physics step: the peak, the penetration, contacts, releases and bounces."""
        nonlocal peak, pen, impact, touched, lam_touch, bounces, side, contact
        peak = max(peak, f)
        if x1_new >= 0.0:
            pen = max(pen, x1_new)
        nside, ncontact = x1_new >= 0.0, f > 0.0
        v = (x1_new - x1_prev) / dt
        if nside and not side and impact is None:
            impact = v
        if ncontact and not contact:
            events.append(Event(t_now, jumps, "contact", (x1_new, v), q))
            touched = True
            if lam_touch is None:
                lam_touch = lam
        elif contact and not ncontact:
            events.append(Event(t_now, jumps, "release", (x1_new, v), q))
        if side and not nside and touched:
            bounces += 1
        side, contact = nside, ncontact

    for k in range(n + 1):
        t = k * h
        if progress is not None and not k & 255:
            progress(k, n)
        # the sample: state and force at t_k (kinematics current)
        rows = _rows(mujoco, m, data, sid, jacp, jacr)
        v = rows @ data.qvel
        x1 = (table - float(data.site_xpos[sid, 2])) * 1000.0
        x2 = float(v[0]) * 1000.0
        px, _pz, pa = tool_pose(m, data, site)
        f_true = normal_force()
        if not (math.isfinite(x1) and math.isfinite(x2)):
            termination = Termination.NON_FINITE
            break
        lam = 1.0 / float(rows[0] @ _solve(mujoco, m, data, rows[0]))
        lams.append(lam)
        drift = max(drift, abs(px - x_d) * 1000.0)
        tilt = max(tilt, abs(math.remainder(pa - TOOL_DOWN, 2 * math.pi)))
        if not lo_band <= f_true <= hi_band:
            last_out = t
        if contact:
            low = min(low, f_true)
        if k == n:
            if o.record:
                for col, val in zip(rec, (t, x1, x2, q, f_true, f_true + bias, 0.0)):
                    col.append(val)
            break
        fm_raw = f_true + bias
        u = float(controller.step(fm_raw, x1, x2))
        qn = int(controller.mode)
        if qn != q:
            q = qn
            jumps += 1
            events.append(Event(t, jumps, "jump", (x1, x2), q))
        if o.record:
            for col, val in zip(rec, (t, x1, x2, q, f_true, fm_raw, u)):
                col.append(val)
        if jumps >= o.j_max:
            termination = Termination.J_MAX
            break
        tau = (
            rows[0] * u
            + rows[1] * (kx * (x_d - px) - dx * float(v[1]))
            + rows[2] * (ka * math.remainder(TOOL_DOWN - pa, 2 * math.pi) - da * float(v[2]))
            + data.qfrc_bias
        )
        ctrl = tau[act_dof] / gear
        if np.any(ctrl <= lo) or np.any(ctrl >= hi):
            saturated = True
        sent.append(np.clip(ctrl, lo, hi))
        if not first:
            first.append(sent[-1])
        now = sent[-(d_whole + 1)] if k >= d_whole else first[0]
        before = sent[-(d_whole + 2)] if k >= d_whole + 1 else first[0]
        for j in range(n_sub):
            data.ctrl[:] = before if j < d_frac else now
            x1_old = x1
            mujoco.mj_step(m, data)
            # after mj_step, the kinematics and force are those of the state it started from;
            # the first step's is the sample's, so read the end state's at the next step
            if j == 0:
                continue
            z = float(data.site_xpos[sid, 2])
            x1 = (table - z) * 1000.0
            step_done(x1, x1_old, normal_force(), t + j * dt)
        mujoco.mj_forward(m, data)  # the end state's kinematics and force, for the next sample
        z = float(data.site_xpos[sid, 2])
        x1e = (table - z) * 1000.0
        step_done(x1e, x1, normal_force(), t + h)
        if o.stop_on_bounce and bounces:
            termination = "bounced"
            break
    final_force = normal_force()
    settle = None
    if termination == "t_max" and lo_band <= final_force <= hi_band:
        settle = last_out + h if last_out > 0.0 or not lo_band <= f0 <= hi_band else 0.0
        settle = min(settle, n * h)
    t_arr, x1a, x2a, qa, fta, fma, ua = (np.asarray(c, dtype=float) for c in rec)
    run = RobotRun(
        bounces=bounces, jumps=jumps, impact_velocity=impact, peak_force=peak,
        peak_penetration=pen, min_contact_force=low if math.isfinite(low) else None,
        settling_time=settle, final_x=(x1, x2), final_q=q, final_force=final_force,
        termination=termination, t=t_arr,
        x=np.column_stack([x1a, x2a]) if len(t_arr) else np.empty((0, 2)),
        q=qa.astype(int), f_true=fta, f_meas=fma, u=ua, events=tuple(events),
        t_end=min(k, n) * h,
    )  # fmt: skip
    lam_arr = np.asarray(lams) if lams else np.array([lam_c])
    spread = float(
        np.max(np.abs(IMPEDANCE * (1.0 / lam_arr - 1.0 / lam_c)) / scale) if lams else 0.0
    )
    info = ArmInfo(
        at_contact=float(lam_touch if lam_touch is not None else lam_c),
        min=float(lam_arr.min()), max=float(lam_arr.max()), design=lam_c,
        drift=drift, tilt=tilt, stiffness_spread=spread, timestep=dt, substeps=n_sub,
        torque_saturated=saturated,
    )  # fmt: skip
    return run, info


def _solve(mujoco, m, data, row: np.ndarray) -> np.ndarray:
    """M^-1 row."""
    out = np.zeros((1, m.nv))
    mujoco.mj_solveM(m, data, out, row.reshape(1, -1))
    return out[0]


def _site_at(mujoco, m, data, q, site: str) -> tuple[float, float, float]:
    """The site's x, z and angle at pose q."""
    data.qpos[:] = q
    mujoco.mj_kinematics(m, data)
    return tool_pose(m, data, site)
