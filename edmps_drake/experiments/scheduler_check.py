"""``--scheduler ADDRESS``: is a Dask scheduler there? Answered within a timeout, before any work.

``dask.distributed.Client`` waits for a peer's handshake without a limit of
its own: against a service that accepts the connection but does not speak
Dask (a web server, the Dask dashboard's HTTP port) it hangs for minutes,
and a service that answers with other bytes has them read as a frame length
(a ``MemoryError`` for a few gigabytes). Here the connection is made with a
timeout and the first message is read the way Dask frames it: on accepting
a connection, a Dask server sends its handshake first, unasked,

    uint64 n (bytes that follow) | uint64 k (frames) | k x uint64 (frame sizes) | frames

whose one frame is a msgpack map with the keys ``compression``, ``python``
and ``pickle-protocol``. Anything else within the timeout is "not a Dask
scheduler". Only ``tcp://`` addresses are probed (other protocols are left
to Dask).
"""

from __future__ import annotations

import socket
import struct
import time
from urllib.parse import urlsplit

#: Port of an address without one (Dask's scheduler default).
DEFAULT_PORT = 8786
#: Seconds to wait for the connection and the scheduler's handshake.
DEFAULT_TIMEOUT = 10.0
#: A handshake is well under a kilobyte; more than this is some other protocol's bytes.
MAX_HANDSHAKE_BYTES = 1 << 16
_HANDSHAKE_KEYS = {"compression", "python", "pickle-protocol"}
_NONE_THERE = "--scheduler {!r}: no Dask scheduler answers there"
_FIX = "start one with `dask scheduler` and pass its tcp:// address, or leave --scheduler out for a local cluster"


def _host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of a ``tcp://host:port`` or ``host:port`` address; None for another protocol."""
    text = address if "://" in address else f"tcp://{address}"
    parts = urlsplit(text)
    if parts.scheme != "tcp":
        return None
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname:
        raise ValueError(f"--scheduler {address!r} is not an address like tcp://host:8786; {_FIX}")
    return parts.hostname, DEFAULT_PORT if port is None else port


def _receive(connection: socket.socket, n_bytes: int, deadline: float) -> bytes:
    chunks, received = [], 0
    while received < n_bytes:
        connection.settimeout(max(deadline - time.monotonic(), 1e-3))
        chunk = connection.recv(n_bytes - received)
        if not chunk:
            raise ConnectionError("the service closed the connection")
        chunks.append(chunk)
        received += len(chunk)
    return b"".join(chunks)


def _is_handshake(message: bytes) -> bool:
    """Whether ``message`` (the bytes after the length) is Dask's handshake: one msgpack map frame."""
    import msgpack

    if len(message) < 16:
        return False
    (n_frames,) = struct.unpack_from("<Q", message)
    if not 1 <= n_frames <= 16 or len(message) < 8 * (1 + n_frames):
        return False
    sizes = struct.unpack_from(f"<{n_frames}Q", message, 8)
    start = 8 * (1 + n_frames)
    if start + sum(sizes) != len(message):
        return False
    try:
        info = msgpack.unpackb(message[start : start + sizes[0]], raw=False, strict_map_key=False)
    except Exception:  # noqa: BLE001 - any undecodable frame means "not Dask"
        return False
    return isinstance(info, dict) and _HANDSHAKE_KEYS <= set(info)


def check_scheduler(address: str, timeout: float | None = None) -> None:
    """``ValueError`` naming ``--scheduler`` unless a Dask scheduler answers at ``address`` within ``timeout`` s
    (None: :data:`DEFAULT_TIMEOUT`).

    Connects, reads the handshake the scheduler sends on accepting (module
    doc) and closes; nothing is sent. O(1); at most ``timeout`` seconds.
    """
    timeout = DEFAULT_TIMEOUT if timeout is None else float(timeout)
    target = _host_port(address)
    if target is None:
        return
    deadline = time.monotonic() + timeout
    try:
        connection = socket.create_connection(target, timeout=timeout)
    except OSError as error:
        raise ValueError(f"{_NONE_THERE.format(address)}: cannot connect ({error.strerror or error}); {_FIX}") from None
    with connection:
        try:
            (n_bytes,) = struct.unpack("<Q", _receive(connection, 8, deadline))
            if not 16 <= n_bytes <= MAX_HANDSHAKE_BYTES:
                raise ValueError(
                    f"{_NONE_THERE.format(address)}: the service there is not a Dask scheduler (its "
                    f"first bytes are not Dask's handshake); {_FIX}"
                )
            message = _receive(connection, n_bytes, deadline)
        except socket.timeout:
            raise ValueError(
                f"{_NONE_THERE.format(address)}: a service accepts connections there but sent "
                f"no Dask handshake within {timeout:g} s (a web server or the dashboard port?); "
                f"{_FIX}"
            ) from None
        except OSError as error:
            raise ValueError(
                f"{_NONE_THERE.format(address)}: the connection failed before a Dask handshake "
                f"({error.strerror or error}); {_FIX}"
            ) from None
    if not _is_handshake(message):
        raise ValueError(
            f"{_NONE_THERE.format(address)}: the service there is not a Dask scheduler (its first "
            f"message is not Dask's handshake); {_FIX}"
        )
