"""Studies on Dask distributed (``--scheduler``): the same bytes as ``--jobs 1``, and faults.

A real cluster is started as subprocesses on 127.0.0.1 (``dask scheduler``
and two ``dask worker --nthreads 1``, free ports, no dashboard, PYTHONPATH
set to this checkout so the workers import this code), and each study runs
through it with ``--json``; its stdout must equal that of ``--jobs 1``, as
must ``--scheduler local`` and ``--jobs 2``. The fault tests kill one
worker (SIGKILL) while a task of the study is running on it, and the
study still prints the identical result; or kill the scheduler, and the
study exits 2 with one line on stderr and nothing on stdout.

Each study is sized to be cut into several chunks (so several tasks run,
on both workers) while staying at a second or so of work. Tests that need
Dask are skipped when it is not installed; those of the message without it
run everywhere.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hybridforce.cli.app import app

REPO = Path(__file__).resolve().parents[1]
ENV = {
    **os.environ,
    "PYTHONPATH": str(REPO),
    "OPENBLAS_NUM_THREADS": "1",
    "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "5s",
}
ENV.pop("HFORCE_SCHEDULER", None)
STARTUP = 60.0  # s: generous, the machine is shared

try:
    import distributed
except ImportError:  # pragma: no cover - the [dask] extra is not installed
    distributed = None

needs_dask = pytest.mark.skipif(
    distributed is None, reason="Dask is not installed (pip install 'hybridforce[dask]')"
)

# Each study, sized to several chunks: 2 chunks of rows, 4 chunks of runs (2 cells of
# 1500 runs, each split in two), 3 chunks of grid rows, 2 chunks of surfaces.
STUDIES = {
    "sweep": ["sweep", "--kc", "1..1000"],
    "noise": ["noise", "--runs", "1500", "--sigma", "0,1", "--law", "hybrid", "--t-max", "0.5"],
    "basin": ["basin", "--grid", "100"],
    "verify": ["verify", str(REPO / "tests" / "data" / "box.yaml"), "--impacts", "11", "--starts", "11"],
}  # fmt: skip
# a longer study for the fault tests: 3 chunks of 1000 runs
LONG = ["noise", "--runs", "3000", "--sigma", "1", "--law", "hybrid", "--t-max", "0.4"]


def _hforce(*args: str, env=None, timeout: float = 180.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hybridforce", *args, "--json"], capture_output=True, text=True,
        env=env or ENV, timeout=timeout, cwd=REPO,
    )  # fmt: skip


def _start(*args: str, env=None) -> subprocess.Popen:
    return subprocess.Popen(
        list(args),
        env=env or ENV, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )  # fmt: skip


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask() -> str:
    exe = Path(sys.executable).with_name("dask")
    return str(exe) if exe.exists() else (shutil.which("dask") or "dask")


class Cluster:
    """``dask scheduler`` and ``workers`` ``dask worker`` processes on 127.0.0.1."""

    def __init__(self, workers: int = 2, worker_path: Path = REPO):
        self.address = f"tcp://127.0.0.1:{_free_port()}"
        port = self.address.rsplit(":", 1)[1]
        self.scheduler = _start(
            _dask(), "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"
        )
        worker = [_dask(), "worker", self.address, "--host", "127.0.0.1", "--nthreads", "1"]
        worker += ["--no-dashboard", "--no-nanny"]
        env = {**ENV, "PYTHONPATH": str(worker_path)}
        self.workers = [_start(*worker, "--name", f"w{i}", env=env) for i in range(workers)]
        self.client = None
        try:
            self.client = distributed.Client(self.address, timeout=STARTUP, set_as_default=False)
            self.client.wait_for_workers(workers, timeout=STARTUP)
        except BaseException:
            self.close()
            raise

    def transitions(self) -> int:
        """Task state transitions the scheduler has made so far."""
        return self.client.run_on_scheduler(
            lambda dask_scheduler: dask_scheduler.transition_counter
        )

    def busy_worker(self, timeout: float = STARTUP) -> str:
        """The address of a worker running a task, once one is (polling the scheduler)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for addr, tasks in self.client.processing().items():
                if tasks:
                    return addr
            time.sleep(0.02)
        raise AssertionError("no task started on the cluster")

    def kill_worker(self, address: str) -> None:
        """SIGKILL the worker process listening at ``address``."""
        info = self.client.scheduler_info()["workers"][address]
        pid = self.client.run(os.getpid, workers=[address])[address]
        assert info["name"] in {f"w{i}" for i in range(len(self.workers))}
        os.kill(pid, signal.SIGKILL)

    def close(self) -> None:
        if self.client is not None:
            with contextlib.suppress(Exception):
                self.client.close(timeout=5)
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=10)


