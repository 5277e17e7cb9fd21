"""The robot's sampled loop (:func:`hybridforce.simulation.robot_loop.run_robot`): its promises, not its digits.

1. Ideal limits: at 100 kHz with the ideal robot the sampled loop gives the
   exact method's answers (verdict, impact velocity, switch times, final
   force), and the ideal robot at 1 kHz *is* ``simulate(..., method="sampled")``.
2. An independent reference: :func:`reference_run`, written here from the
   semantics in ``sampled.py``'s docstring and nothing else (no import of its
   internals): the plant m x1'' = u - f_c with Kelvin-Voigt contact, classical
   RK4 with 200 sub-steps per controller sample, surface crossings located
   inside a sub-step by bisection on the RK4 step length, and the controller
   (sensor filter, bias, hybrid law, kappa_P / kappa_F, saturation, a delay of
   whole samples) at the samples. Compared on a parametrised list of
   scenarios: same verdicts, same switch samples, final states close.
3. Semantics: delay in samples = delay in seconds, a filter delays the switch,
   a bias moves it, the actuator limit holds, noise is seeded, events lie on
   their guards.
4. A property over rates (hypothesis): a start the design certifies does not
   bounce at any rate in [200, 5000] Hz and settles within 2 %.

Units: mm, s, N; mass in N s^2/mm (1 kg = 0.001).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridforce.config.load import config_from_mapping
from hybridforce.config.model import default_config
from hybridforce.core.model import LoopParams
from hybridforce.core.robot import Robot, SensorFilter
from hybridforce.simulation.driver import simulate
from hybridforce.simulation.robot_loop import run_robot, simulate_robot
from hybridforce.synthesis.design import design

# ---------------------------------------------------------------------------
# Designs


#: A plausible 2 kg arm (m = 0.002 N s^2/mm): k_p = 800 N/m, k_d = 800 N s/m, a
#: slow, heavily damped approach (about 3.6 mm/s at the surface), force loop at 20 rad/s.
ARM = {"mass": 0.002, "k_p": 0.8, "k_d": 0.8, "force_bandwidth": 20.0}

#: Designs by name: k_c, b_c (default 10, 0.3), f_c_d (default 5), plant mass, controller keys.
DESIGNS: dict[str, dict] = {
    "kc10": {},  # the paper's worked example
    "kc1": {"k_c": 1.0, "f_c_d": 2.0},
    "kc100": {"k_c": 100.0, "f_c_d": 10.0},
    "arm10": dict(ARM),
    "arm100": {"k_c": 100.0, "f_c_d": 10.0, **ARM},
    "arm1": {"k_c": 1.0, "f_c_d": 2.0, "mass": 0.002, "k_p": 0.8, "k_d": 0.3},
}


@functools.cache
def _design(name: str):
    spec = dict(DESIGNS[name])
    env = {"k_c": spec.pop("k_c", 10.0), "b_c": spec.pop("b_c", 0.3)}
    sp = {"f_c_d": spec.pop("f_c_d", 5.0)}
    mass = spec.pop("mass", None)
    mapping: dict = {"environment": env, "setpoint": sp, "controller": spec}
    if mass is not None:
        mapping["plant"] = {"mass": mass}
    d = design(config_from_mapping(mapping, source=name))
    assert d.ok, [c.name for c in d.checks if not c.passed]
    assert d.mass == (1.0 if mass is None else mass)
    return d


@functools.cache
def _default():
    d = design(default_config())
    return d, d.loop_params()


def _jump_times(run) -> list[float]:
    return [e.t for e in run.events if e.kind == "jump"]


def _times(run, kind: str) -> list[float]:
    return [e.t for e in run.events if e.kind == kind]


# ---------------------------------------------------------------------------
# 1. Ideal limits

IDEAL_RATE = 1e5
IDEAL_T = 4.0  # long enough for |f_c - f_c_d| < 1e-6 N from every start below
#: Starts from rest: x0 = (-1, 0), and fractions of the certified distance d.
IDEAL_STARTS = {"x0=(-1,0)": None, "0.05d": 0.05, "0.95d": 0.95}


@functools.cache
def _ideal_pair(fraction: float | None):
    d, p = _default()
    dist = d.certified.distance
    x0 = (-1.0, 0.0) if fraction is None else (-fraction * dist, 0.0)
    assert 0.0 < -x0[0] < dist  # the premise: a start the design certifies
    exact = simulate(p, x0, t_max=IDEAL_T)
    robot = run_robot(p, Robot(rate=IDEAL_RATE), x0, t_max=IDEAL_T, record=False)
    return p, exact, robot


@pytest.mark.parametrize("fraction", IDEAL_STARTS.values(), ids=IDEAL_STARTS.keys())
def test_ideal_limit_gives_the_exact_answers(fraction):
    p, exact, robot = _ideal_pair(fraction)
    h = 1.0 / IDEAL_RATE
    m = exact.metrics
    assert (robot.bounced, robot.bounces, robot.jumps) == (m.bounced, m.bounces, m.jumps)
    assert not robot.bounced and robot.jumps == 1
    assert robot.impact_velocity == pytest.approx(m.impact_velocity, rel=1e-3)
    # jumps at the first sample after the exact switch: within one sample
    te, tr = _jump_times(exact), _jump_times(robot)
    assert len(te) == len(tr)
    for a, b in zip(te, tr):
        assert abs(a - b) <= h * (1 + 1e-9)
    # contacts are located between samples; the sampled command moves them by O(h)
    ce, cr = _times(exact, "contact"), _times(robot, "contact")
    assert len(ce) == len(cr) == 1
    assert abs(ce[0] - cr[0]) <= h
    assert abs(robot.final_force - p.f_c_d) <= 1e-6
    assert abs(m.final_force - p.f_c_d) <= 1e-6


IDEAL_FILTERS = [
    SensorFilter(),
    SensorFilter("moving-average", samples=1),
    SensorFilter("lowpass", coefficient=1.0),
]


@pytest.mark.parametrize("filt", IDEAL_FILTERS, ids=["none", "average-1", "lowpass-a1"])
@pytest.mark.parametrize("x0", [(-1.0, 0.0), (-0.3, 2.0)], ids=["rest", "moving"])
def test_ideal_robot_is_the_sampled_method_bit_for_bit(x0, filt):
    _, p = _default()
    robot = Robot(mass=1.0, rate=1000.0, filter=filt, bias=0.0, u_max=math.inf)
    a = simulate_robot(p, robot, x0, t_max=3.0)
    b = simulate(p, x0, method="sampled", rate=1000.0, t_max=3.0)
    for f in dataclasses.fields(a.arc):
        assert np.array_equal(getattr(a.arc, f.name), getattr(b.arc, f.name)), f.name
    assert a.events == b.events
    assert dataclasses.asdict(a.metrics) == dataclasses.asdict(b.metrics)
    # and run_robot is the same run
    r = run_robot(p, robot, x0, t_max=3.0)
    assert r.events == b.events
    assert r.final_x == b.metrics.final_state
    assert r.final_force == b.metrics.final_force


# ---------------------------------------------------------------------------
# 2. An independent reference


SUBSTEPS = 200  # RK4 sub-steps per controller sample


@dataclass
class RefRun:
    """What the reference reports (units: mm, mm/s, N, s)."""

    jumps: list[float] = field(default_factory=list)
    contacts: list[float] = field(default_factory=list)
    releases: list[float] = field(default_factory=list)
    impact: float | None = None
    bounces: int = 0
    final_x: tuple[float, float] = (0.0, 0.0)
    final_force: float = 0.0
    peak_force: float = 0.0  # largest f_c at the sub-steps and crossings
    peak_penetration: float = 0.0  # largest x1 on the surface side, likewise
    min_contact_force: float | None = None  # smallest f_c at the samples in contact
    settling_time: float | None = None  # from the samples' f_c: 2 % band of f_c_d
    u: list[float] = field(default_factory=list)
    f_meas: list[float] = field(default_factory=list)


def reference_run(
    p,
    *,
    mass: float,
    rate: float,
    x0: tuple[float, float],
    t_max: float,
    delay: int = 0,
    lowpass: float | None = None,
    average: int = 1,
    bias: float = 0.0,
    u_max: float = math.inf,
    substeps: int = SUBSTEPS,
) -> RefRun:
    """The sampled loop, simulated from its definition.

    Plant: m x1'' = u - f_c, f_c = k_c x1 + b_c x2 on the surface side
    (entered when x1 reaches 0 from below, left when it reaches 0 from above),
    0 off it. Integrated by classical RK4 with ``substeps`` steps per sample;
    on a linear ODE one RK4 step is an affine map of (x1, x2, u), which is read
    off the step itself once per side and then applied (the same arithmetic,
    fast). A sub-step whose end is on the other side is bisected on the RK4
    step length (60 halvings), the state put on the surface (x1 = 0 exactly),
    and the rest of the sub-step flown on the new side.

    Controller, at t_k = k / rate: measure f_c + bias, filter it (low-pass
    y += a (x - y), or the mean of the last ``average`` readings, each settled
    on the first reading), the hybrid law on the measured force (q 0 -> 1 when
    f >= gamma2, 1 -> 0 when f <= gamma1), then u = kappa_P or kappa_F on the
    measured force, clipped to [-u_max, u_max]. The command of sample k acts on
    [t_(k+delay), t_(k+delay+1)); before the first one arrives, u_0 is held.
    """
    kc, bc = p.k_c, p.b_c
    h = 1.0 / rate
    hs = h / substeps
    n = round(t_max * rate)

    def rk4(x1, x2, u, dt, side):
        def acc(a, b):
            return (u - (kc * a + bc * b if side else 0.0)) / mass

        k1x, k1v = x2, acc(x1, x2)
        k2x, k2v = x2 + 0.5 * dt * k1v, acc(x1 + 0.5 * dt * k1x, x2 + 0.5 * dt * k1v)
        k3x, k3v = x2 + 0.5 * dt * k2v, acc(x1 + 0.5 * dt * k2x, x2 + 0.5 * dt * k2v)
        k4x, k4v = x2 + dt * k3v, acc(x1 + dt * k3x, x2 + dt * k3v)
        return (
            x1 + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
            x2 + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
        )

    maps = {}
    for side in (False, True):
        a11, a21 = rk4(1.0, 0.0, 0.0, hs, side)
        a12, a22 = rk4(0.0, 1.0, 0.0, hs, side)
        c1, c2 = rk4(0.0, 0.0, 1.0, hs, side)
        maps[side] = (a11, a12, a21, a22, c1, c2)

    def across(x1, side):
        return x1 <= 0.0 if side else x1 >= 0.0

    out = RefRun()
    x1, x2 = float(x0[0]), float(x0[1])
    side = x1 >= 0.0
    touched = side
    q = 0
    y = None
    raws: list[float] = []
    sent: list[float] = []
    f_true: list[float | None] = []  # None: off the surface
    peak_f = peak_x = 0.0
    for k in range(n):
        t = k * h
        f_true.append(kc * x1 + bc * x2 if side else None)
        raw = (kc * x1 + bc * x2 if side else 0.0) + bias
        raws.append(raw)
        if lowpass is not None:
            y = raw if y is None else y + lowpass * (raw - y)
            fm = y
        else:
            fm = sum(raws[max(0, k - i)] for i in range(average)) / average
        if q == 0 and fm >= p.gamma2:
            q = 1
            out.jumps.append(t)
        elif q == 1 and fm <= p.gamma1:
            q = 0
            out.jumps.append(t)
        if q == 0:
            u = -p.k_p * (x1 - p.x1_d) - p.k_d * x2
        else:
            u = fm + p.k_f * (p.f_c_d - fm)
        u = min(max(u, -u_max), u_max)
        out.u.append(u)
        out.f_meas.append(fm)
        sent.append(u)
        uc = sent[max(0, k - delay)]
        for i in range(substeps):
            a11, a12, a21, a22, c1, c2 = maps[side]
            y1 = a11 * x1 + a12 * x2 + c1 * uc
            y2 = a21 * x1 + a22 * x2 + c2 * uc
            if not ((y1 <= 0.0) if side else (y1 >= 0.0)):
                x1, x2 = y1, y2
                if side:
                    f = kc * x1 + bc * x2
                    if f > peak_f:
                        peak_f = f
                    if x1 > peak_x:
                        peak_x = x1
                continue
            left = hs  # a crossing in this sub-step
            while left > 0.0:
                z1, z2 = rk4(x1, x2, uc, left, side)
                if not across(z1, side):
                    x1, x2 = z1, z2
                    if side:
                        peak_f, peak_x = max(peak_f, kc * x1 + bc * x2), max(peak_x, x1)
                    break
                lo, hi = 0.0, left
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    if across(rk4(x1, x2, uc, mid, side)[0], side):
                        hi = mid
                    else:
                        lo = mid
                v = rk4(x1, x2, uc, hi, side)[1]
                tc = t + i * hs + (hs - left) + hi
                if side:
                    out.releases.append(tc)
                    out.bounces += touched
                else:
                    out.contacts.append(tc)
                    if out.impact is None:
                        out.impact = v
                    touched = True
                side = not side
                x1, x2 = 0.0, v
                if side:
                    peak_f = max(peak_f, bc * v)
                left -= hi
    out.peak_force, out.peak_penetration = peak_f, peak_x
    out.final_x = (x1, x2)
    out.final_force = kc * x1 + bc * x2 if side else 0.0
    f_true.append(out.final_force if side else None)
    touching = [f for f in f_true if f is not None]
    out.min_contact_force = min(touching) if touching else None
    band = [f is not None and abs(f - p.f_c_d) <= 0.02 * p.f_c_d for f in f_true]
    if band[-1]:
        out.settling_time = (max((k for k, ok in enumerate(band) if not ok), default=-1) + 1) * h
    return out


@dataclass(frozen=True)
class Scenario:
    design: str
    rate: float
    x0: tuple[float, float] = (-1.0, 0.0)
    delay: int = 0
    cutoff: float | None = None
    coefficient: float | None = None
    average: int | None = None
    bias: float = 0.0
    u_max: float = math.inf
    saturates: bool = False  # whether u_max is reached (the case is meant to test it)
    t_max: float = 3.0

    @property
    def id(self) -> str:
        parts = [self.design, f"{self.rate:g}Hz", f"x0={self.x0[0]:g},{self.x0[1]:g}"]
        if self.delay:
            parts.append(f"D{self.delay}")
        if self.cutoff is not None:
            parts.append(f"lp{self.cutoff:g}Hz")
        if self.coefficient is not None:
            parts.append(f"lp-a{self.coefficient:g}")
        if self.average is not None:
            parts.append(f"ma{self.average}")
        if self.bias:
            parts.append(f"bias{self.bias:+g}")
        if math.isfinite(self.u_max):
            parts.append(f"umax{self.u_max:g}")
        return "-".join(parts)

    def robot(self, mass: float) -> Robot:
        if self.cutoff is not None:
            filt = SensorFilter("lowpass", cutoff=self.cutoff)
        elif self.coefficient is not None:
            filt = SensorFilter("lowpass", coefficient=self.coefficient)
        elif self.average is not None:
            filt = SensorFilter("moving-average", samples=self.average)
        else:
            filt = SensorFilter()
        return Robot(
            mass=mass,
            rate=float(self.rate),
            delay_samples=float(self.delay) if self.delay else None,
            filter=filt,
            bias=self.bias,
            u_max=self.u_max,
        )

    def lowpass_a(self) -> float | None:
        if self.cutoff is not None:
            return 1.0 - math.exp(-2.0 * math.pi * self.cutoff / self.rate)
        return self.coefficient


SCENARIOS = [
    # the worked example (m = 1, k_c = 10)
    Scenario("kc10", 1000),
    Scenario("kc10", 100),
    Scenario("kc10", 100, delay=3),  # bounces: a 30 ms delay at 100 Hz
    Scenario("kc10", 2000, delay=3),
    Scenario("kc10", 500, delay=1, cutoff=30.0),
    Scenario("kc10", 1000, x0=(-0.5, 0.0), coefficient=0.2),
    Scenario("kc10", 1000, average=1),
    Scenario("kc10", 1000, average=5),
    Scenario("kc10", 2000, average=20),
    Scenario("kc10", 1000, bias=0.5),
    Scenario("kc10", 1000, bias=-0.3),
    Scenario("kc10", 1000, bias=2.5),  # above gamma2: switches in free air
    Scenario("kc10", 1000, u_max=3.0, saturates=True),  # bounces
    Scenario("kc10", 1000, u_max=1000.0),
    Scenario("kc10", 1000, x0=(-0.5, 3.0)),
    Scenario("kc10", 1000, x0=(-0.2, 8.0)),
    # soft (k_c = 1) and stiff (k_c = 100) surfaces
    Scenario("kc1", 200),
    Scenario("kc1", 200, average=10, bias=0.2),  # chatters: 5 switches
    Scenario("kc100", 2000, x0=(-0.05, 0.0)),
    Scenario("kc100", 1000, x0=(-0.05, 0.0), delay=2, cutoff=50.0),  # bounces
    Scenario("kc100", 1000, x0=(-0.05, 0.5), u_max=8.0, saturates=True),
    # a 2 kg arm
    Scenario("arm10", 1000),
    Scenario("arm10", 2000, delay=2),
    Scenario("arm10", 500, cutoff=50.0),
    Scenario("arm10", 1000, x0=(-0.5, 10.0), average=10, bias=0.3),
    Scenario("arm10", 1000, u_max=2.0, saturates=True),
    Scenario("arm100", 2000, x0=(-0.5, 0.0)),
    Scenario("arm100", 1000, x0=(-0.5, 0.0), delay=1, coefficient=0.5),
    Scenario("arm1", 1000),
]

#: Final-state tolerance, reference vs run_robot: |dx1| <= 1e-8 (1 + |x1|) mm and
#: |dx2| <= 1e-7 (1 + |x2|) mm/s (observed: 5e-11 mm and 4e-9 mm/s at worst).
X1_TOL, X2_TOL = 1e-8, 1e-7


@functools.cache
def _scenario_runs(s: Scenario):
    d = _design(s.design)
    p = d.loop_params()
    run = run_robot(p, s.robot(d.mass), s.x0, t_max=s.t_max)
    ref = reference_run(
        p,
        mass=d.mass,
        rate=s.rate,
        x0=s.x0,
        t_max=s.t_max,
        delay=s.delay,
        lowpass=s.lowpass_a(),
        average=s.average or 1,
        bias=s.bias,
        u_max=s.u_max,
    )
    return p, run, ref


def test_scenarios_cover_the_ranges():
    assert len(SCENARIOS) >= 20
    assert len({s.id for s in SCENARIOS}) == len(SCENARIOS)
    rates = {s.rate for s in SCENARIOS}
    assert min(rates) == 100 and max(rates) == 2000
    assert {_design(s.design).mass for s in SCENARIOS} == {1.0, 0.002}
    assert {s.delay for s in SCENARIOS} == {0, 1, 2, 3}
    assert any(s.cutoff for s in SCENARIOS) and any(s.coefficient for s in SCENARIOS)
    assert {s.average for s in SCENARIOS} >= {1, 20}
    assert any(s.bias > 0 for s in SCENARIOS) and any(s.bias < 0 for s in SCENARIOS)
    assert any(s.saturates for s in SCENARIOS)
    assert any(math.isfinite(s.u_max) and not s.saturates for s in SCENARIOS)
    assert any(s.x0[1] != 0 for s in SCENARIOS) and any(s.x0[1] == 0 for s in SCENARIOS)
    assert {_design(s.design).k_c for s in SCENARIOS} == {1.0, 10.0, 100.0}
    # and the list is not all alike: some bounce, some switch more than once
    verdicts = {(_scenario_runs(s)[1].bounced, _scenario_runs(s)[1].jumps) for s in SCENARIOS}
    assert any(b for b, _ in verdicts) and any(not b for b, _ in verdicts)
    assert any(j > 1 for _, j in verdicts)


@pytest.mark.parametrize("s", SCENARIOS, ids=lambda s: s.id)
def test_robot_loop_matches_the_independent_reference(s):
    p, run, ref = _scenario_runs(s)
    h = 1.0 / s.rate
    assert (run.bounced, run.bounces, run.jumps) == (ref.bounces > 0, ref.bounces, len(ref.jumps))
    jt = _jump_times(run)
    assert len(jt) == len(ref.jumps)
    for a, b in zip(jt, ref.jumps):
        assert abs(a - b) <= h * (1 + 1e-9)
    ct, rt = _times(run, "contact"), _times(run, "release")
    assert len(ct) == len(ref.contacts) and len(rt) == len(ref.releases)
    for a, b in zip(ct + rt, ref.contacts + ref.releases):
        assert abs(a - b) <= 1e-8  # located inside a sample, far finer than h
    if ref.impact is None:
        assert run.impact_velocity is None
    else:
        assert run.impact_velocity == pytest.approx(ref.impact, rel=1e-8)
    (x1, x2), (y1, y2) = run.final_x, ref.final_x
    assert abs(x1 - y1) <= X1_TOL * (1 + abs(y1))
    assert abs(x2 - y2) <= X2_TOL * (1 + abs(y2))
    scale = max(1.0, p.f_c_d)
    assert abs(run.final_force - ref.final_force) <= 1e-7 * scale
    # the run's maxima are exact over each interval, the reference's on its sub-steps (lower,
    # but for the reference's own error, ~1e-11)
    assert ref.peak_force * (1 - 1e-9) <= run.peak_force <= ref.peak_force * (1 + 1e-6)
    assert ref.peak_penetration * (1 - 1e-9) <= run.peak_penetration
    assert run.peak_penetration <= ref.peak_penetration * (1 + 1e-6)
    assert run.min_contact_force == pytest.approx(ref.min_contact_force, rel=1e-7, abs=1e-7 * scale)
    if ref.settling_time is None:
        assert run.settling_time is None
    else:
        assert run.settling_time == pytest.approx(ref.settling_time, abs=1e-9)
    # the measured force and the command at every sample
    n = len(ref.u)
    assert np.allclose(run.f_meas[:n], ref.f_meas, rtol=1e-7, atol=1e-7 * scale)
    assert np.allclose(run.u[:n], ref.u, rtol=1e-7, atol=1e-7 * scale)
    if s.saturates:
        assert np.max(np.abs(ref.u)) == s.u_max
    elif math.isfinite(s.u_max):
        assert np.max(np.abs(ref.u)) < s.u_max


def test_reference_is_converged_in_its_substeps():
    """Halving the reference's sub-steps changes nothing the comparison looks at."""
    s = Scenario("arm100", 1000, x0=(-0.5, 0.0), delay=1, coefficient=0.5)
    p, _, fine = _scenario_runs(s)
    d = _design(s.design)
    coarse = reference_run(
        p, mass=d.mass, rate=s.rate, x0=s.x0, t_max=s.t_max, delay=s.delay,
        lowpass=s.coefficient, substeps=SUBSTEPS // 2,
    )  # fmt: skip
    assert coarse.jumps == fine.jumps
    assert abs(coarse.final_x[0] - fine.final_x[0]) <= 1e-10
    assert abs(coarse.final_x[1] - fine.final_x[1]) <= 1e-8


