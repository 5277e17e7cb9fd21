"""``--scheduler ADDRESS`` that is not a working scheduler: one line on stderr, exit 2, soon.

The address is probed before any Dask client is made (hybridforce/studies/
dask_checks.py): each case here is a real server on 127.0.0.1 (nothing at
all, an HTTP server in a thread, a server that sends garbage, a Dask
worker's port, a scheduler with no worker), and the command runs in a
subprocess, so its stderr is the user's. The schedulers and workers are
``distributed.LocalCluster(processes=False)`` in this process, over TCP, so
they start in well under a second and run this very hybridforce. The waits
are made short with HFORCE_SCHEDULER_TIMEOUT and HFORCE_WORKER_TIMEOUT; the
subprocess ``timeout=`` is only a guard against a hang.
"""

from __future__ import annotations

import contextlib
import http.server
import os
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

REPO = Path(__file__).resolve().parents[1]
ENV = {
    **os.environ,
    "PYTHONPATH": str(REPO),
    "OPENBLAS_NUM_THREADS": "1",
    "HFORCE_SCHEDULER_TIMEOUT": "2",
    "HFORCE_WORKER_TIMEOUT": "1",
}
ENV.pop("HFORCE_SCHEDULER", None)
for _name in [n for n in ENV if n.startswith("DASK_")]:
    ENV.pop(_name)
# where the scheduler is expected to answer, a long wait: it costs nothing unless it fails
PATIENT = {"HFORCE_SCHEDULER_TIMEOUT": "60"}
SMALL = ["sweep", "--kc", "1..1000"]  # two chunks of rows: a second of work
# three chunks of 1000 runs: long enough to lose a worker in the middle
LONG = ["noise", "--runs", "3000", "--sigma", "1", "--law", "hybrid", "--t-max", "0.4"]


def _hforce(*args: str, env=None, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hybridforce", *args, "--json"], capture_output=True, text=True,
        env={**ENV, **(env or {})}, timeout=timeout, cwd=REPO,
    )  # fmt: skip


def _one_line(r: subprocess.CompletedProcess[str]) -> str:
    """The run failed as promised: exit 2, nothing on stdout, one line on stderr, no traceback."""
    assert "Traceback" not in r.stderr, r.stderr
    assert r.returncode == 2, r.stderr
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def _local_cluster(workers: int):
    cluster = distributed.LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=False, protocol="tcp",
        host="127.0.0.1", dashboard_address=None,
    )  # fmt: skip
    try:
        yield cluster
    finally:
        cluster.close()


