"""An arm in MuJoCo: its effective mass along the contact normal, and the poses of its tool.

The paper's loop moves one mass m along the surface normal. On an arm that
mass is the effective mass of the tool along the normal n,

    Lambda_n(q) = 1 / (n^T J(q) M(q)^-1 J(q)^T n),

with J the tool site's translational Jacobian (``mj_jacSite``) and M the
joint-space inertia (``mj_solveM`` applies M^-1 without forming it). It
changes with the pose q; :func:`effective_mass` evaluates it at one pose.

:func:`solve_pose` finds the joint angles that put the tool site at a
tangential position ``x`` (m) and a height ``height`` (m) above the table,
the tool pointing straight down: damped least squares on the site's
Jacobian (position x, z and the angle about y), for a planar arm whose
joints turn about y. :func:`shipped_arm` is the path of the arm shipped
with the package (``hybridforce/models/planar_arm.xml``).

MuJoCo (the ``mujoco`` extra) is imported inside the functions, so that the
package loads without it; :func:`require_mujoco` raises
:class:`MujocoMissing` with the install command when it is absent.

Units here are MuJoCo's, SI: m, kg, rad; hforce's plant mass is
Lambda_n / 1000 (N s^2/mm).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "INSTALL_HINT",
    "NORMAL",
    "TABLE_HEIGHT",
    "TOOL_DOWN",
    "MujocoMissing",
    "effective_mass",
    "load_model",
    "require_mujoco",
    "shipped_arm",
    "shipped_design",
    "site_id",
    "solve_pose",
    "tool_pose",
]

#: What to run when MuJoCo is missing.
INSTALL_HINT = "pip install 'hybridforce[mujoco]'"
#: The package's models (package data, beside the code: an installed wheel or a checkout).
_MODELS = Path(__file__).resolve().parent.parent / "models"
#: The table's normal into the surface (world frame): x1 grows along it.
NORMAL = (0.0, 0.0, -1.0)
#: The table top of the shipped arm (m, world z).
TABLE_HEIGHT = 0.0
#: The tool's angle about y (q1 + q2 + q3 on a planar arm) that points it straight down (rad).
TOOL_DOWN = math.pi / 2


class MujocoMissing(ImportError):
    """MuJoCo is not installed; the message says how to install it."""


def require_mujoco() -> Any:
    """The ``mujoco`` module, or :class:`MujocoMissing` saying how to install it.

    Returns
    -------
    module
        ``mujoco``.

    Raises
    ------
    MujocoMissing
        When ``import mujoco`` fails.
    """
    try:
        import mujoco
    except ImportError as exc:
        raise MujocoMissing(f"MuJoCo is not installed: {INSTALL_HINT}") from exc
    return mujoco


def shipped_arm() -> Path:
    """The path of the arm shipped with the package: ``hybridforce/models/planar_arm.xml``.

    Returns
    -------
    pathlib.Path
    """
    return _MODELS / "planar_arm.xml"


def shipped_design() -> Path:
    """The path of the shipped arm's example design: ``hybridforce/models/planar_arm.yaml``.

    Returns
    -------
    pathlib.Path
    """
    return _MODELS / "planar_arm.yaml"


def load_model(path: str | Path) -> Any:
    """Load an MJCF model.

    Parameters
    ----------
    path : str or Path
        The MJCF (XML) file.

    Returns
    -------
    mujoco.MjModel

    Raises
    ------
    MujocoMissing
        Without MuJoCo.
    FileNotFoundError
        When the file does not exist.
    ValueError
        When MuJoCo cannot read it (its own message, first line).
    """
    mujoco = require_mujoco()
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(str(p))
    try:
        return mujoco.MjModel.from_xml_path(str(p))
    except ValueError as exc:
        text = " ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        raise ValueError(text[:200]) from exc


def site_id(model: Any, site: str) -> int:
    """The id of a site by name.

    Parameters
    ----------
    model : mujoco.MjModel
        The model.
    site : str
        The site's name.

    Returns
    -------
    int

    Raises
    ------
    KeyError
        When the model has no such site; the message lists the sites it has.
    """
    mujoco = require_mujoco()
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if i < 0:
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, k) for k in range(model.nsite)]
        raise KeyError(", ".join(str(n) for n in names) or "no sites")
    return int(i)


def _at_pose(model: Any, q: Any) -> Any:
    """MjData with qpos = q, zero velocity, kinematics and the inertia computed."""
    mujoco = require_mujoco()
    data = mujoco.MjData(model)
    data.qpos[:] = np.asarray(q, dtype=float)
    mujoco.mj_forward(model, data)
    return data


def effective_mass(
    model: Any,
    q: Any,
    site: str = "tool",
    normal: tuple[float, float, float] = NORMAL,
    data: Any = None,
) -> float:
    """Lambda_n = 1 / (n^T J M^-1 J^T n) of a site at a pose (kg).

    Parameters
    ----------
    model : mujoco.MjModel
        The arm.
    q : array_like
        The pose (rad; ``model.nq`` angles). Ignored when ``data`` is given.
    site : str
        The tool site.
    normal : (float, float, float)
        The direction n (world frame); its length does not matter.
    data : mujoco.MjData, optional
        A state whose kinematics and inertia are current (after ``mj_forward``
        or a step); used as it is.

    Returns
    -------
    float
        The effective mass along n (kg).
    """
    mujoco = require_mujoco()
    if data is None:
        data = _at_pose(model, q)
    sid = site_id(model, site)
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, None, sid)
    row = n @ jacp
    out = np.zeros(model.nv)
    mujoco.mj_solveM(model, data, out.reshape(1, -1), row.reshape(1, -1))
    return float(1.0 / (row @ out))


def tool_pose(model: Any, data: Any, site: str = "tool") -> tuple[float, float, float]:
    """The tool site's x, z (m) and its angle about y (rad), from current kinematics.

    Parameters
    ----------
    model : mujoco.MjModel
        The arm.
    data : mujoco.MjData
        Its state (kinematics current).
    site : str
        The site.

    Returns
    -------
    (float, float, float)
        x, z and the angle: the site's x axis is (cos a, 0, -sin a), so a = pi/2
        points it straight down.
    """
    sid = site_id(model, site)
    p = data.site_xpos[sid]
    ax = data.site_xmat[sid].reshape(3, 3)[:, 0]
    return float(p[0]), float(p[2]), float(math.atan2(-ax[2], ax[0]))


def solve_pose(
    model: Any,
    x: float,
    height: float,
    site: str = "tool",
    *,
    angle: float = TOOL_DOWN,
    guess: Any = None,
    table: float = TABLE_HEIGHT,
    tol: float = 1e-10,
    max_iter: int = 200,
) -> np.ndarray:
    """Joint angles that put the site at (x, table + height), the tool at ``angle``.

    Damped least squares on the site's Jacobian rows (x, z, rotation about y):
    dq = J^T (J J^T + lambda^2 I)^-1 e, with lambda = 1e-3; for a planar arm
    with three joints about y the task is square and the iteration converges
    quadratically near a regular pose.

    Parameters
    ----------
    model : mujoco.MjModel
        A planar arm (joints about y).
    x : float
        Tangential position of the site (m, world x).
    height : float
        Height of the site above the table (m; negative: below the surface).
    site : str
        The tool site.
    angle : float
        The tool's angle about y (rad; default straight down).
    guess : array_like, optional
        Where to start (default: an elbow-up pose of the shipped arm).
    table : float
        The table's height (m, world z).
    tol : float
        Stop when the position error (m) and the angle error (rad) are below this.
    max_iter : int
        Iteration limit.

    Returns
    -------
    numpy.ndarray
        The pose (rad).

    Raises
    ------
    ValueError
        When the iteration does not reach ``tol`` (the target is out of reach).
    """
    mujoco = require_mujoco()
    sid = site_id(model, site)
    q = np.array([0.3, 1.0, 0.27][: model.nq] if guess is None else guess, dtype=float)
    data = mujoco.MjData(model)
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    lam2 = 1e-6
    err = math.inf
    for _ in range(max_iter):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        px, pz, a = tool_pose(model, data, site)
        e = np.array([x - px, table + height - pz, math.remainder(angle - a, 2 * math.pi)])
        err = float(np.max(np.abs(e)))
        if err < tol:
            return q
        mujoco.mj_jacSite(model, data, jacp, jacr, sid)
        J = np.vstack([jacp[0], jacp[2], jacr[1]])
        # the angle a grows with a rotation about +y: d a = omega_y
        dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(3), e)
        step = float(np.max(np.abs(dq)))
        q = q + (dq if step < 0.5 else dq * (0.5 / step))
    raise ValueError(f"no pose within {tol:g} after {max_iter} iterations (error {err:.3g})")