#: A 2 kg arm pushed with a nearly constant 5 N (k_p x1_d, k_d = 0) onto a stiff, lightly
#: damped surface (k_c = 1e4 N/mm): it bounces 24 times, ever faster, before it rests at
#: x1 = u / k_c = 5e-4 mm. The thresholds are out of reach: q stays 0, only the plant acts.
CHATTER = LoopParams(
    k_c=1e4, b_c=0.3, k_p=0.01, k_d=0.0, k_f=0.1, x1_d=500.0, f_c_d=5.0, gamma1=1e5, gamma2=2e5,
    mass=0.002,
)  # fmt: skip


def _check_chatter(rate: float) -> None:
    x0, t_max = (-0.2, 0.0), 0.5
    run = run_robot(CHATTER, Robot(mass=0.002, rate=rate), x0, t_max=t_max)
    ref = reference_run(CHATTER, mass=0.002, rate=rate, x0=x0, t_max=t_max, substeps=4000)
    assert ref.bounces == 24 and not ref.jumps
    assert run.bounces == ref.bounces
    crossings = sorted(_times(run, "contact") + _times(run, "release"))
    assert len(crossings) == len(ref.contacts) + len(ref.releases)
    for a, b in zip(crossings, sorted(ref.contacts + ref.releases)):
        assert abs(a - b) <= 1e-6
    assert abs(run.final_x[0] - ref.final_x[0]) <= 1e-7
    assert abs(run.final_x[1] - ref.final_x[1]) <= 1e-6


