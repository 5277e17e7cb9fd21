"""``hforce identify``: fits checked against an independent simulation, bad logs, -o into design.

The logs come from an independent simulation: scipy's ``solve_ivp`` of a mass
pressed by a PD force onto a surface whose contact law is written here (not
the tool's engine), with force noise, a sensor bias and an offset surface;
some logs press once, others approach and bounce off several times.
"""

from __future__ import annotations

import functools
import json
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

from hybridforce.cli.app import app
from hybridforce.config.log_file import read_log
from hybridforce.studies.identify import identify

DOCS = Path(__file__).resolve().parents[1] / "docs"
SURFACE, BIAS, SIGMA = 3.7, 0.3, 0.05
KV = {"k_c": 5.0, "b_c": 0.05}
HC = {"k": 4.0, "n": 1.5, "alpha": 0.02}


def _runner() -> CliRunner:
    try:
        return CliRunner(mix_stderr=False)  # type: ignore[call-arg]
    except TypeError:
        return CliRunner()


RUNNER = _runner()


def run(*args):
    return RUNNER.invoke(app, [str(a) for a in args])


@functools.cache
def trajectory(model: str, presses: int, rate: float = 400.0, duration: float = 2.0):
    """(t, x, v, f) without noise: a 2 kg mass under a PD force towards a moving reference."""
    m, kp, kd = 0.002, 2.0, 0.15

    def contact(x, v):
        d = x - SURFACE
        if d < 0:
            return 0.0
        if model == "kelvin-voigt":  # eq. (5): it can pull
            return KV["k_c"] * d + KV["b_c"] * v
        return max(0.0, HC["k"] * d ** HC["n"] * (1 + 1.5 * HC["alpha"] * v))

    def reference(t):
        return SURFACE - 2.0 + 6.0 * (0.5 - 0.5 * np.cos(2 * np.pi * presses * t / duration))

    def rhs(t, y):
        x, v = y
        return [v, (kp * (reference(t) - x) - kd * v - contact(x, v)) / m]

    t = np.arange(0.0, duration, 1.0 / rate)
    sol = solve_ivp(
        rhs, (0, duration), [SURFACE - 2.0, 0.0], t_eval=t, max_step=2e-4, rtol=1e-8, atol=1e-10
    )
    x, v = sol.y
    return t, x, v, np.array([contact(a, b) for a, b in zip(x, v, strict=True)])


def make_log(path: Path, model="kelvin-voigt", presses=1, seed=0, with_v=True, **kw) -> Path:
    t, x, v, f = trajectory(model, presses, **kw)
    f = f + BIAS + SIGMA * np.random.default_rng(seed).standard_normal(len(f))
    write_csv(path, {"t": t, "x": x, "f": f, **({"v": v} if with_v else {})})
    return path


def write_csv(path: Path, cols: dict) -> None:
    names = list(cols)
    rows = [",".join(names)]
    rows += [",".join(repr(float(cols[n][i])) for n in names) for i in range(len(cols[names[0]]))]
    path.write_text("\n".join(rows) + "\n")


# ---------------------------------------------------------------------------
# estimates


@pytest.mark.parametrize("presses", [1, 5], ids=["one press", "five bounces"])
def test_kelvin_voigt_estimates(tmp_path: Path, presses: int) -> None:
    r = identify(read_log(str(make_log(tmp_path / "kv.csv", presses=presses))), n_boot=50)
    assert r.model == "kelvin-voigt"  # auto picks the model that made the data
    p = r.fit.params
    assert p["k_c"] == pytest.approx(KV["k_c"], rel=0.02)
    assert p["b_c"] == pytest.approx(KV["b_c"], rel=0.1)
    assert r.fit.surface == pytest.approx(SURFACE, abs=0.02)
    assert r.fit.bias == pytest.approx(BIAS, abs=0.02)
    assert r.noise_sigma == pytest.approx(SIGMA, rel=0.2)
    assert r.n_segments == presses
    assert r.bootstrap == ("segments" if presses >= 5 else "residuals")


@pytest.mark.parametrize("presses", [1, 5], ids=["one press", "five bounces"])
def test_hunt_crossley_estimates(tmp_path: Path, presses: int) -> None:
    log = make_log(tmp_path / "hc.csv", model="hunt-crossley", presses=presses)
    r = identify(read_log(str(log)), n_boot=30)
    assert r.model == "hunt-crossley"
    p = r.fit.params
    assert p["k"] == pytest.approx(HC["k"], rel=0.05)
    assert p["n"] == pytest.approx(HC["n"], abs=0.05)
    assert p["alpha"] == pytest.approx(HC["alpha"], rel=0.1)
    assert r.fit.surface == pytest.approx(SURFACE, abs=0.03)
    assert r.fit.bias == pytest.approx(BIAS, abs=0.02)
    assert r.fits["hunt-crossley"].bic < r.fits["kelvin-voigt"].bic
    assert set(r.ci["kelvin-voigt"]) == {"k_c", "b_c"}  # the nominal surface's CI, for --box


