"""Plain UDP backend of :class:`wavebed.transport.base.Transport`: the latency baseline.

There is no discovery: an explicit table maps each key to an address.
``targets[key] = (host, port)`` is where ``publish(key, ...)`` sends (one
datagram per message, at most :data:`MAX_DATAGRAM` bytes); ``listen[key] =
(host, port)`` is the socket ``subscribe(key)`` binds (port 0: any free
port, see :attr:`UdpSubscription.address`). Loopback UDP does not lose or
reorder in practice, but nothing here guarantees it.
"""

from __future__ import annotations

import socket
from collections.abc import Mapping

from wavebed.transport.base import Transport, TransportClosed

Address = tuple[str, int]
MAX_DATAGRAM = 65507  # largest UDP payload over IPv4, bytes
_WAKE_S = 0.25  # a blocking recv re-checks for close() this often, s


class UdpSubscription:
    """Datagrams arriving at one bound socket (``address`` = (host, port))."""

    def __init__(self, key: str, address: Address, recv_buffer: int = 1 << 20):
        self.key = key
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, recv_buffer)
        self._sock.bind(address)
        self.address: Address = self._sock.getsockname()
        self._timeout: float | None = -1.0
        self._closed = False

    def try_recv(self) -> bytes | None:
        """The next datagram if one is waiting, else None."""
        return self._recv_within(0.0)

    def recv(self, timeout: float | None = None) -> bytes | None:
        """The next datagram, waiting at most ``timeout`` s (None: until closed)."""
        if timeout is not None:
            return self._recv_within(timeout)
        while True:
            data = self._recv_within(_WAKE_S)
            if data is not None:
                return data

    def _recv_within(self, timeout: float) -> bytes | None:
        self._check_open()
        timeout = max(timeout, 0.0)
        if timeout != self._timeout:  # settimeout(0.0) makes the socket non-blocking
            self._sock.settimeout(timeout)
            self._timeout = timeout
        try:
            return self._sock.recv(MAX_DATAGRAM + 1)
        except (TimeoutError, BlockingIOError):  # timed out / nothing waiting (timeout 0)
            return None
        except OSError as err:
            raise TransportClosed(f"subscription {self.key}: {err}") from None

    def _check_open(self) -> None:
        if self._closed:
            raise TransportClosed(f"subscription {self.key} is closed")

    def close(self) -> None:
        """Close the socket; a blocked ``recv()`` raises TransportClosed within 0.25 s."""
        if not self._closed:
            self._closed = True
            self._sock.close()


class UdpTransport(Transport):
    """UDP sockets behind the Transport interface; see the module doc for the tables."""

    def __init__(
        self,
        targets: Mapping[str, Address],
        listen: Mapping[str, Address] | None = None,
    ):
        self.max_message = MAX_DATAGRAM
        self._targets = dict(targets)
        self._listen = dict(listen or {})
        self._send = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._subscriptions: list[UdpSubscription] = []
        self._closed = False

    def publish(self, key: str, data: bytes) -> None:
        """Send ``data`` as one datagram to ``targets[key]``."""
        if self._closed:
            raise TransportClosed("the UDP transport is closed")
        if key not in self._targets:
            raise KeyError(f"no UDP target for key {key!r}")
        if len(data) > MAX_DATAGRAM:
            raise ValueError(f"{len(data)} bytes > {MAX_DATAGRAM}, the UDP limit")
        self._send.sendto(data, self._targets[key])

    def subscribe(self, key: str) -> UdpSubscription:
        """Bind the socket listed for ``key`` (one subscription per key)."""
        if self._closed:
            raise TransportClosed("the UDP transport is closed")
        if key not in self._listen:
            raise KeyError(f"no UDP listen address for key {key!r}")
        subscription = UdpSubscription(key, self._listen[key])
        self._subscriptions.append(subscription)
        return subscription

    def close(self) -> None:
        """Close every socket; idempotent."""
        if not self._closed:
            self._closed = True
            for subscription in self._subscriptions:
                subscription.close()
            self._send.close()
