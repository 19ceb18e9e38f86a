"""The link logs what it decided, packet by packet, and the log reads back whole."""

from __future__ import annotations

import numpy as np

from netem.delay import PAPER_PRESETS, ConstantDelay
from netem.impairments import Impairments
from netem.link import Link, link_report
from netem.packet_chunks import PacketStream, as_arrays, packet_journal, read_logs
from netem.packet_log import (
    COUNTERS,
    LinkStats,
    PacketLog,
    TickLog,
    running_counts,
    stats_report,
)
from netem.release import ReleaseSchedule
from wavebed.core.scenario import ImpairmentConfig

DT = 0.001
PAPER37_T1 = PAPER_PRESETS[("paper37", "T1")]  # (37): 0.15 + 0.10 sin(2πt/3) s
LOSSY = ImpairmentConfig(loss=0.2, duplicate=0.05, jitter=0.004)


def _lossy_link(seed: int = 0) -> Link:
    return Link(ReleaseSchedule(PAPER37_T1, DT), Impairments(LOSSY, seed, "T1", DT))


def test_the_log_holds_every_release_the_link_returned_and_the_undelayed_tick():
    link, steps = _lossy_link(), 5000
    returned = [link.releases(s) for s in range(steps)]
    # the undelayed tick is the delay's alone: the release rule without impairments
    schedule = ReleaseSchedule(PAPER37_T1, DT)
    undelayed = [schedule.release_tick(s) for s in range(steps)]
    log = link.log
    assert len(log) == steps and log.sent == list(range(steps))
    assert log.undelayed == undelayed
    sends, releases = log.delivered()
    assert releases.tolist() == [r for copies in returned for r in copies]
    assert sends.tolist() == [s for s, copies in enumerate(returned) for _ in copies]
    # losses and duplicates are both there (20 % and 5 % of 5000)
    copies = log.arrays()["copies"]
    assert 800 < np.sum(copies == 0) < 1200 and 150 < np.sum(copies == 2) < 350


def test_delivered_from_a_packet_on_is_the_tail_of_the_whole():
    link = _lossy_link(3)
    for s in range(2000):
        link.releases(s)
    sends, releases = link.log.delivered()
    tail_sends, tail_releases = link.log.delivered(1234)
    start = int(np.searchsorted(sends, 1234))
    assert np.array_equal(tail_sends, sends[start:])
    assert np.array_equal(tail_releases, releases[start:])
    assert [a.size for a in link.log.delivered(2000)] == [0, 0]


def test_packet_chunks_taken_as_the_log_grows_read_back_every_decision(tmp_path):
    # what the proxy does (wavebed/split/proxy/direction.py): take the packets in chunks as they
    # come, forget them; the chunks read back whole, and forward by send tick
    links = {"T1": _lossy_link(1), "T2": _lossy_link(2)}
    whole = {ch: PacketLog() for ch in links}
    for ch, link in links.items():
        journal = packet_journal(tmp_path, ch)
        for s in range(3000):
            releases = link.releases(s)
            whole[ch].record(s, link.log.undelayed[-1], releases)
            if len(link.log) == 700:
                journal.write(link.log.forgotten, as_arrays(link.log.take(700)))
        journal.write(link.log.forgotten, as_arrays(link.log.take(len(link.log))))
        assert link.log.total == 3000 and len(link.log) == 0
    back = read_logs(tmp_path)
    for ch, log in whole.items():
        for name, values in log.arrays().items():
            assert np.array_equal(back[ch].arrays()[name], values), (ch, name)
        stream = PacketStream(packet_journal(tmp_path, ch))
        for first in range(0, 3000, 512):  # stretches that do not line up with the chunks
            rows = min(512, 3000 - first)
            got, want = stream.tick_log(rows, first), TickLog.of(log, rows, first)
            assert np.array_equal(got.release, want.release), (ch, first)
            assert np.array_equal(got.undelayed, want.undelayed), (ch, first)


def test_a_log_forgetting_its_head_counts_packets_from_the_start():
    link = _lossy_link(3)
    for s in range(100):
        link.releases(s)
    sends, releases = link.log.delivered(60)
    link.log.take(50)
    assert link.log.forgotten == 50 and link.log.total == 100
    again = link.log.delivered(60)  # packet numbers are the whole log's
    assert np.array_equal(again[0], sends) and np.array_equal(again[1], releases)