def test_many_crossings_per_sample_at_100_hz():
    """Up to 7 contacts and releases in one 10 ms interval: all located, the flow goes on."""
    _check_chatter(100.0)


@pytest.mark.parametrize("rate", [10.0, 20.0])
def test_many_crossings_per_sample_at_low_rates(rate):
    """10 to 21 contacts and releases in one interval (a 2 kg arm on a stiff surface at 10-20 Hz): all located."""
    _check_chatter(rate)


# ---------------------------------------------------------------------------
# 3. Semantics


@pytest.mark.parametrize(
    "rate, samples, seconds",
    [(1000.0, 2, 0.002), (300.0, 3, 0.01), (250.0, 1, 0.004), (700.0, 3, 3 / 700)],
)
def test_delay_in_samples_equals_delay_in_seconds(rate, samples, seconds):
    _, p = _default()
    a = run_robot(p, Robot(rate=rate, delay_samples=float(samples)), (-1.0, 0.0), t_max=2.0)
    b = run_robot(p, Robot(rate=rate, delay=seconds), (-1.0, 0.0), t_max=2.0)
    assert a.events == b.events
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u)
    # and a delay of whole samples is a shift of the applied command
    c = run_robot(p, Robot(rate=rate), (-1.0, 0.0), t_max=2.0)
    assert a.events != c.events


