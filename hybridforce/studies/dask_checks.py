"""What ``--scheduler ADDRESS`` is checked against before a Dask client is made.

:func:`check_dask_config` reads Dask's settings from the environment
(``DASK_...`` variables) against the types of Dask's own defaults, so that
``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=banana`` is one line naming the
variable, not a traceback from inside Dask.

:func:`probe_scheduler` asks the address, within a few seconds, what listens
there, over a plain socket first: nothing (refused, no answer, a name that
does not resolve), something that is not Dask (an HTTP server, a TLS server
on a ``tcp://`` address, a server that sends other bytes), or a Dask server;
then, in Dask's protocol, whether that server is a scheduler or a worker. A
Dask server greets a new connection at once with a short handshake (Dask's
``Comm.handshake_info``); the probe reads at most 64 KiB of it, so a server
that sends garbage never makes Dask allocate the size its first 8 bytes
claim. Both raise :class:`~hybridforce.errors.ClusterError`.
"""

from __future__ import annotations

import math
import os
import socket
import struct
import threading
import time
from collections.abc import Mapping

from hybridforce.errors import ClusterError

__all__ = ["GREETING_LIMIT", "check_dask_config", "probe_scheduler"]

#: The most bytes of a Dask server's greeting the probe reads (a handshake is about 100).
GREETING_LIMIT = 64 << 10

# variables of Dask's that are not settings
_NOT_SETTINGS = {"DASK_CONFIG", "DASK_ROOT_CONFIG", "DASK_INTERNAL_INHERIT_CONFIG"}


def check_dask_config(environ: Mapping[str, str] | None = None) -> None:
    """Every ``DASK_...`` setting in the environment has the type of Dask's default for it.

    A duration (a default such as ``30s``) must parse as one, finite and >= 0; a size (``64MiB``) must parse as bytes; a number must be a
    number; a section (``distributed.comm``) must not be replaced by a value.
    Settings Dask does not know are left to Dask, which ignores them. Runs
    before distributed is imported (which reads some of them).

    Parameters
    ----------
    environ : mapping, optional
        The environment (default ``os.environ``).

    Raises
    ------
    ClusterError
        About ``Dask configuration (DASK_...)``: the first bad variable.
    """
    try:
        import dask.config
        from dask.utils import parse_bytes, parse_timedelta
    except ImportError:  # the caller says how to install Dask
        return
    env = os.environ if environ is None else environ
    defaults = dask.config.merge(*dask.config.defaults, _distributed_defaults())
    for name in sorted(env):
        if not name.startswith("DASK_") or name in _NOT_SETTINGS:
            continue
        parts = name[5:].lower().split("__")
        node, path = defaults, []
        for part in parts:
            if not isinstance(node, dict):
                raise ClusterError(
                    f"expected a setting of Dask's, found one below {'.'.join(path)}, which is a "
                    "single value",
                    about=f"Dask configuration ({name})",
                )
            key = next((k for k in node if k.replace("-", "_") == part.replace("-", "_")), None)
            if key is None:
                node = None  # not one of Dask's defaults: Dask ignores it
                break
            node, path = node[key], [*path, key]
        if node is None:
            continue
        value = dask.config.interpret_value(env[name])
        expected = _expected(node, value, parse_timedelta, parse_bytes)
        if expected:
            raise ClusterError(
                f"expected {expected} ({'.'.join(path)}), found {env[name]!r}",
                about=f"Dask configuration ({name})",
            )


def _distributed_defaults() -> dict:
    """distributed's defaults, read from its distributed.yaml without importing it.

    Importing distributed reads some settings (``distributed.comm.shard``),
    so a bad one must be found before.
    """
    import importlib.util

    import yaml

    try:
        spec = importlib.util.find_spec("distributed")
    except (ImportError, ValueError):  # a module without a spec (a test's stand-in)
        return {}
    if spec is None or not spec.submodule_search_locations:
        return {}
    path = os.path.join(list(spec.submodule_search_locations)[0], "distributed.yaml")
    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError):
        return {}
    return data if isinstance(data, dict) else {}