def test_savitzky_golay_velocity_when_the_log_has_none(tmp_path: Path) -> None:
    r = identify(read_log(str(make_log(tmp_path / "kv.csv", with_v=False))), n_boot=20)
    assert r.velocity == "savgol"
    assert r.fit.params["k_c"] == pytest.approx(KV["k_c"], rel=0.03)
    assert r.fit.params["b_c"] == pytest.approx(KV["b_c"], rel=0.2)


@pytest.mark.parametrize("model, keys", [("kelvin-voigt", KV), ("hunt-crossley", HC)])
def test_95_percent_intervals_cover_the_truth(tmp_path: Path, model: str, keys: dict) -> None:
    # 50 seeds, as the issue asks. Measured with n_boot 100: Kelvin-Voigt 98 % and 98 %,
    # Hunt-Crossley k 90 %, n 88 %, alpha 94 %: its percentile intervals run a little narrow on
    # a nonlinear fit. The bound below is the 1 % binomial tail of 50 draws at 0.95 (0.86).
    seeds = range(50)
    hits = {k: 0 for k in keys}
    for seed in seeds:
        log = make_log(tmp_path / "c.csv", model=model, seed=seed, duration=1.0)
        r = identify(read_log(str(log)), model=model, seed=seed, n_boot=100)
        for k, truth in keys.items():
            lo, hi = r.ci[model][k]
            hits[k] += lo <= truth <= hi
    coverage = {k: h / len(seeds) for k, h in hits.items()}
    assert all(c >= 0.86 for c in coverage.values()), coverage


# ---------------------------------------------------------------------------
# the command


def test_cli_json_is_deterministic_and_documented(tmp_path: Path) -> None:
    log = make_log(tmp_path / "kv.csv")
    a = run("identify", log, "--json", "--seed", "3", "--boot", "30")
    b = run("identify", log, "--json", "--seed", "3", "--boot", "30")
    assert a.exit_code == 0, a.stderr
    assert a.stdout == b.stdout
    doc = json.loads(a.stdout)["identify"]
    for key in (
        "model", "params", "ci", "residual_rms", "noise_sigma", "bias", "surface",
        "n_samples", "n_contact_samples", "n_segments", "aic", "bic", "alternatives",
    ):  # fmt: skip
        assert key in doc
    assert doc["model"] == "kelvin-voigt"
    assert set(doc["ci"]) == set(doc["params"]) == {"k_c", "b_c"}
    text = (DOCS / "json.md").read_text(encoding="utf-8")
    [section] = [p for p in text.split("\n## ")[1:] if p.startswith("`hforce identify --json`")]
    documented = {w for s in re.findall(r"`([^`]*)`", section) for w in re.findall(r"\w+", s)}
    missing = [k for k in doc if k not in documented]
    missing += [k for k in doc["alternatives"]["hunt-crossley"] if k not in documented]
    assert not missing


def test_columns_units_and_normal(tmp_path: Path) -> None:
    t, x, v, f = trajectory("kelvin-voigt", 1)
    f = f + BIAS + SIGMA * np.random.default_rng(0).standard_normal(len(f))
    write_csv(tmp_path / "si.csv", {"time": t, "z": -x / 1000, "fz": f, "vz": -v / 1000})
    result = run(
        "identify", tmp_path / "si.csv", "--columns", "t=time,x=z,f=fz,v=vz", "--units", "si",
        "--normal", "-1", "--json", "--boot", "20",
    )  # fmt: skip
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)["identify"]
    assert doc["params"]["k_c"] == pytest.approx(KV["k_c"], rel=0.02)
    assert doc["surface"] == pytest.approx(-SURFACE / 1000, abs=2e-5)  # the log's units and sign


@pytest.mark.parametrize("model", ["kelvin-voigt", "hunt-crossley"])
def test_output_is_read_by_design(tmp_path: Path, model: str) -> None:
    log = make_log(tmp_path / "log.csv", model=model, presses=5)
    env = tmp_path / "env.yaml"
    result = run("identify", log, "-o", env, "--boot", "20")
    assert result.exit_code == 0, result.stderr
    text = env.read_text()
    assert "median steady contact force" in text and f"model: {model}" in text
    design = run("design", env, "--json", "--no-rate-min")
    assert design.exit_code in (0, 1), design.stderr
    doc = json.loads(design.stdout)
    assert doc["environment"]["k_c"] == pytest.approx(5.0, rel=0.1)


