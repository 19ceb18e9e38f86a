"""Transports over real sockets: Zenoh peers on tcp/127.0.0.1 and plain UDP.

Every wait has a timeout and every session is closed, so a failure fails
rather than hangs.
"""

import threading
import time

import numpy as np
import pytest

from wavebed.core.run_id import run_id_from_name
from wavebed.split.protocol.wire import (
    Channel,
    Flag,
    Frame,
    RejectCounter,
    decode,
    decode_batch,
    encode,
)
from wavebed.split.session.keys import key
from wavebed.transport.base import TransportClosed, free_port
from wavebed.transport.udp_transport import MAX_DATAGRAM, UdpTransport
from wavebed.transport.zenoh_transport import LOW_LATENCY_MAX_MESSAGE, ZenohTransport, zenoh_config

RUN = run_id_from_name("transport-test")
TOPIC = key(RUN, "robot", "out")
WAIT_S = 10.0


def frames(n, width=6):
    return [
        Frame(
            channel=Channel.ROBOT_OUT,
            flags=Flag.END_OF_RUN if i == n - 1 else Flag.NONE,
            session=RUN,
            seq=i,
            send_tick=i,
            payload=np.arange(width) + 0.5 * i,
        )
        for i in range(n)
    ]


def pack(frames: list[Frame], max_bytes: int) -> list[bytes]:
    """The frames' bytes, in order, greedily joined into messages of at most ``max_bytes``."""
    messages: list[bytes] = []
    for data in map(encode, frames):
        if messages and len(messages[-1]) + len(data) <= max_bytes:
            messages[-1] += data
        else:
            messages.append(data)
    return messages


def receive(subscription, n):
    received = []
    for _ in range(n):
        data = subscription.recv(timeout=WAIT_S)
        assert data is not None, f"timed out after {len(received)} of {n} messages"
        received.append(data)
    return received


@pytest.fixture
def zenoh_pair():
    """(listener, connector): two Zenoh peers in this process over tcp/127.0.0.1."""
    endpoint = f"tcp/127.0.0.1:{free_port('tcp')}"
    with ZenohTransport([endpoint], []) as listener, ZenohTransport([], [endpoint]) as connector:
        yield listener, connector


@pytest.fixture
def udp_pair():
    """(receiver, sender, subscription) over UDP on 127.0.0.1."""
    with UdpTransport({}, {TOPIC: ("127.0.0.1", 0)}) as receiver:
        subscription = receiver.subscribe(TOPIC)
        with UdpTransport({TOPIC: subscription.address}) as sender:
            yield receiver, sender, subscription


def test_key_carries_the_run():
    assert key("paper_fig5", "robot", "out") == "wavebed/paper_fig5/robot/out"
    assert key(RUN, "robot", "in") == f"wavebed/{RUN:016x}/robot/in"


@pytest.mark.parametrize("bad", ["", "a/b", "a*", "$x", "x?", "#"])
def test_key_rejects_chunks_zenoh_would_misread(bad):
    with pytest.raises(ValueError):
        key(bad, "robot")
    with pytest.raises(ValueError):
        key("run", bad)


def test_zenoh_config_applies_peer_low_latency_settings():
    config = zenoh_config(["tcp/127.0.0.1:7000"], ["tcp/127.0.0.1:7001"])
    assert config.get_json("mode") == '"peer"'
    assert config.get_json("listen/endpoints") == '["tcp/127.0.0.1:7000"]'
    assert config.get_json("connect/endpoints") == '["tcp/127.0.0.1:7001"]'
    assert config.get_json("scouting/multicast/enabled") == "false"
    assert config.get_json("transport/unicast/lowlatency") == "true"
    assert config.get_json("transport/unicast/qos/enabled") == "false"


def test_zenoh_config_file_wins_where_it_sets_a_key(tmp_path):
    path = tmp_path / "zenoh.json5"
    path.write_text(
        """{
          // a standard Zenoh config file: what it sets, it keeps
          connect: { endpoints: ["tcp/127.0.0.1:9999"] },
          scouting: { multicast: { enabled: true } },
          transport: { unicast: { qos: { enabled: false }, lowlatency: true } },
        }"""
    )
    config = zenoh_config([], ["tcp/127.0.0.1:7001"], path)
    assert config.get_json("connect/endpoints") == '["tcp/127.0.0.1:9999"]'
    assert config.get_json("scouting/multicast/enabled") == "true"
    assert config.get_json("mode") == '"peer"'  # not in the file: ours
    assert config.get_json("listen/endpoints") == "[]"


def test_zenoh_config_without_low_latency_keeps_zenoh_transport_defaults():
    config = zenoh_config([], [], low_latency=False)
    assert config.get_json("transport/unicast/lowlatency") == "false"
    assert config.get_json("transport/unicast/qos/enabled") == "true"


def test_zenoh_frames_arrive_intact_and_in_order(zenoh_pair):
    listener, connector = zenoh_pair
    subscription = listener.subscribe(TOPIC)
    assert connector.wait_matched(TOPIC, WAIT_S)
    sent = frames(200)
    for frame in sent:
        connector.publish(TOPIC, encode(frame))
    received = [decode(d, RUN, Channel.ROBOT_OUT) for d in receive(subscription, len(sent))]
    assert received == sent
    assert subscription.try_recv() is None


