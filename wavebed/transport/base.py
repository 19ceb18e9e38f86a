"""The transport the nodes talk through: publish bytes on a key, receive them.

A node needs four things from a transport and nothing more: ``publish(key,
data)``, ``subscribe(key)`` giving a :class:`Subscription` it polls with
``try_recv()`` (real-time ticks) or waits on with ``recv(timeout)`` (virtual
time), and ``close()``. Backends:

- :class:`wavebed.transport.zenoh_transport.ZenohTransport`: Eclipse Zenoh peer with
  explicit endpoints (docs/ARCHITECTURE.md "Sessions and the wire"), the one the split modes use.
- :class:`wavebed.transport.udp_transport.UdpTransport`: plain UDP sockets, the
  latency baseline.
- :mod:`wavebed.transport.udp_nodes`: the nodes' ends over plain UDP
  (``--transport udp``): the proxy's hub, a side's spoke (docs/ARCHITECTURE.md "Sessions and the
  wire").

Keys are opaque here; the split runtime names them
(:func:`wavebed.split.session.keys.key`, docs/ARCHITECTURE.md "Sessions and the wire").
"""

from __future__ import annotations

import socket
from types import TracebackType
from typing import Protocol, Self


class TransportClosed(ConnectionError):
    """The transport or subscription was closed while (or before) receiving."""


class TransportSetupError(RuntimeError):
    """The transport cannot open: an endpoint in use or malformed, a bad config
    file. The message is one line that says what to change (bad input: exit 2)."""


class Subscription(Protocol):
    """Messages published on one key, in arrival order."""

    key: str

    def recv(self, timeout: float | None = None) -> bytes | None:
        """The next message; wait at most ``timeout`` s (None: forever).

        Returns None on timeout; raises TransportClosed once closed.
        """
        ...

    def try_recv(self) -> bytes | None:
        """The next message if one is waiting, else None (never blocks)."""
        ...

    def close(self) -> None:
        """Stop receiving; idempotent."""
        ...


class Transport(Protocol):
    """Publish/subscribe of opaque byte messages; a context manager.

    Backends inherit from this class to get ``with`` support; ``close()``
    releases every socket/session and every subscription made from it.
    ``max_message`` is the largest message ``publish`` accepts, bytes.
    """

    max_message: int

    def publish(self, key: str, data: bytes) -> None:
        """Send ``data`` to every subscriber of ``key`` (no wildcards)."""
        ...

    def subscribe(self, key: str) -> Subscription:
        """Start receiving what is published on ``key``."""
        ...

    def close(self) -> None:
        """Release everything; idempotent."""
        ...

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def free_port(kind: str = "tcp", host: str = "127.0.0.1") -> int:
    """A port the OS reports free now (bind to port 0); ``kind`` is tcp or udp.

    Another process may take it before you bind it: fine for tests and benches.
    """
    if kind not in ("tcp", "udp"):
        raise ValueError(f"kind must be 'tcp' or 'udp', got {kind!r}")
    sock_type = socket.SOCK_STREAM if kind == "tcp" else socket.SOCK_DGRAM
    with socket.socket(socket.AF_INET, sock_type) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])
