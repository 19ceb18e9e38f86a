"""An attacker on the Zenoh network (a real peer) cannot move the robot or stop the run.

Virtual time, so "nothing got in" is exact: the plant's trajectory equals the
in-process run bit for bit, every node exits 0, and each kind of forged
message is counted under its reason (wavebed/split/protocol/rejects.py) by the node
it was sent to.
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import replace

import pytest

from tests.split.helpers import load_signals, sim
from tests.split.nodes import (
    FIG8,
    Attacker,
    Session,
    control,
    run_key,
    sample,
    sealed,
    version1,
)
from wavebed.split.protocol.seal import Kind, MacKey, Sealer, Sender
from wavebed.split.protocol.wire import Channel, Flag, encode
from wavebed.split.session.keys import inbox, outbox
from wavebed.transport.base import free_port

WRONG_KEY = bytes(range(32))
FOREIGN = 0x5EC0_0000_0000_0001  # a session id that is not this run's


def _session_id(proxy_text: str) -> int:
    return int(re.search(r"\(session ([0-9a-f]{16})\)", proxy_text).group(1), 16)


def _robot_inbox_attacks(run: str, session: int) -> dict[str, list[bytes]]:
    """What the attacker puts on the robot's inbox, by the reason it must be refused."""
    route = inbox(run, "robot")
    takeover = sample(Channel.ROBOT_IN, 3)  # send tick 2**40, released at 0: it would win
    end = control(Channel.ROBOT_IN, Flag.END_OF_RUN, send_tick=1)  # would stop after 1 tick
    horizon = control(Channel.ROBOT_IN, Flag.HORIZON, release_tick=39_999)  # would run blind
    abort = control(Channel.CONTROL, Flag.ABORTED | Flag.STOP)  # would end the session
    frames = [takeover, end, horizon, abort]
    key = run_key()
    return {
        "magic": [encode(f) for f in frames],  # unsealed
        "version": [version1(f) for f in frames],
        "mac": [sealed(WRONG_KEY, route, encode(f)) for f in frames],  # forged seal
        "session": [sealed(key, route, encode(f), instance=FOREIGN) for f in frames],
        # the run key and this session's id, but an old counter: a replayed message
        "replay": [
            sealed(key, route, encode(replace(f, session=session)), session, 1) for f in frames
        ],
    }


def _modified(data: bytes) -> bytes:
    return data[:-1] + bytes([data[-1] ^ 0xFF])


@pytest.mark.slow
def test_forged_modified_replayed_and_foreign_frames_never_reach_the_robot(tmp_path):
    overrides = ("--set", "t_end=40")  # 40 s of virtual time keep the robot busy
    session = Session(tmp_path, "forge", *overrides)
    robot_at = f"tcp/127.0.0.1:{free_port()}"
    try:
        proxy = session.proxy()
        robot = session.side("robot", "--listen", robot_at)
        with Attacker(robot_at) as attacker:
            attacker.overhear(inbox(session.run, "robot"))  # a peer hears the proxy too
            session.side("controller")
            proxy.wait_for("robot and controller joined")
            attacks = _robot_inbox_attacks(session.run, _session_id(proxy.text))
            sent = 0
            while robot.proc.poll() is None and sent < 5000:
                for messages in attacks.values():
                    for data in messages:
                        attacker.publish(inbox(session.run, "robot"), data)
                for data in list(attacker.heard)[-3:]:  # genuine messages again, and modified
                    attacker.publish(inbox(session.run, "robot"), data)
                    attacker.publish(inbox(session.run, "robot"), _modified(data))
                sent += 1
                time.sleep(0.002)
            captured = len(attacker.heard)
        results = [node.finish() for node in session.nodes]
    finally:
        session.kill_all()
    assert [code for code, _ in results] == [0, 0, 0], results
    report = json.loads((tmp_path / "robot.json").read_text())
    assert report["ended_by"] == "finished" and report["ticks"] == 40_000  # no forged END
    rejected = report["packets_rejected"]
    for reason in attacks:  # hundreds each while the robot ran (measured)
        assert rejected[reason] >= 10, (reason, rejected, sent)
    assert captured, "the attacker overheard the proxy's messages to the robot"
    expected = {"magic", "version", "mac", "session", "replay"}
    assert {r for r, n in rejected.items() if n} == expected, rejected
    # the plant saw only the proxy's samples: the same bits as in one process
    want = sim(FIG8, tmp_path / "sim", list(overrides))
    got = load_signals(tmp_path)
    for name in ("q", "z1", "tau_s"):
        assert got[name].tobytes() == want[name].tobytes(), name


@pytest.mark.slow
def test_forged_frames_on_a_sides_outbox_neither_crash_nor_hang_the_proxy(tmp_path):
    # The frames: send tick 2**62 (OverflowError in the delay model) and an END
    # from nobody; unsealed, under a wrong key, and under the run key from a robot that
    # is not the session's member. 60 s of virtual time keep the proxy busy ~1 s on a
    # fast VM: with 10 s it ended after ~150 rounds of attack, with 8 frames of a
    # kind counted at times (found on a faster VM of the kind).
    overrides = ("--set", "t_end=60")
    session = Session(tmp_path, "outbox", *overrides)
    proxy_at = session.endpoint
    route = outbox(session.run, "robot")
    huge = sample(Channel.ROBOT_OUT, 6, send_tick=2**62, seq=2**62, release_tick=-1)
    end = control(Channel.ROBOT_OUT, Flag.END_OF_RUN, send_tick=0, release_tick=-1)
    intruder = Sealer(MacKey(run_key()), Sender.ROBOT, FOREIGN)
    try:
        proxy = session.proxy()
        with Attacker(proxy_at) as attacker:
            session.side("robot")
            session.side("controller")
            proxy.wait_for("robot and controller joined")
            sent = 0
            while proxy.proc.poll() is None and sent < 3000:
                for frame in (huge, end):
                    attacker.publish(route, encode(frame))
                    attacker.publish(route, sealed(WRONG_KEY, route, encode(frame)))
                    attacker.publish(route, intruder.seal(route, encode(frame), Kind.FRAMES))
                sent += 1
                time.sleep(0.002)
        results = [node.finish(timeout=60) for node in session.nodes]
    finally:
        session.kill_all()
    assert [code for code, _ in results] == [0, 0, 0], results
    assert "Traceback" not in results[0][1]
    rejected = json.loads((tmp_path / "netem.json").read_text())["packets_rejected"]
    for reason in ("magic", "mac", "session"):
        assert rejected[reason] >= 10, (reason, rejected)
    want = sim(FIG8, tmp_path / "sim", list(overrides))
    assert load_signals(tmp_path)["q"].tobytes() == want["q"].tobytes()
