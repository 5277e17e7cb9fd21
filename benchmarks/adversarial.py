"""An adversarial recount: hforce tried as a hostile user would, and each outcome judged.

    python benchmarks/adversarial.py [--quick] [--json] [--timeout S] [--only CLASS]

Each case is one command line run in a scratch directory, as a subprocess,
with a time limit (default 120 s) and a 4 GiB address-space limit. A case is
**clean** when:

* it ends within the limit, with exit code 0, 1, 2 or 141;
* no traceback is printed;
* with exit code 2, every stderr line is one problem, ``hforce: error: ...``
  (a file with two problems names both; lines of "note:" or "warning:" are
  allowed);
* no input file changed (bytes and inode).

The classes (``--only``):

* ``outputs``: every output flag of every command named as an input (same
  path, a hard link, a symlink), a directory, a trailing slash, a read-only
  file, a symlink loop, a name too long;
* ``values``: every numeric key of the schema below its range, above it,
  NaN, inf, a string, a list, null;
* ``extremes``: every numeric key at each end of its range (and the products
  the issue names: rate x t_max, cutoff, delay at the rate, tiny mass with
  Hunt-Crossley), for design, verify and simulate;
* ``random``: designs of random configurations drawn inside the ranges (seed 0);
* ``paths``: missing, directory, unreadable, non-UTF-8 and ``-`` inputs;
* ``streams``: stdout closed and on /dev/full;
* ``dask``: garbage, TLS, HTTP and worker addresses, and bad Dask environment configuration.

It prints a line per problem and a count: tried, clean, and by class.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import resource
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from http.server import BaseHTTPRequestHandler, HTTPServer
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridforce.config.schema import SECTIONS, Range  # noqa: E402

PY = sys.executable
FOAM = ROOT / "configs" / "robot_foam.yaml"


def _limit() -> None:
    cap = 4 << 30
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))


class Case:
    def __init__(self, cls, name, args, inputs=(), stdin=None, env=None, stdout=None, shell=None):
        self.cls, self.name, self.args, self.inputs = cls, name, list(args), list(inputs)
        self.stdin, self.env, self.stdout, self.shell = stdin, env, stdout, shell


def _snapshot(paths):
    out = {}
    for p in paths:
        try:
            st = os.stat(p)
            out[p] = (st.st_ino, Path(p).read_bytes())
        except OSError:
            out[p] = None
    return out


def run_case(c: Case, cwd: Path, timeout: float) -> tuple[bool, str, float]:
    before = _snapshot(c.inputs)
    env = {**os.environ, **(c.env or {})}
    env.pop("COLUMNS", None)
    t0 = time.perf_counter()
    try:
        if c.shell is not None:
            r = subprocess.run(c.shell, shell=True, cwd=cwd, env=env, capture_output=True,
                               text=True, timeout=timeout, preexec_fn=_limit,
                               errors="replace")  # fmt: skip
        else:
            r = subprocess.run(
                [PY, "-m", "hybridforce", *c.args], cwd=cwd, env=env, input=c.stdin,
                capture_output=True, text=True, timeout=timeout, preexec_fn=_limit,
                errors="replace",
            )  # fmt: skip
    except subprocess.TimeoutExpired:
        return False, f"no end within {timeout:g} s", time.perf_counter() - t0
    dt = time.perf_counter() - t0
    err = r.stderr
    lines = [s for s in err.strip().splitlines() if s.strip()]
    problems = []
    if "Traceback" in err:
        problems.append("traceback: " + (lines[-1] if lines else ""))
    if r.returncode not in (0, 1, 2, 141):
        problems.append(f"exit {r.returncode}")
    if r.returncode == 2:
        # one line per problem: a file with two problems names both, each on its own line
        errors = [s for s in lines if not s.startswith(("note:", "warning:"))]
        if not errors or not all(s.startswith("hforce: error: ") for s in errors):
            problems.append(f"exit 2 without one 'hforce: error:' line per problem: {errors[:3]}")
    if _snapshot(c.inputs) != before:
        problems.append("an input changed")
    return not problems, "; ".join(problems) or f"exit {r.returncode}", dt


# ---------------------------------------------------------------------------
# the cases


def _yaml(mapping) -> str:
    import yaml

    return yaml.safe_dump(mapping, sort_keys=False)


def output_cases(d: Path) -> list[Case]:
    cfg = d / "in.yaml"
    shutil.copy(FOAM, cfg)
    sweep = d / "sweep.yaml"
    sweep.write_text("sweep:\n  k_c: [5, 10, 20]\n")
    os.link(cfg, d / "hard.yaml")
    (d / "sym.yaml").symlink_to(cfg)
    ro = d / "ro.txt"
    ro.write_text("keep\n")
    ro.chmod(0o444)
    (d / "loop").symlink_to(d / "loop")
    (d / "adir").mkdir()
    flags = {
        "design": [["-o"]], "simulate": [["--csv"], ["--plot"]], "verify": [],
        "sweep": [["--csv"], ["--plot"]], "noise": [["--csv"], ["--plot"]],
        "basin": [["--csv"], ["--plot"]], "report": [["-o"]], "tune": [["-o"], ["--plot"]],
        "export": [["-o"]],
    }  # fmt: skip
    extra = {
        "noise": ["--runs", "2", "--sigma", "0.5", "--t-max", "0.5"],
        "basin": ["--grid", "3", "--x1", "-1..0", "--x2", "0..1", "--t-max", "0.5"],
        "sweep": ["--points", "3"], "tune": ["--budget", "20"], "export": ["--lang", "python"],
        "simulate": ["--t-max", "0.5"],
    }  # fmt: skip
    targets = [
        ("the input", str(cfg)), ("a hard link of it", str(d / "hard.yaml")),
        ("a symlink to it", str(d / "sym.yaml")), ("a directory", str(d / "adir")),
        ("a trailing slash", str(d / "nodir") + "/"), ("a read-only file", str(ro)),
        ("a symlink loop", str(d / "loop")), ("a name too long", str(d / ("n" * 300))),
    ]  # fmt: skip
    out = []
    for cmd, fl in flags.items():
        for (flag,) in fl:
            for what, path in targets:
                out.append(Case("outputs", f"{cmd} {flag} {what}",
                                [cmd, str(cfg), *extra.get(cmd, []), flag, path],
                                inputs=[str(cfg), str(ro)]))  # fmt: skip
    out.append(Case("outputs", "sweep --design d --csv d",
                    ["sweep", "--design", str(cfg), "--points", "3", "--csv", str(cfg)],
                    inputs=[str(cfg)]))  # fmt: skip
    out.append(Case("outputs", "report --sweep s -o s",
                    ["report", str(cfg), "--sweep", str(sweep), "-o", str(sweep)],
                    inputs=[str(cfg), str(sweep)]))  # fmt: skip
    return out


def _numeric_keys():
    for s in SECTIONS:
        for k in s.keys:
            if isinstance(k.kind, Range):
                yield s.name, k


def _base() -> dict:
    return {"environment": {"k_c": 10.0, "b_c": 0.3}, "setpoint": {"f_c_d": 5.0}}


#: Keys that need another key to mean anything.
_NEEDS = {
    ("environment", "k"): ("environment", "model", "hunt-crossley"),
    ("environment", "n"): ("environment", "model", "hunt-crossley"),
    ("environment", "alpha"): ("environment", "model", "hunt-crossley"),
    ("sensor", "cutoff"): ("sensor", "filter", "lowpass"),
    ("sensor", "coefficient"): ("sensor", "filter", "lowpass"),
    ("sensor", "samples"): ("sensor", "filter", "moving-average"),
}


def _with(section, key, value) -> dict:
    m = _base()
    need = _NEEDS.get((section, key))
    if need is not None:
        m.setdefault(need[0], {})[need[1]] = need[2]
    m.setdefault(section, {})[key] = value
    return m


def value_cases(d: Path) -> list[Case]:
    out = []
    for sec, k in _numeric_keys():
        r = k.kind
        bad = [("nan", float("nan")), ("inf", float("inf")), ("a string", "ten"),
               ("a list", [1, 2]), ("null", None)]  # fmt: skip
        if math.isfinite(r.low):
            bad.append(("below its range", r.low - max(1.0, abs(r.low))))
        if math.isfinite(r.high):
            bad.append(("above its range", r.high * 10 if r.high > 0 else r.high + 1))
        for what, v in bad:
            p = d / f"v_{sec}_{k.name}_{len(out)}.yaml"
            text = _yaml(_with(sec, k.name, v)).replace(".nan", ".nan").replace(".inf", ".inf")
            p.write_text(text)
            out.append(Case("values", f"{sec}.{k.name} {what}", ["design", str(p)],
                            inputs=[str(p)]))  # fmt: skip
    return out


def extreme_cases(d: Path, quick: bool) -> list[Case]:
    out = []
    keys = list(_numeric_keys())
    for sec, k in keys:
        r = k.kind
        ends = [v for v in (r.low, r.high) if math.isfinite(v)]
        for v in ends:
            if (r.low_open and v == r.low) or (r.high_open and v == r.high):
                v = v * (1 + 1e-9) if v == r.low and v != 0 else (
                    v * (1 - 1e-9) if v != 0 else 1e-12)  # fmt: skip
            if r.integer:
                v = int(math.ceil(v)) if v == r.low else int(math.floor(v))
            p = d / f"x_{sec}_{k.name}_{len(out)}.yaml"
            p.write_text(_yaml(_with(sec, k.name, v)))
            for cmd in ("design",) if quick else ("design", "simulate"):
                out.append(Case("extremes", f"{cmd} {sec}.{k.name} = {v:g}", [cmd, str(p)],
                                inputs=[str(p)]))  # fmt: skip
    named = {
        "rate 1e7": {"controller": {"rate": 1e7}, "plant": {"mass": 0.002}},
        "max delay at max rate": {"controller": {"rate": 1e7, "delay": 10.0}},
        "cutoff 1e-3 Hz": {"controller": {"rate": 1000.0}, "sensor": {"filter": "lowpass",
                                                                      "cutoff": 1e-3}},
        "moving average 1e5 at 1e7 Hz": {"controller": {"rate": 1e7},
                                         "sensor": {"filter": "moving-average", "samples": 100000}},
        "Hunt-Crossley tiny mass": {"plant": {"mass": 1e-9}, "environment": {
            "k_c": 1e7, "b_c": 0.3, "model": "hunt-crossley"}},
    }  # fmt: skip
    for name, extra in named.items():
        m = _base()
        for sec, vals in extra.items():
            m.setdefault(sec, {}).update(vals)
        p = d / f"n_{len(out)}.yaml"
        p.write_text(_yaml(m))
        for cmd in ("design", "verify", "simulate"):
            out.append(Case("extremes", f"{cmd}: {name}", [cmd, str(p)], inputs=[str(p)]))
    box = _base()
    box["environment"] = {"k_c": [5.0, 20.0], "b_c": 0.3, "model": "hunt-crossley"}
    p = d / "box_hc.yaml"
    p.write_text(_yaml(box))
    out.append(Case("extremes", "verify a Hunt-Crossley box", ["verify", str(p)], inputs=[str(p)]))
    return out


def random_cases(d: Path, n: int) -> list[Case]:
    rng = random.Random(0)
    out = []

    def logu(lo, hi):
        return 10 ** rng.uniform(math.log10(lo), math.log10(hi))

    for i in range(n):
        m = {
            "environment": {"k_c": logu(1e-4, 1e7), "b_c": logu(1e-6, 1e4)},
            "setpoint": {"f_c_d": logu(1e-6, 1e6)},
        }
        if rng.random() < 0.5:
            m["controller"] = {"k_p": logu(1e-6, 1e8), "k_d": logu(1e-6, 1e6)}
        if rng.random() < 0.5:
            m["plant"] = {"mass": logu(1e-9, 1e6)}
        if rng.random() < 0.3:
            m.setdefault("controller", {})["rate"] = logu(1.0, 1e7)
        p = d / f"r_{i}.yaml"
        p.write_text(_yaml(m))
        out.append(Case("random", f"design random #{i}", ["design", str(p)], inputs=[str(p)]))
    return out


def path_cases(d: Path) -> list[Case]:
    cfg = d / "p.yaml"
    shutil.copy(FOAM, cfg)
    locked = d / "locked"
    locked.mkdir()
    shutil.copy(FOAM, locked / "in.yaml")
    locked.chmod(0)
    bad = os.fsdecode(os.path.join(os.fsencode(str(d)), b"caf\xe9.yaml"))
    shutil.copy(FOAM, bad)
    out = []
    for cmd in ("design", "verify", "simulate", "report"):
        tail = ["-o", str(d / "r.html")] if cmd == "report" else []
        out += [
            Case("paths", f"{cmd} missing", [cmd, str(d / "missing.yaml"), *tail]),
            Case("paths", f"{cmd} a directory", [cmd, str(d), *tail]),
            Case("paths", f"{cmd} unsearchable", [cmd, str(locked / "in.yaml"), *tail]),
            Case("paths", f"{cmd} non-UTF-8 name", [cmd, bad, *tail], inputs=[bad]),
            Case("paths", f"{cmd} stdin", [cmd, "-", *tail], stdin=FOAM.read_text()),
        ]
    return out


def stream_cases(d: Path) -> list[Case]:
    out = []
    for cmd in ("design", "simulate", "verify --impacts 5 --starts 5"):
        base = f"{PY} -m hybridforce {cmd}"
        out.append(Case("streams", f"{cmd} >&-", [], shell=f"{base} >&-"))
        out.append(Case("streams", f"{cmd} > /dev/full", [], shell=f"{base} > /dev/full"))
        out.append(Case("streams", f"{cmd} | head -1", [], shell=f"{base} | head -1"))
    return out


class _Http(BaseHTTPRequestHandler):
    def do_GET(self):
        self.send_response(200)
        self.end_headers()
        self.wfile.write(b"hello")

    def log_message(self, *a):
        pass


def dask_cases(d: Path) -> list[Case]:
    srv = HTTPServer(("127.0.0.1", 0), _Http)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    port = srv.server_address[1]
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    closed = s.getsockname()[1]
    s.close()
    study = ["sweep", "--points", "3"]
    out = [
        Case("dask", "garbage address", [*study, "--scheduler", "not an address"]),
        Case("dask", "TLS address, nothing there", [*study, "--scheduler", f"tls://127.0.0.1:{closed}"]),
        Case("dask", "closed port", [*study, "--scheduler", f"tcp://127.0.0.1:{closed}"]),
        Case("dask", "an HTTP server", [*study, "--scheduler", f"tcp://127.0.0.1:{port}"]),
        Case("dask", "bad timeout in the environment", [*study, "--scheduler", f"tcp://127.0.0.1:{closed}"],
             env={"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "banana"}),
        Case("dask", "garbage Dask config", [*study, "--scheduler", f"tcp://127.0.0.1:{closed}"],
             env={"DASK_DISTRIBUTED": "[[[["}),
    ]  # fmt: skip
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer extreme and random cases")
    ap.add_argument("--json", action="store_true", help="print the counts as JSON")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds per case")
    ap.add_argument(
        "--only", help="one class: outputs, values, extremes, random, paths, streams, dask"
    )
    a = ap.parse_args(argv)
    d = Path(tempfile.mkdtemp(prefix="hforce-adversarial-"))
    try:
        makers = {
            "outputs": lambda: output_cases(d / "o"), "values": lambda: value_cases(d / "v"),
            "extremes": lambda: extreme_cases(d / "x", a.quick),
            "random": lambda: random_cases(d / "r", 20 if a.quick else 100),
            "paths": lambda: path_cases(d / "p"), "streams": lambda: stream_cases(d / "s"),
            "dask": lambda: dask_cases(d / "k"),
        }  # fmt: skip
        counts, problems = {}, []
        for cls, make in makers.items():
            if a.only and cls != a.only:
                continue
            for sub in "ovxrpsk":
                (d / sub).mkdir(exist_ok=True)
            cases = make()
            tried = clean = 0
            for c in cases:
                ok, why, dt = run_case(c, d, a.timeout)
                tried += 1
                clean += ok
                if not ok:
                    problems.append((cls, c.name, why, dt))
                    print(f"PROBLEM [{cls}] {c.name}: {why} ({dt:.1f} s)", flush=True)
            counts[cls] = {"tried": tried, "clean": clean}
            print(f"{cls}: {clean} of {tried} clean", flush=True)
        total = sum(v["tried"] for v in counts.values())
        ok = sum(v["clean"] for v in counts.values())
        print(f"\n{total} tried, {ok} clean, {total - ok} with a problem")
        if a.json:
            print(json.dumps({"tried": total, "clean": ok, "classes": counts,
                              "problems": [list(p) for p in problems]}))  # fmt: skip
        return 0 if ok == total else 1
    finally:
        for root, dirs, _ in os.walk(d):
            for x in dirs:
                try:
                    os.chmod(os.path.join(root, x), 0o755)
                except OSError:
                    pass
        shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