def test_zenoh_works_both_ways_and_carries_batches_split_to_fit(zenoh_pair):
    listener, connector = zenoh_pair
    down = key(RUN, "robot", "in")
    subscription = connector.subscribe(down)
    assert listener.wait_matched(down, WAIT_S)
    batch = frames(2000)  # 192 kB: several messages of ≤ 32 KiB
    messages = pack(batch, listener.max_message)
    assert len(messages) == 6
    for message in messages:
        listener.publish(down, message)
    rejects = RejectCounter()
    received = [
        frame
        for data in receive(subscription, len(messages))
        for frame in decode_batch(data, RUN, Channel.ROBOT_OUT, rejects)
    ]
    assert received == batch
    assert rejects.total == 0


def test_low_latency_zenoh_refuses_messages_it_could_lose(zenoh_pair):
    _, connector = zenoh_pair
    assert connector.max_message == LOW_LATENCY_MAX_MESSAGE
    with pytest.raises(ValueError, match="max_message"):
        connector.publish(TOPIC, bytes(LOW_LATENCY_MAX_MESSAGE + 1))


def test_zenoh_without_low_latency_carries_a_large_message():
    endpoint = f"tcp/127.0.0.1:{free_port('tcp')}"
    with (
        ZenohTransport([endpoint], [], low_latency=False) as listener,
        ZenohTransport([], [endpoint], low_latency=False) as connector,
    ):
        subscription = listener.subscribe(TOPIC)
        assert connector.wait_matched(TOPIC, WAIT_S)
        batch = frames(5000)  # 480 kB in one message
        connector.publish(TOPIC, b"".join(map(encode, batch)))
        (data,) = receive(subscription, 1)
        assert decode_batch(data, RUN) == batch


def test_zenoh_peer_may_connect_before_the_listener_exists():
    endpoint = f"tcp/127.0.0.1:{free_port('tcp')}"
    with ZenohTransport([], [endpoint]) as early:
        time.sleep(0.2)
        with ZenohTransport([endpoint], []) as late:
            subscription = late.subscribe(TOPIC)
            assert early.wait_matched(TOPIC, WAIT_S)
            early.publish(TOPIC, b"hello")
            assert subscription.recv(timeout=WAIT_S) == b"hello"


def test_udp_frames_arrive_intact_and_in_order(udp_pair):
    _, sender, subscription = udp_pair
    sent = frames(200)
    for frame in sent:
        sender.publish(TOPIC, encode(frame))
    received = [decode(d, RUN, Channel.ROBOT_OUT) for d in receive(subscription, len(sent))]
    assert received == sent
    assert subscription.try_recv() is None


def test_udp_refuses_unknown_keys_and_oversized_datagrams(udp_pair):
    receiver, sender, _ = udp_pair
    with pytest.raises(KeyError):
        sender.publish("wavebed/x/nowhere", b"")
    with pytest.raises(KeyError):
        receiver.subscribe("wavebed/x/nowhere")
    with pytest.raises(ValueError, match="UDP limit"):
        sender.publish(TOPIC, bytes(MAX_DATAGRAM + 1))


@pytest.fixture(params=["zenoh", "udp"])
def receiver(request):
    """(transport, subscription) of either backend, nothing published to it."""
    if request.param == "zenoh":
        with ZenohTransport([f"tcp/127.0.0.1:{free_port('tcp')}"], []) as transport:
            yield transport, transport.subscribe(TOPIC)
    else:
        with UdpTransport({}, {TOPIC: ("127.0.0.1", 0)}) as transport:
            yield transport, transport.subscribe(TOPIC)


def test_recv_returns_none_after_its_timeout(receiver):
    _, subscription = receiver
    assert subscription.try_recv() is None
    start = time.perf_counter()
    assert subscription.recv(timeout=0.05) is None
    assert 0.04 < time.perf_counter() - start < 1.0
    assert subscription.recv(timeout=0.0) is None


def test_close_wakes_a_blocked_recv(receiver):
    transport, subscription = receiver
    outcome = []

    def wait_forever():
        try:
            outcome.append(subscription.recv())
        except TransportClosed as err:
            outcome.append(err)

    thread = threading.Thread(target=wait_forever, daemon=True)
    thread.start()
    time.sleep(0.1)
    transport.close()
    thread.join(timeout=5.0)
    assert not thread.is_alive(), "recv() stayed blocked after close()"
    assert isinstance(outcome[0], TransportClosed)


def test_closed_transport_refuses_work(receiver):
    transport, subscription = receiver
    transport.close()
    transport.close()  # idempotent
    with pytest.raises(TransportClosed):
        subscription.try_recv()
    with pytest.raises(TransportClosed):
        subscription.recv(timeout=0.01)
    with pytest.raises(TransportClosed):
        transport.publish(TOPIC, b"x")
    with pytest.raises(TransportClosed):
        transport.subscribe(TOPIC)