@contextlib.contextmanager
def _server(greeting: bytes):
    """A TCP server on 127.0.0.1 that sends ``greeting`` to each connection, then waits."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(8)
    conns: list[socket.socket] = []

    def serve():
        while True:
            try:
                conn, _ = listener.accept()
            except OSError:
                return
            conns.append(conn)
            with contextlib.suppress(OSError):
                conn.sendall(greeting)

    threading.Thread(target=serve, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{listener.getsockname()[1]}"
    finally:
        listener.close()
        for c in conns:
            c.close()


def test_nothing_listening_is_one_line():
    address = f"tcp://127.0.0.1:{_free_port()}"
    line = _one_line(_hforce(*SMALL, "--scheduler", address))
    assert line == (
        f"hforce: error: --scheduler: expected a Dask scheduler at {address}, found nothing "
        "listening there (connection refused)"
    )


@pytest.mark.parametrize(
    "host",
    ["no-such-host.invalid", "a" * 300, "caf\udce9"],
    ids=["unknown", "too-long", "not-utf8"],
)
def test_a_host_that_does_not_resolve_is_one_line(host):
    """An unknown name, one too long for DNS, one with a byte that is not UTF-8 (IDNA refuses it)."""
    address = f"tcp://{host}:8786"
    r = subprocess.run(
        [sys.executable, "-m", "hybridforce", *SMALL, "--json", "--scheduler", address],
        capture_output=True, env=ENV, timeout=120, cwd=REPO,
    )  # fmt: skip
    text = subprocess.CompletedProcess(
        r.args, r.returncode, r.stdout.decode(), r.stderr.decode("utf-8", "backslashreplace")
    )
    line = _one_line(text)
    assert line.startswith("hforce: error: --scheduler: expected a Dask scheduler at tcp://")
    assert "does not resolve" in line or "no answer for the name" in line


def test_tls_without_tls_settings_is_one_line():
    line = _one_line(_hforce(*SMALL, "--scheduler", f"tls://127.0.0.1:{_free_port()}"))
    assert line.startswith("hforce: error: --scheduler: expected tls:// with Dask's TLS settings")


def test_an_http_server_is_one_line():
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        address = f"tcp://127.0.0.1:{server.server_address[1]}"
        line = _one_line(_hforce(*SMALL, "--scheduler", address))
    finally:
        server.shutdown()
        server.server_close()
    assert line.startswith(
        f"hforce: error: --scheduler: expected a Dask scheduler at {address}, found an HTTP "
        "server (HTTP/1.0 "
    )


@pytest.mark.parametrize(
    "greeting",
    [struct.pack("Q", 23 << 30) + b"x" * 64, b"\xff" * 16, b"SSH-2.0-OpenSSH_9.6\r\n"],
    ids=["23-GiB-length", "max-length", "ssh-banner"],
)
def test_a_server_that_sends_garbage_is_one_line_and_nothing_is_allocated(greeting):
    """The length a garbage greeting claims (23 GiB, 2**64 - 1) is never allocated (Dask would)."""
    with _server(greeting) as address:
        line = _one_line(_hforce(*SMALL, "--scheduler", address))
    assert line.startswith(
        f"hforce: error: --scheduler: expected a Dask scheduler at {address}, found a server "
        "that is not Dask (it sent "
    )


def test_a_workers_address_is_one_line():
    with _local_cluster(1) as cluster:
        (worker,) = cluster.scheduler_info["workers"]
        line = _one_line(_hforce(*SMALL, "--scheduler", worker, env=PATIENT))
    assert line.startswith(
        f"hforce: error: --scheduler: expected the address of a Dask scheduler, found a Dask "
        f"worker's at {worker} ("
    )


def test_a_scheduler_without_workers_waits_then_is_one_line():
    with _local_cluster(0) as cluster:
        address = cluster.scheduler_address
        line = _one_line(_hforce(*SMALL, "--scheduler", address, env=PATIENT))
    assert line == (
        f"hforce: error: --scheduler: expected the Dask scheduler at {address} to have a worker, "
        f"found none within 1 s (start one: dask worker {address}; HFORCE_WORKER_TIMEOUT sets "
        "the wait)"
    )


def test_a_worker_that_joins_during_the_wait_runs_the_study():
    want = _hforce(*SMALL, "--jobs", "1")
    assert want.returncode in (0, 1), want.stderr
    with _local_cluster(0) as cluster:
        run = subprocess.Popen(
            [sys.executable, "-m", "hybridforce", *SMALL, "--json", "--scheduler",
             cluster.scheduler_address],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
            env={**ENV, "HFORCE_WORKER_TIMEOUT": "120", **PATIENT},
        )  # fmt: skip
        try:
            time.sleep(1.0)  # the command is started, and waits for a worker
            cluster.scale(1)
            out, err = run.communicate(timeout=120)
        finally:
            if run.poll() is None:
                run.kill()
                run.communicate()
    assert run.returncode == want.returncode, err
    assert out == want.stdout


def test_the_only_worker_lost_mid_study_is_one_line_after_the_wait():
    with _local_cluster(1) as cluster:
        client = distributed.Client(cluster, set_as_default=False)
        run = subprocess.Popen(
            [sys.executable, "-m", "hybridforce", *LONG, "--json", "--scheduler",
             cluster.scheduler_address],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**ENV, **PATIENT},
            cwd=REPO,
        )  # fmt: skip
        try:
            deadline = time.monotonic() + 60
            while not any(client.processing().values()):  # a task of the study is running
                assert time.monotonic() < deadline and run.poll() is None, "no task started"
                time.sleep(0.02)
            (worker,) = cluster.workers.values()
            cluster.sync(worker.close)
            out, err = run.communicate(timeout=120)
        finally:
            if run.poll() is None:
                run.kill()
                run.communicate()
            client.close()
    line = _one_line(subprocess.CompletedProcess(run.args, run.returncode, out, err))
    assert line == (
        f"hforce: error: --scheduler: the Dask scheduler at {cluster.scheduler_address} lost its "
        "last worker during the study and none joined within 1 s (HFORCE_WORKER_TIMEOUT sets "
        "the wait); no result was printed"
    )


@pytest.fixture(scope="module")
def tls(tmp_path_factory):
    """A self-signed certificate for 127.0.0.1 (openssl), its Security, and the client's settings."""
    import shutil

    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed")
    d = tmp_path_factory.mktemp("tls")
    cert, key = str(d / "cert.pem"), str(d / "key.pem")
    subprocess.run(
        ["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", key, "-out", cert,
         "-days", "2", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"],
        check=True, capture_output=True, timeout=60,
    )  # fmt: skip
    security = distributed.Security(
        tls_ca_file=cert, tls_scheduler_cert=cert, tls_scheduler_key=key, tls_worker_cert=cert,
        tls_worker_key=key, tls_client_cert=cert, tls_client_key=key, require_encryption=True,
    )  # fmt: skip
    env = {
        "DASK_DISTRIBUTED__COMM__TLS__CA_FILE": cert,
        "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": cert,
        "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY": key,
    }
    return security, env


@contextlib.contextmanager
def _tls_cluster(security):
    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tls", host="127.0.0.1",
        security=security, dashboard_address=None,
    )  # fmt: skip
    try:
        yield cluster
    finally:
        cluster.close()