def test_box_gives_one_robust_design(tmp_path: Path) -> None:
    env = tmp_path / "box.yaml"
    result = run(
        "identify", make_log(tmp_path / "l.csv"), "--box", "0.95", "-o", env, "--boot", "30"
    )
    assert result.exit_code == 0, result.stderr
    assert re.search(r"k_c: \[[\d.e-]+, [\d.e-]+\]", env.read_text())
    design = run("design", env)
    assert design.exit_code in (0, 1), design.stderr
    assert "error" not in design.stderr


def test_fd_sets_the_setpoint(tmp_path: Path) -> None:
    env = tmp_path / "env.yaml"
    result = run("identify", make_log(tmp_path / "l.csv"), "--fd", "4", "-o", env, "--boot", "20")
    assert result.exit_code == 0, result.stderr
    assert "f_c_d: 4.0" in env.read_text()


def test_plot(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    png = tmp_path / "fit.png"
    result = run("identify", make_log(tmp_path / "l.csv"), "--plot", png, "--boot", "20")
    assert result.exit_code == 0, result.stderr
    assert png.read_bytes()[:4] == b"\x89PNG"


# ---------------------------------------------------------------------------
# bad logs: one line, exit 2, naming the file and the line


def _bad(tmp_path: Path, kind: str) -> tuple[Path, int]:
    """A bad log of a kind, and the line its message must name."""
    path = tmp_path / f"{kind}.csv"
    t, x, v, f = trajectory("kelvin-voigt", 1)
    f = f + BIAS + SIGMA * np.random.default_rng(0).standard_normal(len(f))
    cols = {"t": t, "x": x, "f": f}
    write_csv(path, cols)
    lines = path.read_text().splitlines()
    if kind == "no header":
        lines = lines[1:]
        line = 1
    elif kind == "missing column":
        lines[0] = "t,x,force"
        line = 1
    elif kind in ("text", "nan", "inf"):
        cell = {"text": "abc", "nan": "nan", "inf": "inf"}[kind]
        parts = lines[40].split(",")
        lines[40] = ",".join([parts[0], parts[1], cell])
        line = 41
    elif kind == "time not increasing":
        parts = lines[60].split(",")
        lines[60] = ",".join(["0.0", *parts[1:]])
        line = 61
    elif kind == "no contact":
        rng = np.random.default_rng(1)
        lines = ["t,x,f"] + [
            f"{float(t[i])!r},{float(x[i])!r},{float(BIAS + SIGMA * rng.standard_normal())!r}"
            for i in range(200)
        ]
        line = None
    elif kind == "few contact samples":
        keep = np.flatnonzero(x < SURFACE + 0.05)[:400]
        lines = ["t,x,f"] + [lines[i + 1] for i in keep if x[i] < SURFACE or i % 10 == 0]
        lines = lines[:1] + sorted(lines[1:], key=lambda s: float(s.split(",")[0]))
        line = None
    elif kind == "clipped":
        top = np.quantile(f, 0.8)
        lines = ["t,x,f"] + [
            f"{float(t[i])!r},{float(x[i])!r},{float(min(f[i], top))!r}" for i in range(len(t))
        ]
        line = 2 + int(np.flatnonzero(np.minimum(f, top) == top)[0])
    path.write_text("\n".join(lines) + "\n")
    return path, line


@pytest.mark.parametrize(
    "kind",
    ["no header", "missing column", "text", "nan", "inf", "time not increasing", "no contact",
     "few contact samples", "clipped"],
)  # fmt: skip
def test_bad_logs_are_exit_2_with_one_line(tmp_path: Path, kind: str) -> None:
    path, line = _bad(tmp_path, kind)
    result = run("identify", path, "--boot", "20")
    assert result.exit_code == 2, (kind, result.stdout, result.stderr)
    [message] = result.stderr.strip().splitlines()
    assert message.startswith(f"hforce: error: {path}:"), message
    if line is not None:
        assert message.startswith(f"hforce: error: {path}:{line}:"), message
    else:
        assert re.match(rf"hforce: error: {re.escape(str(path))}:\d+: ", message), message


def test_commands_page_names_every_option() -> None:
    import typer.main

    text = (DOCS / "commands.md").read_text(encoding="utf-8")
    [usage] = [ln for ln in text.splitlines() if ln.startswith("| `hforce identify ")]
    cmd = typer.main.get_command(app).commands["identify"]  # type: ignore[attr-defined]
    for param in cmd.params:
        names = [o for o in param.opts if o.startswith("-") and o not in ("--help", "-h")]
        if names:
            assert any(re.search(rf"{re.escape(n)}(?![\w-])", usage) for n in names), names