@pytest.fixture(scope="module")
def cluster():
    c = Cluster()
    try:
        yield c
    finally:
        c.close()


def _runner() -> CliRunner:
    """A runner with separate stdout and stderr (``mix_stderr=False`` before click 8.2)."""
    try:
        return CliRunner(mix_stderr=False)  # type: ignore[call-arg]
    except TypeError:
        return CliRunner()


def _in_process(*args: str):
    """``hforce ARGS --json`` in this process (typer's CliRunner): the reference runs."""
    r = _runner().invoke(app, [*args, "--json"])
    assert r.exit_code in (0, 1), r.output
    assert r.stdout.startswith("{"), r.output
    return subprocess.CompletedProcess(args, r.exit_code, r.stdout, r.stderr)


@pytest.fixture(scope="module")
def serial():
    """The ``--jobs 1`` output of every study (computed once, in this process)."""
    return {name: _in_process(*args, "--jobs", "1") for name, args in STUDIES.items()}


@needs_dask
@pytest.mark.parametrize("name", list(STUDIES))
def test_a_real_cluster_gives_the_bytes_of_one_process(name, cluster, serial):
    before = cluster.transitions()
    r = _hforce(*STUDIES[name], "--scheduler", cluster.address)
    assert r.returncode == serial[name].returncode, r.stderr
    assert r.stdout == serial[name].stdout
    assert cluster.transitions() > before  # the chunks did run on the cluster


@needs_dask
@pytest.mark.parametrize("name", list(STUDIES))
def test_a_local_cluster_gives_the_same_bytes(name, serial):
    r = _hforce(*STUDIES[name], "--scheduler", "local", "--jobs", "2")
    assert r.returncode == serial[name].returncode, r.stderr
    assert r.stdout == serial[name].stdout


@pytest.mark.parametrize("name", list(STUDIES))
def test_two_processes_give_the_same_bytes(name, serial):
    """``--jobs 2`` (no Dask needed): each study has several chunks, so the pool runs."""
    r = _hforce(*STUDIES[name], "--jobs", "2")
    assert r.returncode == serial[name].returncode, r.stderr
    assert r.stdout == serial[name].stdout


@needs_dask
def test_the_executor_returns_chunk_order_and_feeds_progress_as_chunks_complete(cluster):
    from hybridforce.studies.executors import Dask

    chunks = [list(range(i, i + 3)) for i in range(0, 30, 3)]
    seen = []
    with Dask(cluster.address) as ex:
        assert ex.workers == 2
        # a builtin: the scheduler unpickles the task graph, and cannot import this test module
        out = ex.map(sum, chunks, lambda d, t: seen.append((d, t)), [3] * len(chunks))
    assert out == [sum(c) for c in chunks]
    assert seen == [(3 * (k + 1), 30) for k in range(len(chunks))]


@needs_dask
def test_hforce_scheduler_env_is_the_option(cluster, serial):
    r = _hforce(*STUDIES["sweep"], env={**ENV, "HFORCE_SCHEDULER": cluster.address})
    assert r.returncode == serial["sweep"].returncode, r.stderr
    assert r.stdout == serial["sweep"].stdout


@needs_dask
def test_a_worker_killed_mid_study_changes_nothing():
    want = _in_process(*LONG, "--jobs", "1")
    c = Cluster()
    try:
        run = subprocess.Popen(
            [sys.executable, "-m", "hybridforce", *LONG, "--json", "--scheduler", c.address],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, cwd=REPO,
        )  # fmt: skip
        try:
            c.kill_worker(c.busy_worker())
            out, err = run.communicate(timeout=180)
        finally:
            if run.poll() is None:
                run.kill()
                run.communicate()
        assert len(c.client.scheduler_info()["workers"]) == 1  # the kill happened
    finally:
        c.close()
    assert run.returncode == want.returncode, err
    assert out == want.stdout


@needs_dask
def test_the_scheduler_gone_mid_study_is_exit_2_and_no_result():
    c = Cluster()
    try:
        run = subprocess.Popen(
            [sys.executable, "-m", "hybridforce", *LONG, "--json", "--scheduler", c.address],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, cwd=REPO,
        )  # fmt: skip
        try:
            c.busy_worker()
            os.killpg(c.scheduler.pid, signal.SIGKILL)
            out, err = run.communicate(timeout=120)
        finally:
            if run.poll() is None:
                run.kill()
                run.communicate()
    finally:
        c.close()
    assert run.returncode == 2, err
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[-1].startswith("hforce: error: --scheduler: lost the Dask scheduler at "), err
    assert c.address in lines[-1]


