"""The background publisher over real Zenoh peers: order, flush, errors, its thread."""

import os
import threading

import pytest

from tests.transport.test_transport import RUN, TOPIC, WAIT_S, frames, receive, zenoh_pair  # noqa: F401
from wavebed.split.wire import Channel, decode, encode
from wavebed.transport.background import BackgroundPublisher
from wavebed.transport.base import TransportClosed


def test_messages_handed_over_arrive_intact_and_in_order(zenoh_pair):  # noqa: F811
    listener, connector = zenoh_pair
    subscription = listener.subscribe(TOPIC)
    assert connector.wait_matched(TOPIC, WAIT_S)
    sender = BackgroundPublisher(connector)
    sent = frames(500)
    for frame in sent:
        sender.publish(TOPIC, encode(frame))
    assert sender.flush(WAIT_S)
    got = [decode(d, RUN, Channel.ROBOT_OUT) for d in receive(subscription, len(sent))]
    assert [f.seq for f in got] == list(range(500))
    assert [f.payload.tobytes() for f in got] == [f.payload.tobytes() for f in sent]
    sender.stop()


def test_the_publishing_happens_in_the_sender_thread_not_the_callers(zenoh_pair):  # noqa: F811
    _, connector = zenoh_pair
    threads: list[str] = []
    inner = connector.publish

    def recording_publish(key, data):
        threads.append(threading.current_thread().name)
        inner(key, data)

    connector.publish = recording_publish  # the real put, and who made it
    sender = BackgroundPublisher(connector, name="the-sender")
    sender.publish(TOPIC, b"x" * 40)
    assert sender.flush(WAIT_S)
    sender.stop()
    assert threads == ["the-sender"]


def test_a_failed_put_is_raised_in_the_callers_thread_and_the_rest_is_dropped(zenoh_pair):  # noqa: F811
    _, connector = zenoh_pair
    sender = BackgroundPublisher(connector)
    connector.close()  # the real transport refuses every put from now on
    sender.publish(TOPIC, b"first")
    with pytest.raises(TransportClosed):
        sender.flush(WAIT_S)
    sender.publish(TOPIC, b"second")  # the error was raised once
    sender.stop(raise_error=False)  # a loop already ending with its own exception


def test_stop_flushes_and_ends_the_thread_and_other_attributes_pass_through(zenoh_pair):  # noqa: F811
    """(Which scheduling the thread gets in a live run: the nodes' reports, tests/split
    test_realtime_scheduling and tests/docker test_compose.)"""
    listener, connector = zenoh_pair
    subscription = listener.subscribe(TOPIC)
    assert connector.wait_matched(TOPIC, WAIT_S)
    sender = BackgroundPublisher(connector, name="stopping-sender")
    for frame in frames(50):
        sender.publish(TOPIC, encode(frame))
    sender.stop()
    assert "stopping-sender" not in {t.name for t in threading.enumerate()}
    assert len(receive(subscription, 50)) == 50
    assert sender.max_message == connector.max_message
    assert sender.peer_id == connector.peer_id
    assert sender.thread_policy == os.sched_getscheduler(0)  # inherited from its maker