def test_a_tls_scheduler_with_tls_settings_runs_the_study(tls):
    security, env = tls
    want = _hforce(*SMALL, "--jobs", "1")
    assert want.returncode in (0, 1), want.stderr
    with _tls_cluster(security) as cluster:
        assert cluster.scheduler_address.startswith("tls://")
        r = _hforce(*SMALL, "--scheduler", cluster.scheduler_address, env={**env, **PATIENT})
    assert r.returncode == want.returncode, r.stderr
    assert r.stdout == want.stdout


def test_a_tls_address_of_a_plain_scheduler_is_one_line(tls):
    _security, env = tls
    with _local_cluster(1) as cluster:
        address = "tls://" + cluster.scheduler_address.removeprefix("tcp://")
        line = _one_line(_hforce(*SMALL, "--scheduler", address, env=env))
    assert line.startswith(
        f"hforce: error: --scheduler: expected a Dask scheduler at {address}, found a TLS "
        "handshake that failed ("
    )
    assert line.endswith("a scheduler without TLS is tcp://")


def test_a_tcp_address_of_a_tls_scheduler_is_one_line(tls):
    security, _env = tls
    with _tls_cluster(security) as cluster:
        address = "tcp://" + cluster.scheduler_address.removeprefix("tls://")
        line = _one_line(_hforce(*SMALL, "--scheduler", address))
    assert line == (
        f"hforce: error: --scheduler: expected a Dask scheduler at {address}, found a TLS "
        "server: give its address as tls://, with Dask's TLS settings"
    )


@pytest.mark.parametrize(
    "name, value, expected",
    [
        ("DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT", "banana",
         "a duration >= 0 such as '30s' (distributed.comm.timeouts.connect)"),
        ("DASK_DISTRIBUTED__COMM__TIMEOUTS__TCP", "-5",
         "a duration >= 0 such as '30s' (distributed.comm.timeouts.tcp)"),
        ("DASK_DISTRIBUTED__COMM__SHARD", "huge", "a size such as '64MiB' (distributed.comm.shard)"),
        ("DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES", "many",
         "a number such as 3 (distributed.scheduler.allowed-failures)"),
        ("DASK_DISTRIBUTED__COMM", "1",
         "a section of settings (set its keys, DASK_...__KEY), not a value (distributed.comm)"),
    ],
    ids=["duration", "negative", "size", "number", "section"],
)  # fmt: skip
@pytest.mark.parametrize("scheduler", ["local", "tcp://127.0.0.1:1"])
def test_a_bad_dask_setting_in_the_environment_is_one_line(name, value, expected, scheduler):
    line = _one_line(_hforce(*SMALL, "--scheduler", scheduler, env={name: value}))
    assert (
        line == f"hforce: error: Dask configuration ({name}): expected {expected}, found {value!r}"
    )


@pytest.mark.parametrize("name", ["HFORCE_SCHEDULER_TIMEOUT", "HFORCE_WORKER_TIMEOUT"])
@pytest.mark.parametrize("value", ["banana", "0", "-1", "nan", "inf", "1e9"])
def test_a_bad_wait_in_the_environment_is_one_line(name, value):
    line = _one_line(_hforce(*SMALL, "--scheduler", "tcp://127.0.0.1:1", env={name: value}))
    assert line == (
        f"hforce: error: {name}: expected a number of seconds in (0, 86400], found {value!r}"
    )


def test_the_waits_are_read_only_with_a_scheduler():
    """Without --scheduler the Dask variables are not read: a bad one changes nothing."""
    r = _hforce("sweep", "--kc", "5", env={"HFORCE_WORKER_TIMEOUT": "banana"})
    assert r.returncode in (0, 1), r.stderr


def _leaves(node: dict, path: tuple = ()):
    for key, value in node.items():
        if isinstance(value, dict):
            yield from _leaves(value, (*path, key))
        else:
            yield (*path, key), value


def test_every_default_of_dask_given_back_as_a_variable_is_accepted():
    """No false alarm: Dask's own defaults, each written as its DASK_ variable, all pass."""
    import dask.config

    from hybridforce.studies.dask_checks import check_dask_config

    defaults = dask.config.merge(*dask.config.defaults)
    env = {
        "DASK_" + "__".join(k.upper().replace("-", "_") for k in path): repr(value)
        if not isinstance(value, str) else value
        for path, value in _leaves(defaults)
    }  # fmt: skip
    assert len(env) > 100
    check_dask_config(env)


@pytest.mark.parametrize(
    "name, value",
    [("DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT", "5 minutes"),
     ("DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT", "10"),
     ("DASK_DISTRIBUTED__WORKER__MEMORY__TARGET", "False"),
     ("DASK_DISTRIBUTED__COMM__SHARD", "1 MiB"),
     ("DASK_DISTRIBUTED__ADAPTIVE__MAXIMUM", "inf"),
     ("DASK_DISTRIBUTED__SCHEDULER__IDLE_TIMEOUT", "None"),
     ("DASK_SOMETHING__NOT__OF__DASKS", "banana"),
     ("DASK_CONFIG", "/etc/dask")],
)  # fmt: skip
def test_good_dask_settings_are_accepted(name, value):
    from hybridforce.studies.dask_checks import check_dask_config

    check_dask_config({name: value})
