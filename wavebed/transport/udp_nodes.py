"""The nodes over raw UDP: ``--transport udp`` (docs/ARCHITECTURE.md "Sessions and the wire").

UDP has no discovery and no keys, so the endpoints are fixed by role:

- the netem proxy binds one socket, its ``--listen`` address (default
  ``udp/127.0.0.1:7447``); everything the sides send arrives there
  (:class:`UdpHub`);
- a side binds one socket (its ``--listen``, default any free port) and
  ``connect()``\\ s it to the proxy's address (its ``--connect``): everything it
  publishes goes to the proxy, and the kernel hands it datagrams from that
  address only (:class:`UdpSpoke`).

The key a message is published on is not sent: the seal's MAC covers the
route the receiver expects for the claimed sender (:mod:`wavebed.split.protocol.seal`),
so a message moved to another inbox still fails. The proxy answers a HELLO
at the source address of that datagram (each datagram it receives is a
:class:`Datagram`, bytes that know their ``source``) and *pins* a role's inbox
to the source of the HELLO that made the side a member: from then on START,
frames and control go there only, whatever arrives from elsewhere.

What a forged source can do: nothing that needs the run key. A datagram that
does not open under the key gets no answer (the proxy is no reflector) and
changes no route; an authentic one sent again from another address fails the
replay guard (its counter is not fresh); only a machine on the path that
races a side's own HELLO can take its place, which such a machine can do to
any traffic by dropping it. No retransmission: a datagram lost in virtual time
stalls that run until ``--peer-timeout`` (loopback does not lose while the
receive buffers, :data:`RECV_BUFFER`, hold the lookahead).
"""

from __future__ import annotations

import contextlib
import errno
import socket
import time

from wavebed.transport.base import Transport, TransportClosed, TransportSetupError
from wavebed.transport.udp_transport import Address

DEFAULT_PORT = 7447
MAX_MESSAGE = 32 * 1024  # bytes a publish accepts; below loopback's MTU (no fragments)
RECV_BUFFER = 4 << 20  # SO_RCVBUF asked for (the kernel caps it at net.core.rmem_max)
_WAKE_S = 0.25  # a blocking recv re-checks for close() this often, s


class Datagram(bytes):
    """A received message that knows the ``(host, port)`` it came from."""

    source: Address


def parse_endpoint(text: str) -> Address:
    """``udp/HOST:PORT`` (or ``HOST:PORT``) → (host, port); TransportSetupError if not."""
    protocol, slash, rest = text.partition("/")
    if slash and protocol != "udp":
        raise TransportSetupError(
            f"{text}: a {protocol} endpoint with --transport udp (write udp/HOST:PORT)"
        )
    host, colon, port = (rest if slash else text).rpartition(":")
    if not (colon and host and port.isdigit() and int(port) < 65536):
        raise TransportSetupError(f"{text}: expected udp/HOST:PORT, e.g. udp/127.0.0.1:7447")
    return host.strip("[]"), int(port)


def _socket(bind: Address) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECV_BUFFER)
    try:
        sock.bind(bind)
    except OSError as err:
        sock.close()
        where = f"udp/{bind[0]}:{bind[1]}"
        if err.errno == errno.EADDRINUSE:
            raise TransportSetupError(
                f"{where}: the port is in use (another wavebed netem?); listen on a free one "
                f"with --listen udp/{bind[0]}:{bind[1] + 1} and give the sides the same --connect"
            ) from None
        raise TransportSetupError(f"cannot bind {where}: {err.strerror}") from None
    return sock


class _Inbox:
    """The one subscription of a UDP node: datagrams on its socket, in arrival order."""

    def __init__(self, key: str, sock: socket.socket):
        self.key, self._sock = key, sock
        self._timeout: float | None = -1.0
        self._closed = False

    def try_recv(self) -> Datagram | None:
        return self._recv_within(0.0)

    def recv(self, timeout: float | None = None) -> Datagram | None:
        """The next datagram within ``timeout`` s (None: until one comes or close)."""
        if timeout is not None:
            return self._recv_within(timeout)
        while (data := self._recv_within(_WAKE_S)) is None:
            pass
        return data

    def _recv_within(self, timeout: float) -> Datagram | None:
        """The next datagram within ``timeout`` s. An ICMP "port unreachable" (a send
        before the proxy listened) is skipped and the wait goes on: returning at once
        would make the join loop spin, which under SCHED_FIFO starved the proxy."""
        deadline = time.monotonic() + max(timeout, 0.0)
        while True:
            if self._closed:
                raise TransportClosed(f"subscription {self.key} is closed")
            self._set_timeout(max(deadline - time.monotonic(), 0.0))
            try:
                data, source = self._sock.recvfrom(MAX_MESSAGE + 1)
            except (TimeoutError, BlockingIOError):
                return None  # nothing within the timeout / nothing waiting (timeout 0)
            except ConnectionRefusedError:
                if time.monotonic() >= deadline:
                    return None
                continue
            except OSError as err:
                raise TransportClosed(f"subscription {self.key}: {err}") from None
            datagram = Datagram(data)
            datagram.source = source
            return datagram

    def _set_timeout(self, timeout: float) -> None:
        if timeout != self._timeout:  # settimeout(0.0) makes the socket non-blocking
            self._sock.settimeout(timeout)
            self._timeout = timeout

    def close(self) -> None:
        self._closed = True