@given(rate=st.integers(100, 3000), samples=st.integers(0, 3))
@settings(max_examples=20, deadline=None)
def test_delay_written_in_seconds_snaps_to_whole_samples(rate, samples):
    """A delay written as a 12-digit decimal of N/rate is N samples, not N samples and a sliver."""
    _, p = _default()
    seconds = float(f"{samples / rate:.12g}")
    a = run_robot(p, Robot(rate=float(rate), delay_samples=float(samples)), (-1.0, 0.0), t_max=1.0)
    b = run_robot(p, Robot(rate=float(rate), delay=seconds), (-1.0, 0.0), t_max=1.0)
    assert a.events == b.events
    assert np.array_equal(a.x, b.x)


def _first_jump(robot: Robot, x0=(-1.0, 0.0), t_max=2.0) -> float:
    _, p = _default()
    run = run_robot(p, robot, x0, t_max=t_max)
    return _jump_times(run)[0]


@pytest.mark.parametrize(
    "filt",
    [SensorFilter("lowpass", cutoff=30.0), SensorFilter("moving-average", samples=20)],
    ids=["lowpass-30Hz", "average-20"],
)
def test_sensor_filter_delays_the_switch(filt):
    plain = _first_jump(Robot(rate=1000.0))
    filtered = _first_jump(Robot(rate=1000.0, filter=filt))
    assert filtered > plain + 1e-3  # later by more than one sample


