"""The nodes' UDP ends (wavebed/transport/udp_nodes.py): endpoints, routes, what a
forged source can do (docs/ARCHITECTURE.md "Sessions and the wire"). Real sockets on loopback."""

from __future__ import annotations

import socket
import time

import pytest

from robot_side.robots import load_resolved
from tests.split.helpers import ROOT
from tests.split.nodes import run_key
from wavebed.core.scenario_load import load_scenario
from wavebed.split.protocol.handshake import canonical_scenario, encode_message, fingerprint, hex_id
from wavebed.split.protocol.seal import Kind, MacKey, Sender
from wavebed.split.proxy.node import Proxy
from wavebed.split.session.keys import all_outboxes, inbox, outbox
from wavebed.split.session.options import NodeOptions
from wavebed.split.session.postman import Postman
from wavebed.transport.base import TransportSetupError
from wavebed.transport.udp_nodes import UdpHub, UdpSpoke, open_udp, parse_endpoint

LOOPBACK = ("127.0.0.1", 0)
WAIT_S = 2.0


@pytest.mark.parametrize(
    ("text", "address"),
    [("udp/127.0.0.1:7447", ("127.0.0.1", 7447)), ("netem:9000", ("netem", 9000))],
)
def test_endpoint_is_udp_host_and_port(text, address):
    assert parse_endpoint(text) == address


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("tcp/127.0.0.1:7447", "a tcp endpoint with --transport udp"),
        ("udp/127.0.0.1", "expected udp/HOST:PORT"),
        ("udp/:7447", "expected udp/HOST:PORT"),
        ("udp/host:99999", "expected udp/HOST:PORT"),
    ],
)
def test_a_bad_endpoint_is_one_line_naming_it(text, says):
    with pytest.raises(TransportSetupError) as info:
        parse_endpoint(text)
    assert says in str(info.value) and text in str(info.value) and "\n" not in str(info.value)


def test_a_port_in_use_says_which_and_suggests_another():
    with UdpHub(LOOPBACK) as first, pytest.raises(TransportSetupError) as info:
        UdpHub(first.address)
    assert "the port is in use" in str(info.value) and f":{first.address[1] + 1}" in str(info.value)


def test_a_side_sends_to_the_proxy_and_hears_only_the_proxy():
    with UdpHub(LOOPBACK) as hub, UdpSpoke(hub.address, LOOPBACK) as side:
        at_hub, at_side = hub.subscribe("hub"), side.subscribe("side")
        side.publish("any/key", b"hello")
        got = at_hub.recv(WAIT_S)
        assert got == b"hello" and got.source == side.address
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:
            stranger.sendto(b"not the proxy", side.address)
        hub.send_to("k", b"answer", got.source)
        assert at_side.recv(WAIT_S) == b"answer"  # the stranger's datagram was not delivered
        assert at_side.try_recv() is None


def test_a_side_may_send_before_the_proxy_listens():
    with UdpHub(LOOPBACK) as probe:
        gone = probe.address
    with open_udp("robot", (), (f"udp/{gone[0]}:{gone[1]}",)) as side:
        inbox_ = side.subscribe("side")
        for _ in range(3):  # ICMP port unreachable must not surface as an error...
            side.publish("k", b"hello?")
            began = time.monotonic()
            assert inbox_.recv(0.2) is None
            assert time.monotonic() - began >= 0.19  # ...nor end the wait early (a spin)


def test_a_key_goes_to_the_first_address_pinned_for_it():
    with (
        UdpHub(LOOPBACK) as hub,
        UdpSpoke(hub.address, LOOPBACK) as a,
        UdpSpoke(hub.address, LOOPBACK) as b,
    ):
        at_a, at_b = a.subscribe("a"), b.subscribe("b")
        hub.publish("robot/in", b"nobody yet")  # no route: dropped, as Zenoh drops it
        hub.pin("robot/in", a.address)
        hub.pin("robot/in", b.address)
        hub.publish("robot/in", b"for a")
        assert at_a.recv(WAIT_S) == b"for a"
        assert at_b.recv(0.2) is None


def _hello(canonical: dict, session: str) -> bytes:
    return encode_message(
        "hello",
        role="robot",
        session=session,
        zid="",
        fingerprint=fingerprint(canonical),
        scenario=canonical,
    )


def test_a_replayed_hello_from_another_address_gets_nothing_and_moves_no_route(tmp_path):
    scenario = load_scenario(ROOT / "scenarios" / "paper_fig9.toml", [])
    model, _ = load_resolved(scenario)
    run = "udp-forged-source"
    key = MacKey(run_key())
    proxy = Proxy(scenario, NodeOptions(run=run, out=tmp_path, transport="udp"), key, model.nv)
    canonical = canonical_scenario(scenario, "virtual")
    route = outbox(run, "robot")
    with (
        UdpHub(LOOPBACK) as hub,
        UdpSpoke(hub.address, LOOPBACK) as side,
        UdpSpoke(hub.address, LOOPBACK) as thief,
    ):
        proxy.postman = Postman.of(hub, key, Sender.NETEM, proxy.session)
        at_proxy = hub.subscribe(all_outboxes(run))
        at_side, at_thief = side.subscribe("side"), thief.subscribe("thief")
        robot = Postman.of(side, key, Sender.ROBOT, 5)
        robot.send(route, _hello(canonical, ""), Kind.HANDSHAKE)
        proxy.take(at_proxy.recv(WAIT_S))
        assert at_side.recv(WAIT_S) is not None  # READY, at the HELLO's source
        bound = robot.sealer.seal(route, _hello(canonical, hex_id(proxy.session)), Kind.HANDSHAKE)
        side.publish(route, bound)
        proxy.take(at_proxy.recv(WAIT_S))
        assert proxy.admission.members == {"robot": 5}
        assert hub.routes == {inbox(run, "robot"): side.address}
        assert at_side.recv(WAIT_S) is not None  # its second READY
        thief.publish(route, bound)  # the same authentic bytes, from another address
        thief.publish(route, b"\0" * 64)  # and one that does not open under the key
        for _ in range(2):
            proxy.take(at_proxy.recv(WAIT_S))
        assert proxy.rejected["replay"] == 1 and proxy.rejected["magic"] == 1
        assert hub.routes == {inbox(run, "robot"): side.address}
        assert at_thief.recv(0.2) is None  # no answer: the proxy reflects nothing
