"""Receiver sanity, independent of the MAC: the side's and the proxy's inbox checks.

Messages here are sealed with the run key and this session's ids (what a
broken or compromised peer could send): each check must still keep a bad
frame from the block (the side) or from the delay model (the proxy), and
count it under its reason (wavebed/split/protocol/rejects.py). In process, real
classes; the proxy fuzz uses a real (unconnected) Zenoh transport.
"""

from __future__ import annotations

import contextlib
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.split.helpers import ROOT
from wavebed.core.playout import PlayoutBuffer
from wavebed.core.run import EndedBy
from wavebed.core.scenario_load import load_scenario
from wavebed.split.protocol.seal import MacKey, Sealer, Sender
from wavebed.split.protocol.wire import UNSTAMPED, Channel, Flag, Frame, decode_batch, encode
from wavebed.split.proxy.node import Proxy
from wavebed.split.proxy.relay import virtual_messages
from wavebed.split.session.options import NodeOptions
from wavebed.split.session.postman import Postman
from wavebed.split.side.inbox import SideInbox
from wavebed.transport.zenoh_transport import ZenohTransport

KEY = MacKey(bytes(range(32)))
SESSION = 0x5E55_1011
ROUTE = "wavebed/run/robot/in"
STEPS = 1000


def side_inbox() -> tuple[SideInbox, Sealer]:
    inbox = SideInbox(KEY, ROUTE, Channel.ROBOT_IN, PlayoutBuffer(3), 3, STEPS, 0.001)
    inbox.bind(SESSION, horizon=10, margin=0.005)
    return inbox, Sealer(KEY, Sender.NETEM, SESSION)


def sample(send: int, release: int, width: int = 3, **fields) -> Frame:
    values = {"channel": Channel.ROBOT_IN, "session": SESSION, "seq": max(send, 0), **fields}
    return Frame(send_tick=send, release_tick=release, payload=np.full(width, 0.1), **values)


def ctrl(flags: Flag, channel=Channel.ROBOT_IN, send: int = -1, release: int = -1) -> Frame:
    return Frame(
        channel=channel, flags=flags, session=SESSION, seq=0, send_tick=send, release_tick=release
    )


def give(inbox: SideInbox, sealer: Sealer, *frames: Frame, now_tick=None) -> dict[str, int]:
    inbox.absorb(sealer.seal(ROUTE, b"".join(map(encode, frames))), 0, now_tick)
    return {k: v for k, v in inbox.stats.rejected.items() if v}


def test_a_genuine_sample_reaches_the_buffer():
    inbox, sealer = side_inbox()
    assert give(inbox, sealer, ctrl(Flag.HORIZON, release=20), sample(5, 8)) == {}
    assert inbox.stats.received == 1 and inbox.buffer.pending == 1 and inbox.horizon == 20


@pytest.mark.parametrize(
    ("frame", "reason"),
    [
        (sample(11, 30), "tick"),  # virtual time: sent after the horizon (10)
        (sample(-1, 3), "tick"),
        (sample(2**62, 2**62 + 1), "tick"),  # the takeover frame
        (sample(5, 5), "release"),  # released in the tick it was sent
        (sample(5, UNSTAMPED), "release"),
        (sample(5, 8, width=6), "length"),
        (sample(5, 8, flags=Flag.DIVERGED), "flags"),
        (sample(5, 8, channel=Channel.CONTROLLER_IN), "channel"),
        (sample(5, 8, session=SESSION + 1), "session"),  # another session's frame
    ],
)
def test_an_insane_sample_never_reaches_the_buffer(frame, reason):
    inbox, sealer = side_inbox()
    assert give(inbox, sealer, frame) == {reason: 1}
    assert inbox.buffer.pending == 0 and inbox.stats.received == 0


def test_real_time_takes_samples_up_to_the_wall_clock_tick_plus_the_proxy_lead():
    inbox, sealer = side_inbox()  # lead = ceil((margin 0.005 + skew 0.05) / dt) = 55 ticks
    assert inbox.lead_ticks == 55
    assert give(inbox, sealer, sample(150, 160), now_tick=100.7) == {}
    assert give(inbox, sealer, sample(156, 160), now_tick=100.7) == {"tick": 1}