def test_tick_log_indexes_by_send_tick_and_marks_losses_and_unseen_ticks():
    log = PacketLog()
    log.record(0, 5, [5])
    log.record(2, 7, [9, 8])  # duplicated, the copy jittered less
    log.record(1, 6, [])  # lost, decided out of order
    log.record(2, 7, [])  # the same send tick again: the first entry wins
    tick = TickLog.of(log, rows=4)
    assert tick.release.tolist() == [[5, -1], [-1, -1], [9, 8], [-1, -1]]
    assert tick.undelayed.tolist() == [5, 6, 7, -1]  # tick 3: the link never saw it
    assert tick.first_release().tolist() == [5, -1, 8, -1]
    assert [a.tolist() for a in tick.delivered()] == [[0, 2, 2], [5, 9, 8]]
    sig = tick.signals("T2")
    assert sorted(sig) == ["T2_release_tick", "T2_undelayed_release"]
    back = TickLog.from_signals(sig, "T2")
    assert back.release is tick.release and back.undelayed is tick.undelayed


def test_the_counters_recounted_from_a_tick_log_equal_the_links():
    # in-process Rerun recounts the counters from signals.npz: same rule, same numbers
    link = _lossy_link(4)
    for s in range(10_000):
        link.releases(s)
    recount = LinkStats()
    tick = TickLog.of(link.log, 10_000)
    for s, row in enumerate(tick.release.tolist()):
        recount.count(s, [r for r in row if r >= 0])
    assert stats_report(recount) == link_report(link)
    assert recount.reordered > 0 and recount.dropped > 0 and recount.duplicated > 0


def test_the_vector_recount_equals_the_links_rule_after_every_send_tick():
    link = _lossy_link(5)
    tick_by_tick = LinkStats()
    after = []
    for s in range(3_000):
        tick_by_tick.count(s, link.releases(s))
        after.append(stats_report(tick_by_tick))
    tick = TickLog.of(link.log, 3_000)
    running = running_counts(tick.release, tick.undelayed >= 0)
    for name in COUNTERS:
        assert running[name].tolist() == [a[name] for a in after], name
    assert running["reordered"][-1] > 0 and running["duplicated"][-1] > 0


def test_a_delay_only_link_logs_one_copy_per_packet_at_its_undelayed_tick():
    link = Link.delay_only(ConstantDelay(0.02), DT)
    for s in range(100):
        link.releases(s)
    tick = TickLog.of(link.log, 100)
    assert np.array_equal(tick.release[:, 0], np.arange(100) + 20)
    assert np.all(tick.release[:, 1] == -1)
    assert np.array_equal(tick.undelayed, tick.release[:, 0])


def test_no_packet_chunks_read_as_empty_logs_and_every_tick_unseen(tmp_path):
    # a proxy killed before it saved: the merge gets no decision, not made-up ones
    logs = read_logs(tmp_path / "netem.chunks")
    assert sorted(logs) == ["T1", "T2"] and all(len(log) == 0 for log in logs.values())
    tick = TickLog.of(logs["T1"], 5)
    assert tick.undelayed.tolist() == [-1] * 5 and np.all(tick.release == -1)


def test_a_streamed_run_reads_the_log_chunk_by_chunk_and_it_stays_short():
    # what wavebed sim does per chunk (wavebed/inprocess.py): the chunk's send ticks,
    # then forget them; the pieces are the whole run's TickLog, the log never grows
    whole_link, link = _lossy_link(4), _lossy_link(4)
    for s in range(3000):
        whole_link.releases(s)
    whole = TickLog.of(whole_link.log, 3000)
    pieces, longest = [], 0
    for first in range(0, 3000, 700):
        rows = min(700, 3000 - first)
        for s in range(first, first + rows):
            link.releases(s)
        pieces.append(TickLog.of(link.log, rows, first))
        longest = max(longest, len(link.log))
        link.log.forget_before(first + rows)
    assert len(link.log) == 0 and longest == 700
    assert np.array_equal(np.concatenate([p.release for p in pieces]), whole.release)
    assert np.array_equal(np.concatenate([p.undelayed for p in pieces]), whole.undelayed)