def _expected(default, value, parse_timedelta, parse_bytes) -> str:
    """What ``value`` should have been, given Dask's ``default``; "" when it is fine."""
    if isinstance(default, dict):
        return "a section of settings (set its keys, DASK_...__KEY), not a value"
    if value is None or isinstance(default, (bool, list)) or default is None:
        return ""  # a switch, a list, or a setting without a default: many kinds of value
    if isinstance(default, (int, float)):
        if isinstance(value, (bool, int, float)):
            return ""
        try:
            float(value)
        except (TypeError, ValueError):
            return f"a number such as {default!r}"
        return ""
    if isinstance(default, str) and _parses(parse_timedelta, default):
        if value is False:
            return ""
        try:
            seconds = parse_timedelta(value)
        except (KeyError, ValueError, TypeError):
            seconds = math.nan
        if seconds is None or not (math.isfinite(seconds) and seconds >= 0):
            return f"a duration >= 0 such as {default!r}"
        return ""
    if isinstance(default, str) and _parses(parse_bytes, default):
        try:
            parse_bytes(value)
        except (KeyError, ValueError, TypeError):
            return f"a size such as {default!r}"
    return ""


def _parses(parse, text: str) -> bool:
    try:
        parse(text)
    except (KeyError, ValueError, TypeError):
        return False
    return True


def probe_scheduler(address: str, timeout: float, security=None) -> None:
    """Check, within about ``timeout`` seconds, that a Dask scheduler listens at ``address``.

    Parameters
    ----------
    address : str
        ``tcp://host:port``, ``tls://host:port`` (with ``security``), ``ws://`` or ``wss://``.
    timeout : float
        Seconds for each step (the name, the connection, the greeting; one
        more second to tell what a silent server is).
    security : distributed.Security, optional
        The TLS settings of a ``tls://`` or ``wss://`` address.

    Raises
    ------
    ClusterError
        What was expected and what was found there, in one line.
    """
    import distributed

    scheme, _loc = distributed.comm.parse_address(address)
    host, port = distributed.comm.get_address_host_port(address)
    where = f"a Dask scheduler at {address}"
    context = None
    if scheme in ("tls", "wss"):
        context = (security.get_connection_args("client") if security else {}).get("ssl_context")
        if context is None:
            raise ClusterError(
                f"expected {scheme}:// with Dask's TLS settings (distributed.comm.tls.ca-file, "
                "client.cert and client.key, e.g. DASK_DISTRIBUTED__COMM__TLS__CA_FILE), found "
                f"none for {address} (a scheduler without TLS is tcp://)"
            )
    sock = _connect(host, port, timeout, where)
    try:
        if context is not None:
            sock = _tls(sock, context, host, timeout, where)
        if scheme in ("tcp", "tls"):
            _greeting(sock, timeout, where, (host, port) if context is None else None)
    finally:
        sock.close()
    kind = _identity(address, timeout, security)
    if kind != "Scheduler":
        detail = {"Worker": "a Dask worker's", "Nanny": "a Dask nanny's (a worker's keeper)"}
        found = detail.get(kind, f"a Dask server of type {kind!r}")
        raise ClusterError(
            f"expected the address of a Dask scheduler, found {found} at {address} (give the "
            "scheduler's, where 'dask worker' connects: tcp://host:8786 by default)"
        )


def _connect(host: str, port: int, timeout: float, where: str) -> socket.socket:
    """A TCP connection to host:port, its name resolved within ``timeout``."""
    found: dict = {}

    def resolve():
        try:
            found["addresses"] = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
        except Exception as e:  # OSError, or UnicodeError for a name IDNA cannot encode
            found["error"] = e

    t = threading.Thread(target=resolve, daemon=True)  # a name server may never answer
    t.start()
    t.join(timeout)
    if t.is_alive():
        raise ClusterError(
            f"expected {where}, found no answer for the name {host!r} within {timeout:g} s"
        )
    if "error" in found:
        e = found["error"]
        reason = getattr(e, "strerror", None) or str(e) or type(e).__name__
        raise ClusterError(f"expected {where}, found a host name that does not resolve ({reason})")
    last: OSError | None = None
    for family, kind, proto, _name, addr in found["addresses"]:
        sock = socket.socket(family, kind, proto)
        sock.settimeout(timeout)
        try:
            sock.connect(addr)
            return sock
        except OSError as e:
            sock.close()
            last = e
    if isinstance(last, ConnectionRefusedError):
        raise ClusterError(f"expected {where}, found nothing listening there (connection refused)")
    if isinstance(last, TimeoutError):
        raise ClusterError(f"expected {where}, found no answer within {timeout:g} s")
    reason = (last.strerror or str(last)) if last else "no address"
    raise ClusterError(f"expected {where}, found it cannot be connected to ({reason})")


def _tls(sock: socket.socket, context, host: str, timeout: float, where: str):
    import ssl

    try:
        tls = context.wrap_socket(sock, server_hostname=host if context.check_hostname else None)
        tls.settimeout(timeout)
        return tls
    except TimeoutError:
        sock.close()
        raise ClusterError(
            f"expected {where}, found no TLS answer within {timeout:g} s (a tcp:// scheduler?)"
        ) from None
    except (ssl.SSLError, OSError) as e:
        sock.close()
        raise ClusterError(
            f"expected {where}, found a TLS handshake that failed ({getattr(e, 'reason', None) or e}); "
            "a scheduler without TLS is tcp://"
        ) from None