def test_bias_moves_the_switch():
    none = _first_jump(Robot(rate=1000.0))
    assert _first_jump(Robot(rate=1000.0, bias=0.5)) < none
    assert _first_jump(Robot(rate=1000.0, bias=-0.5)) > none


@pytest.mark.parametrize("extra", [0.0, 0.5])
def test_bias_at_or_above_gamma2_switches_at_once_in_free_air(extra):
    _, p = _default()
    run = run_robot(p, Robot(rate=1000.0, bias=p.gamma2 + extra), (-1.0, 0.0), t_max=1.0)
    first = run.events[0]
    assert (first.kind, first.t, first.q) == ("jump", 0.0, 1)
    assert first.x == (-1.0, 0.0)  # in free air, at the start
    assert run.q[0] == 1


@given(u_max=st.floats(0.2, 60.0))
@settings(max_examples=20, deadline=None)
def test_actuator_limit_holds_at_every_sample(u_max):
    _, p = _default()
    run = run_robot(p, Robot(rate=500.0, u_max=u_max), (-1.0, 0.0), t_max=2.0)
    assert np.all(np.abs(run.u) <= u_max)
    free = run_robot(p, Robot(rate=500.0), (-1.0, 0.0), t_max=2.0)
    if np.max(np.abs(free.u)) > u_max:  # the limit binds: it is reached
        assert np.max(np.abs(run.u)) == u_max