@pytest.mark.parametrize(
    ("horizon", "ok"), [(10, True), (500, True), (STEPS - 1, True), (9, False), (STEPS, False)]
)
def test_a_horizon_never_goes_backwards_nor_past_the_last_tick(horizon, ok):
    inbox, sealer = side_inbox()
    rejected = give(inbox, sealer, ctrl(Flag.HORIZON, release=horizon))
    assert (rejected == {}, inbox.horizon) == (ok, horizon if ok else 10)


def test_the_peers_end_stops_the_side_and_an_end_outside_the_run_is_refused():
    inbox, sealer = side_inbox()
    assert give(inbox, sealer, ctrl(Flag.END_OF_RUN, send=STEPS)) == {"tick": 1}
    assert inbox.stop_before == STEPS
    assert give(inbox, sealer, ctrl(Flag.END_OF_RUN | Flag.STOP, send=42)) == {"tick": 1}
    assert inbox.stop_before == 43 and inbox.peer_stopped and inbox.known_until == STEPS - 1


def test_only_the_sessions_proxy_can_abort_and_heartbeats_are_just_heard():
    inbox, sealer = side_inbox()
    assert give(inbox, sealer, ctrl(Flag.HEARTBEAT, Channel.CONTROL)) == {}
    assert give(inbox, sealer, ctrl(Flag.HORIZON, Channel.CONTROL)) == {"flags": 1}
    other = Sealer(MacKey(b"not the run key, 16+"), Sender.NETEM, SESSION)
    abort = ctrl(Flag.ABORTED | Flag.PEER_LOST, Channel.CONTROL)
    assert give(inbox, other, abort) == {"flags": 1, "mac": 1} and inbox.aborted is None
    stranger = Sealer(KEY, Sender.NETEM, SESSION + 1)  # the run key, another session
    assert give(inbox, stranger, abort) == {"flags": 1, "mac": 1, "session": 1}
    assert give(inbox, sealer, abort) and inbox.aborted == EndedBy.PEER_LOST


def test_a_virtual_time_batch_gets_the_same_checks_as_one_numpy_block():
    inbox, sealer = side_inbox()
    batch = [sample(s, s + 3) for s in range(20)]  # 20 · 72 bytes: the block path
    batch[7] = sample(25, 40)  # sent after the horizon this message brings (20)
    batch[9] = sample(9, 9)
    assert give(inbox, sealer, ctrl(Flag.HORIZON, release=20), *batch) == {"tick": 1, "release": 1}
    assert inbox.stats.received == 18 and inbox.buffer.pending == 18


def test_a_message_sent_again_is_a_replay():
    inbox, sealer = side_inbox()
    data = sealer.seal(ROUTE, encode(sample(5, 8)))
    inbox.absorb(data, 0)
    inbox.absorb(data, 0)
    assert inbox.stats.received == 1 and inbox.stats.rejected["replay"] == 1


# -- the proxy -------------------------------------------------------------------
OURS = 0  # placeholder session id in a frame: replaced by the proxy's own


@contextlib.contextmanager
def running_proxy():
    """A proxy whose session has started with a robot (instance 11) and a controller."""
    scenario = load_scenario(ROOT / "scenarios" / "paper_fig8.toml", ["t_end=1"])
    with ZenohTransport() as transport:  # no endpoints: what it publishes goes nowhere
        node = Proxy(scenario, NodeOptions(run="run"), KEY, 3)
        node.postman = Postman.of(transport, KEY, Sender.NETEM, node.session)
        node.admission.members.update(robot=11, controller=22)
        node.admission.started = True
        node.robot = Sealer(KEY, Sender.ROBOT, 11)  # type: ignore[attr-defined]
        yield node


@pytest.fixture
def proxy():
    with running_proxy() as node:
        yield node


@pytest.fixture(scope="module")
def fuzzed_proxy():
    with running_proxy() as node:
        yield node


def robot_says(proxy, *frames: Frame):
    """What the proxy takes from one message of its robot holding ``frames``."""
    frames = tuple(replace(f, session=proxy.session) if f.session == OURS else f for f in frames)
    body = b"".join(map(encode, frames))
    return proxy.take(proxy.robot.seal("wavebed/run/robot/out", body))