def _greeting(sock: socket.socket, timeout: float, where: str, plain) -> None:
    """A Dask server's first message: 8 bytes of length, then a short handshake naming pickle.

    ``plain`` is (host, port) on a connection without TLS (a silent server
    there may be a TLS one), None on a TLS connection.
    """
    head = _read(sock, 8, time.monotonic() + timeout)
    if not head:
        raise ClusterError(f"expected {where}, found {_silent(sock, timeout, plain)}")
    if len(head) < 8:
        raise ClusterError(f"expected {where}, found a server that is not Dask (it sent {head!r})")
    (n,) = struct.unpack("Q", head)
    if not 0 < n <= GREETING_LIMIT:
        raise ClusterError(
            f"expected {where}, found a server that is not Dask (it sent {head[:8]!r}...)"
        )
    body = _read(sock, n, time.monotonic() + timeout)
    if len(body) < n or b"pickle-protocol" not in body:
        raise ClusterError(
            f"expected {where}, found a server that is not Dask (it sent {(head + body)[:16]!r}...)"
        )


def _read(sock: socket.socket, n: int, deadline: float) -> bytes:
    """Up to ``n`` bytes before ``deadline`` (fewer at end of stream or time)."""
    out = b""
    while len(out) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        sock.settimeout(left)
        try:
            chunk = sock.recv(n - len(out))
        except TimeoutError:
            break
        except OSError:
            break
        if not chunk:
            break
        out += chunk
    return out


def _silent(sock: socket.socket, timeout: float, plain) -> str:
    """What a server that did not greet is: ask it as a web browser would, for a second each."""
    try:
        sock.sendall(b"GET / HTTP/1.0\r\nHost: probe\r\n\r\n")
    except OSError:
        answer = b""
    else:
        answer = _read(sock, 512, time.monotonic() + min(1.0, timeout))
    if answer.startswith(b"HTTP/"):
        line = answer.split(b"\r\n", 1)[0].decode("latin-1")
        return (
            f"an HTTP server ({line}), not a Dask scheduler (the dashboard? a ws:// scheduler? "
            "a tcp:// one listens on 8786 by default)"
        )
    if answer[:1] == b"\x15" and answer[1:2] == b"\x03":  # a TLS alert: it wanted a ClientHello
        return "a TLS server: give its address as tls://, with Dask's TLS settings"
    if answer:
        return f"a server that is not Dask (it answered {answer[:16]!r}...)"
    if plain is not None and _speaks_tls(*plain, min(1.0, timeout)):
        return "a TLS server: give its address as tls://, with Dask's TLS settings"
    return f"a server that sent nothing within {timeout:g} s (a Dask scheduler greets at once)"


def _speaks_tls(host: str, port: int, timeout: float) -> bool:
    """Whether host:port answers a TLS hello (its certificate is not checked: only asked)."""
    import ssl

    context = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    context.check_hostname = False
    context.verify_mode = ssl.CERT_NONE
    try:
        with socket.create_connection((host, port), timeout) as raw:
            with context.wrap_socket(raw) as tls:
                tls.version()
        return True
    except ssl.SSLError as e:  # it spoke TLS, but wants what this hello lacks (a certificate)
        return "WRONG_VERSION_NUMBER" not in str(e) and "record layer" not in str(e)
    except OSError:
        return False


def _identity(address: str, timeout: float, security) -> str:
    """The Dask server's type (``Scheduler``, ``Worker``, ``Nanny``), asked in Dask's protocol."""
    import asyncio

    from distributed.comm import connect

    args = security.get_connection_args("client") if security else {}

    async def ask():
        comm = await connect(address, timeout=timeout, **args)
        try:
            await comm.write({"op": "identity"})
            return await comm.read()
        finally:
            comm.abort()

    try:
        answer = asyncio.run(asyncio.wait_for(ask(), timeout))
    except TimeoutError:
        raise ClusterError(
            f"expected a Dask scheduler at {address}, found a Dask server that did not say "
            f"what it is within {timeout:g} s"
        ) from None
    except Exception as e:
        reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ClusterError(
            f"expected a Dask scheduler at {address}, found a server that cannot be asked what "
            f"it is ({reason})"
        ) from None
    return str(answer.get("type", "?")) if isinstance(answer, dict) else "?"
