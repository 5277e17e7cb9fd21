"""From a log to a controller on the arm, end to end (docs/workflow.md).

1. A log of a 2 kg arm pressing foam five times, made by an independent
   simulation (scipy's solve_ivp with its own Kelvin-Voigt contact, not the
   tool's engine), with sensor noise and bias and the surface at an unknown
   3.7 mm.
2. ``hforce identify log.csv --box 0.95 -o env.yaml``: the surface, the bias,
   k_c and b_c with their 95 % intervals, written as a box.
3. ``hforce design env_box.yaml -o design.yaml``: one controller for the box
   (the arm's mass added to the file, as identify asks).
4. ``hforce export design.yaml --lang c --check`` (and ``--lang python``).
5. The exported Python controller, sample by sample at the design's rate,
   against the independent simulation of the surface that made the log:
   from rest just inside the certified start distance, no bounce.

Run from the repository root: ``python examples/round_trip.py [WORKDIR]``.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml
from scipy.integrate import solve_ivp

MASS, K_C, B_C, SURFACE, BIAS, SIGMA = 0.002, 5.0, 0.05, 3.7, 0.3, 0.05


def contact(d: float, v: float) -> float:
    """The true surface: Kelvin-Voigt on the penetration d (mm), as the log's arm met it."""
    return K_C * d + B_C * v if d >= 0.0 else 0.0


def make_log(path: Path, seed: int = 0) -> None:
    """Five presses of a PD-driven 2 kg mass on the surface, logged at 400 Hz."""
    kp, kd, duration, presses = 2.0, 0.15, 2.0, 5

    def rhs(t, y):
        x, v = y
        ref = SURFACE - 2.0 + 6.0 * (0.5 - 0.5 * np.cos(2 * np.pi * presses * t / duration))
        return [v, (kp * (ref - x) - kd * v - contact(x - SURFACE, v)) / MASS]

    t = np.arange(0.0, duration, 1.0 / 400.0)
    sol = solve_ivp(
        rhs, (0, duration), [SURFACE - 2.0, 0.0], t_eval=t, max_step=2e-4, rtol=1e-8, atol=1e-10
    )
    x, v = sol.y
    f = np.array([contact(a - SURFACE, b) for a, b in zip(x, v)]) + BIAS
    f += SIGMA * np.random.default_rng(seed).standard_normal(len(f))
    cols = [[float(a) for a in col] for col in (t, x, v, f)]
    rows = ["t,x,v,f"] + [",".join(repr(c) for c in row) for row in zip(*cols)]
    path.write_text("\n".join(rows) + "\n")


def hforce(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    r = subprocess.run(
        [sys.executable, "-m", "hybridforce", *args], cwd=cwd, capture_output=True, text=True
    )
    print(f"$ hforce {' '.join(args)}  -> exit {r.returncode}")
    return r


def closed_loop(ctrl_file: Path, design: dict, rate: float, x0: float, t_max: float, seed: int = 1):
    """The exported controller on the true surface: solve_ivp between samples, a zero-order hold."""
    spec = importlib.util.spec_from_file_location("exported", ctrl_file)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    c = mod.HybridForceController()
    c.reset(0)
    rng = np.random.default_rng(seed)
    h = 1.0 / rate
    x, v, t = x0, 0.0, 0.0
    touched = bounced = False
    forces = []
    while t < t_max - 1e-12:
        f_meas = contact(x, v) + BIAS + SIGMA * rng.standard_normal()
        u = c.step(f_meas, x, v)

        def rhs(_t, y, u=u):
            return [y[1], (u - contact(y[0], y[1])) / MASS]

        sol = solve_ivp(rhs, (0.0, h), [x, v], max_step=h / 20, rtol=1e-9, atol=1e-12)
        xs = sol.y[0]
        touched |= bool((xs >= 0.0).any())
        bounced |= touched and bool((xs < 0.0).any() and x >= 0.0)
        x, v, t = float(sol.y[0, -1]), float(sol.y[1, -1]), t + h
        forces.append(contact(x, v))
    return {"bounced": bounced, "touched": touched, "final_force": float(np.mean(forces[-int(rate):])),
            "mode": c.mode}  # fmt: skip


def main(work: Path) -> int:
    work.mkdir(parents=True, exist_ok=True)
    make_log(work / "log.csv")
    r = hforce("identify", "log.csv", "--box", "0.95", "-o", "env_box.yaml", "--json", cwd=work)
    ident = json.loads(r.stdout)["identify"]
    print(
        "  identified:",
        {k: ident[k] for k in ("model", "params", "ci", "surface", "bias", "noise_sigma")},
    )
    box = yaml.safe_load((work / "env_box.yaml").read_text())
    box.setdefault("plant", {})["mass"] = MASS
    (work / "env_box.yaml").write_text(yaml.safe_dump(box, sort_keys=False))
    r = hforce("design", "env_box.yaml", "-o", "design.yaml", "--json", cwd=work)
    rb = json.loads(r.stdout)
    print("  the box's robust design ok:", rb["ok"], "x2* worst:", rb["robust"]["x2_star_worst"],
          "controller:", rb["robust"]["controller"])  # fmt: skip
    from hybridforce.config.load import load_config
    from hybridforce.studies.run import file_design

    d_nom = file_design(load_config(work / "design.yaml")).design  # the box's controller, nominal
    doc = d_nom.to_dict()
    f = doc["dynamics"]["force"]
    print(f"  on the nominal surface: zeta_F {f['zeta']:.3g}, d_cert",
          doc["bounds"]["certified_start"]["distance"], "warnings:", [w["name"] for w in doc["warnings"]])  # fmt: skip
    env = yaml.safe_load((work / "design.yaml").read_text())
    r = hforce("export", "design.yaml", "--lang", "c", "--check", "-o", "controller.h", cwd=work)
    print("  " + r.stderr.strip().splitlines()[-1])
    hforce("export", "design.yaml", "--lang", "python", "-o", "controller.py", cwd=work)
    d = doc
    dc = d["bounds"]["certified_start"]["distance"] or 10.0 * d["controller"]["x1_d"]
    rate = float(env["controller"]["rate"])
    out = closed_loop(work / "controller.py", d, rate, -0.9 * dc, 5.0)
    print(f"  closed loop on the true surface from x1 = {-0.9 * dc:.4g} mm at {rate:g} Hz:", out)
    # the controller regulates the measured force, bias included: hforce predicts the force it holds
    k_f, f_d = d["controller"]["k_f"], d["setpoint"]["f_c_d"]
    held = f_d + env["sensor"]["bias"] * (1.0 - k_f) / k_f
    print(
        f"  the force held, predicted by hforce (f_c_d {f_d:.4g} N and the sensor's bias): {held:.4g} N"
    )
    ok = (not out["bounced"]) and out["touched"] and abs(out["final_force"] - held) < 0.02 * held
    print("round trip:", "ok" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())))