class _UdpNode(Transport):
    """What both ends share: one socket, one subscription, ``with`` support."""

    max_message = MAX_MESSAGE

    def __init__(self, sock: socket.socket):
        self._sock = sock
        self._inbox: _Inbox | None = None
        self._closed = False

    def subscribe(self, key: str, timed_waits: bool = False) -> _Inbox:
        """The node's datagrams (``key`` names it; a socket wait is always timed)."""
        self._check_open()
        if self._inbox is not None:
            raise ValueError(f"a UDP node has one subscription ({self._inbox.key})")
        self._inbox = _Inbox(key, self._sock)
        return self._inbox

    def _send(self, data: bytes, to: Address | None) -> None:
        self._check_open()
        if len(data) > MAX_MESSAGE:
            raise ValueError(f"{len(data)} bytes > max_message {MAX_MESSAGE}; split the batch")
        with contextlib.suppress(ConnectionRefusedError):  # nobody listens there (yet)
            if to is None:
                self._sock.send(data)
            else:
                self._sock.sendto(data, to)

    def _check_open(self) -> None:
        if self._closed:
            raise TransportClosed("the UDP transport is closed")

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            if self._inbox is not None:
                self._inbox.close()
            self._sock.close()


class UdpHub(_UdpNode):
    """The proxy's end: bound to ``listen``; an inbox key is sent to its pinned address."""

    def __init__(self, listen: Address):
        super().__init__(_socket(listen))
        self.address: Address = self._sock.getsockname()
        self.routes: dict[str, Address] = {}

    def publish(self, key: str, data: bytes) -> None:
        """Send to the address pinned for ``key``; nowhere if none is (as Zenoh
        drops a put nobody subscribes to)."""
        address = self.routes.get(key)
        if address is not None:
            self._send(data, address)

    def send_to(self, key: str, data: bytes, address: Address) -> None:
        """Send one message to ``address`` (an answer to the datagram that came from it)."""
        self._send(data, address)

    def pin(self, key: str, address: Address) -> None:
        """From now on ``key`` goes to ``address``; the first pin stays (module doc)."""
        self.routes.setdefault(key, address)


class UdpSpoke(_UdpNode):
    """A side's end: bound to ``listen`` (port 0: any), connected to the proxy."""

    def __init__(self, proxy: Address, listen: Address = ("0.0.0.0", 0)):
        super().__init__(_socket(listen))
        try:
            self._sock.connect(proxy)
        except OSError as err:  # e.g. a host name that does not resolve
            self._sock.close()
            raise TransportSetupError(f"udp/{proxy[0]}:{proxy[1]}: {err.strerror}") from None
        self.address: Address = self._sock.getsockname()

    def publish(self, key: str, data: bytes) -> None:
        """Send to the proxy (``key`` is in the seal's MAC, not on the wire)."""
        self._send(data, None)


def open_udp(role: str, listen: tuple[str, ...], connect: tuple[str, ...]) -> UdpHub | UdpSpoke:
    """The UDP end of ``role`` (netem: a hub on ``listen``; a side: a spoke to ``connect``)."""
    if len(listen) > 1 or len(connect) > 1:
        raise TransportSetupError("--transport udp takes one --listen and one --connect")
    if role == "netem":
        return UdpHub(parse_endpoint(listen[0]) if listen else ("127.0.0.1", DEFAULT_PORT))
    proxy = parse_endpoint(connect[0]) if connect else ("127.0.0.1", DEFAULT_PORT)
    return UdpSpoke(proxy, parse_endpoint(listen[0]) if listen else ("0.0.0.0", 0))
