"""The MuJoCo commands' tables: ``verify --engine mujoco`` and ``simulate --model``'s arm."""

from __future__ import annotations

from hybridforce.output.terminal import FitTable, table

__all__ = ["arm_table", "engine_table"]


def engine_table(check, plain: bool = False) -> FitTable:
    """``verify --engine mujoco``: each case in MuJoCo beside the sampled loop.

    Parameters
    ----------
    check : EngineCheck
        The comparison (:func:`hybridforce.studies.engines.compare_engines`).
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    Table
    """
    cols = [
        "case", "bounced (mujoco / sampled)", "switches", "impact (mm/s)", "peak f_c (N)",
        "final f_c (N)", "largest difference", "agree",
    ]  # fmt: skip

    def pair(a, b):
        return "-" if a is None and b is None else f"{_g(a)} / {_g(b)}"

    rows = []
    for c in check.cases:
        m, s = c.mujoco, c.sampled
        rows.append((
            c.name,
            f"{'yes' if m['bounced'] else 'no'} / {'yes' if s['bounced'] else 'no'}",
            f"{m['jumps']} / {s['jumps']}",
            pair(m["impact_velocity"], s["impact_velocity"]),
            pair(m["peak_force"], s["peak_force"]),
            pair(m["final_force"], s["final_force"]),
            f"{100 * max(c.differences.values()):.3g} %",
            "yes" if c.agree else "NO",
        ))  # fmt: skip
    cal = check.calibration
    notes = (
        f"MuJoCo: the exported controller at {_g(check.rate)} Hz, step {_g(cal.get('timestep'))} s "
        f"({cal.get('steps_per_sample')} per sample), solref {cal.get('solref')}, minimum "
        "impedance; against hforce's sampled loop with the unilateral contact (MuJoCo's cannot "
        f"pull). Agreement: the same verdicts and switches, and {100 * check.tolerance:g} % on "
        "impact, peak and final force (the final force relative to f_c^d at least).",
        "verdict: "
        + ("ok" if check.ok else "FAILED")
        + ("" if check.agree else ": the engines disagree")
        + (": a certified start bounced in MuJoCo" if check.certified_bounce else ""),
    )
    return table("MuJoCo against the sampled loop", cols, rows, plain=plain, notes=notes)


def _g(x) -> str:
    return "-" if x is None else f"{x:.4g}"


def arm_table(arm: dict, plain: bool = False) -> FitTable:
    """``simulate --method mujoco --model``: the arm's effective mass along the run, and its tool.

    Parameters
    ----------
    arm : dict
        The run's ``arm`` (:meth:`hybridforce.simulation.mujoco_arm.ArmInfo.to_dict`).
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    Table
    """
    em = arm["effective_mass"]
    rows = [
        ("effective mass Lambda_n at the first contact", f"{_g(em['at_contact'])} kg"),
        ("Lambda_n along the run (min..max)", f"{_g(em['min'])}..{_g(em['max'])} kg"),
        ("Lambda_n at the design's contact pose", f"{_g(em['design_pose'])} kg"),
        ("tangential drift of the tool (max)", f"{_g(arm['tangential_drift_mm'])} mm"),
        ("tool's tilt (max)", f"{_g(arm['orientation_error_rad'])} rad"),
        ("torque limits reached", "yes" if arm["torque_saturated"] else "no"),
        ("MuJoCo step", f"{_g(arm['timestep'])} s ({arm['substeps']} per sample)"),
    ]
    return table("the arm", ["quantity", "value"], rows, plain=plain)