def sends(incoming) -> list[int]:
    """The send ticks of what the proxy took (records of a batch, or frames)."""
    if incoming.block is not None:
        return incoming.block["send_tick"].tolist()
    return [f.send_tick for f in incoming.frames]


def out(send: int, width: int = 6, **fields) -> Frame:
    values = {"channel": Channel.ROBOT_OUT, "session": OURS, "seq": max(send, 0), **fields}
    return Frame(send_tick=send, payload=np.full(width, 0.2), **values)


def test_the_proxy_takes_a_members_samples_in_send_order_only(proxy):
    assert sends(robot_says(proxy, out(0), out(1), out(2))) == [0, 1, 2]
    bad = [
        out(2),  # sent before: not after the last send tick
        out(2**62),  # the OverflowError frame
        out(3, release_tick=9),  # already stamped
        out(4, width=3),
        out(5, channel=Channel.CONTROLLER_OUT),
        out(6, flags=Flag.HORIZON),
        out(7, session=SESSION),  # another session's id in the header
    ]
    for frame in bad:
        assert robot_says(proxy, frame) is None
    rejected = {k: v for k, v in proxy.rejected.items() if v}
    assert rejected == {
        "tick": 2,
        "release": 1,
        "length": 1,
        "channel": 1,
        "flags": 1,
        "session": 1,
    }
    assert sends(robot_says(proxy, out(3))) == [3]


def test_the_proxy_checks_a_virtual_time_batch_as_one_block(proxy):
    batch = [out(s) for s in range(15)]  # 15 · 96 bytes: the block path
    batch[4] = out(2**62)
    batch[6] = out(5)  # not after the send tick before it
    got = robot_says(proxy, *batch)
    assert got.block is not None and sends(got) == [0, 1, 2, 3, 5, 7, 8, 9, 10, 11, 12, 13, 14]
    assert {k: v for k, v in proxy.rejected.items() if v} == {"tick": 2}


def test_the_proxy_refuses_frames_of_a_side_that_is_not_a_member_and_replays(proxy):
    intruder = Sealer(KEY, Sender.ROBOT, 99)
    frame = replace(out(500), session=proxy.session)
    assert proxy.take(intruder.seal("wavebed/run/robot/out", encode(frame))) is None
    data = proxy.robot.seal("wavebed/run/robot/out", encode(frame))
    assert proxy.take(data) is not None and proxy.take(data) is None
    assert (proxy.rejected["session"], proxy.rejected["replay"]) == (1, 1)


frames = st.builds(
    lambda channel, flags, ours, send, release, width: Frame(
        channel=channel,
        flags=flags,
        session=OURS if ours else SESSION,
        seq=0,
        send_tick=send,
        release_tick=release,
        payload=np.full(width, 0.3),
    ),
    st.sampled_from(list(Channel)),
    st.sampled_from([Flag.NONE, Flag.END_OF_RUN, Flag.HORIZON, Flag.ABORTED, Flag(0xFFFF)]),
    st.booleans(),
    st.one_of(st.integers(-(2**63), 2**63 - 1), st.integers(-3, 1200)),
    st.one_of(st.integers(-(2**63), 2**63 - 1), st.integers(-3, 1200)),
    st.integers(0, 8),
)


@pytest.mark.slow
@settings(max_examples=400, deadline=None)
@given(st.lists(frames, min_size=1, max_size=24))  # over 1 KiB: the batch path too
def test_the_proxy_survives_any_authentic_frames_and_relays_only_sane_ones(fuzzed_proxy, batch):
    proxy = fuzzed_proxy
    incoming = robot_says(proxy, *batch)
    if incoming is None:
        return
    assert all(0 <= s < proxy.scenario.steps for s in sends(incoming))
    for _, body in virtual_messages(proxy, incoming):
        for frame in decode_batch(body, proxy.session):
            if frame.flags & Flag.HORIZON:
                assert frame.release_tick <= proxy.scenario.steps - 1
            elif not frame.flags:
                assert frame.release_tick > frame.send_tick