@needs_dask
def test_a_worker_with_other_code_is_exit_2_before_any_work(tmp_path):
    """A worker importing a copy of hybridforce with one changed line: refused at the start."""
    shutil.copytree(REPO / "hybridforce", tmp_path / "hybridforce")
    with open(tmp_path / "hybridforce" / "studies" / "basin.py", "a", encoding="utf-8") as f:
        f.write("\n# another version\n")
    c = Cluster(workers=1, worker_path=tmp_path)
    try:
        (worker,) = c.client.scheduler_info()["workers"]
        r = _hforce(*STUDIES["basin"], "--scheduler", c.address)
        ran = c.transitions()
    finally:
        c.close()
    assert r.returncode == 2
    assert r.stdout == ""
    assert r.stderr == (
        f"hforce: error: --scheduler: {worker} of the Dask cluster at {c.address} runs other "
        "hybridforce code than this command (1 of 2 differ); install this hybridforce, at the "
        "same version, on the scheduler and every worker\n"
    )
    assert ran == 0  # no task was sent


@needs_dask
@pytest.mark.parametrize(
    "address, why",
    [("nonsense", "missing port number"), ("ftp://h:1", "unknown address scheme 'ftp'"),
     ("tcp://127.0.0.1:99999", "port 99999 is not in 1..65535"), ("tcp://:8786", "no host name"),
     ("tcp://h:1/x", "invalid literal for int()")],
    ids=["no-port", "scheme", "port", "no-host", "path"],
)  # fmt: skip
def test_a_bad_scheduler_address_is_exit_2(address, why):
    r = _runner().invoke(app, ["sweep", "--kc", "5", "--json", "--scheduler", address])
    assert r.exit_code == 2
    assert r.stdout == ""
    assert r.stderr.startswith(
        "hforce: error: --scheduler: expected 'local' or a scheduler address such as "
        f"tcp://host:8786, found {address!r} ("
    )
    assert why in r.stderr and r.stderr.count("\n") == 1


@needs_dask
def test_an_unreachable_scheduler_is_exit_2():
    """Nothing listens there: refused at once (tests/test_dask_faults.py has the other cases)."""
    address = f"tcp://127.0.0.1:{_free_port()}"
    r = _hforce(*STUDIES["sweep"], "--scheduler", address, timeout=120)
    assert r.returncode == 2
    assert r.stdout == ""
    assert r.stderr == (
        f"hforce: error: --scheduler: expected a Dask scheduler at {address}, found nothing "
        "listening there (connection refused)\n"
    )


@pytest.mark.parametrize("study", ["sweep", "noise", "basin", "verify"])
def test_jobs_with_a_scheduler_address_is_exit_2(study):
    small = {"sweep": ["--kc", "5"], "noise": ["--sigma", "1", "--law", "hybrid"],
             "basin": ["--grid", "2"], "verify": []}[study]  # fmt: skip
    args = [study, *small, "--scheduler", "tcp://127.0.0.1:1", "--jobs", "2"]
    r = _runner().invoke(app, args)  # a study of one task too: the option pair is wrong
    assert r.exit_code == 2
    assert r.stdout == ""
    assert r.stderr == (
        "hforce: error: --jobs: expected 1 with --scheduler tcp://127.0.0.1:1 "
        "(the cluster's workers run the chunks), found 2\n"
    )


@needs_dask
def test_version_and_import_load_no_dask():
    """``hforce --version`` and ``import hybridforce.cli.app`` in a fresh interpreter: no dask."""
    for code in (
        "import runpy, sys\nsys.argv = ['hforce', '--version']\n"
        "try:\n    runpy.run_module('hybridforce', run_name='__main__')\n"
        "except SystemExit:\n    pass\n",
        "import sys, hybridforce.cli.app\n",
    ):
        proc = subprocess.run(
            [sys.executable, "-c", code + "print(' '.join(sorted(sys.modules)))"],
            capture_output=True, text=True, env=ENV, timeout=60, cwd=REPO,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        loaded = set(proc.stdout.split())
        assert "hybridforce.cli.app" in loaded  # the check itself works
        assert not {m.split(".")[0] for m in loaded} & {"dask", "distributed"}, code


@pytest.mark.parametrize(
    "args",
    [["sweep", "--kc", "5"], ["noise", "--runs", "2", "--t-max", "0.1"], ["basin", "--grid", "3"],
     ["verify"]],
    ids=["sweep", "noise", "basin", "verify"],
)  # fmt: skip
def test_without_dask_scheduler_says_how_to_install_it(args, monkeypatch):
    """A ``distributed`` that cannot be imported: exit 2, one line naming the extra, no output."""
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    r = _runner().invoke(app, [*args, "--scheduler", "local", "--json"])
    assert r.exit_code == 2
    assert r.stdout == ""
    assert r.stderr == (
        "hforce: error: --scheduler: Dask is not installed "
        "(install it with: pip install 'hybridforce[dask]')\n"
    )