def test_noise_is_deterministic_in_its_seed():
    _, p = _default()
    robot = Robot(rate=1000.0, filter=SensorFilter("lowpass", cutoff=100.0))

    def go(seed):
        return run_robot(p, robot, (-1.0, 0.0), t_max=1.5, sigma=0.05, sigma_x=1e-3, seed=seed)

    a, b, c = go(7), go(7), go(8)
    for f in ("t", "x", "q", "f_true", "f_meas", "u"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert a.events == b.events
    assert not np.array_equal(a.f_meas, c.f_meas)
    assert not np.array_equal(a.x, c.x)
    # sigma = 0: the seed does not matter
    q0 = run_robot(p, robot, (-1.0, 0.0), t_max=1.5, seed=1)
    q1 = run_robot(p, robot, (-1.0, 0.0), t_max=1.5, seed=2)
    assert np.array_equal(q0.x, q1.x)


@pytest.mark.parametrize(
    "robot, x0",
    [
        (Robot(rate=1000.0, u_max=3.0), (-1.0, 0.0)),  # contact, bounce, release, re-contact
        (Robot(rate=100.0, delay_samples=3.0), (-1.0, 0.0)),
        (Robot(rate=700.0, filter=SensorFilter("moving-average", samples=7)), (-0.2, 8.0)),
    ],
    ids=["saturated", "delayed", "averaged"],
)
def test_events_lie_on_their_guards(robot, x0):
    _, p = _default()
    run = run_robot(p, robot, x0, t_max=3.0)
    h = 1.0 / robot.rate
    kinds = [e.kind for e in run.events]
    assert "contact" in kinds and "jump" in kinds
    for e in run.events:
        if e.kind in ("contact", "release"):
            assert e.x[0] == 0.0
            assert e.x[1] > 0.0 if e.kind == "contact" else e.x[1] < 0.0
        else:
            assert e.kind == "jump"
            k = round(e.t * robot.rate)
            assert e.t == k * h  # at a sample, exactly
            assert run.t[k] == e.t and run.q[k] == e.q
            f = run.f_meas[k]
            assert f >= p.gamma2 if e.q == 1 else f <= p.gamma1
            assert (run.q[k - 1] if k else 0) != e.q  # the mode before the sample (q0 = 0)
    assert sorted(e.t for e in run.events) == [e.t for e in run.events]


# ---------------------------------------------------------------------------
# 4. Properties over parameter ranges


@given(rate=st.floats(200.0, 5000.0), fraction=st.floats(0.02, 1.0))
@settings(max_examples=20, deadline=None)
def test_certified_start_does_not_bounce_at_high_rates(rate, fraction):
    d, p = _default()
    x0 = (-fraction * d.certified.distance, 0.0)
    run = run_robot(p, Robot(rate=rate), x0, t_max=3.0, record=False)
    assert not run.bounced
    assert run.jumps == 1
    assert run.termination == "t_max"
    assert run.settling_time is not None
    assert abs(run.final_force - p.f_c_d) <= 0.02 * p.f_c_d


@pytest.mark.parametrize("rate_file", [{"rate": 1000.0}, {"rate": 500.0, "delay_samples": 1}])
def test_a_run_that_needs_no_samples_keeps_none(rate_file):
    """simulate's JSON needs no samples: the sampled run's memory does not grow with t_max."""
    import tracemalloc

    from hybridforce import simulate_file
    from hybridforce.config import config_from_mapping

    cfg = config_from_mapping(
        {
            "environment": {"k_c": 10.0, "b_c": 0.3},
            "setpoint": {"f_c_d": 5.0},
            "controller": rate_file,
        }
    )
    peaks = []
    for t_max in (100.0, 10000.0):
        tracemalloc.start()
        run = simulate_file(cfg, t_max=t_max, dense=False)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        assert run.method == "sampled" and len(run.result.arc.dense_t) < 10  # the crossings only
        assert run.result.arc.t[-1] == pytest.approx(t_max)
    assert peaks[1] < 2.0 * peaks[0] + 1e6, peaks
