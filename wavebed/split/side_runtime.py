"""The node shell around a side block (robot or controller).

It feeds the block from the transport, steps it on a clock, logs its
signals and writes ``<out>/<role>.npz`` and ``<out>/<role>.json``. The block
is the same object the in-process runner steps (``RobotSide`` /
``ControllerSide``), and the receiver is the same ``PlayoutBuffer``.

Virtual time (DESIGN §4, conservative synchronisation): the proxy sends a
HORIZON h with every batch — no frame released at or before h will come
later — so the side computes every tick k ≤ h at once and publishes the
batch of its outputs. Real time: tick k starts at epoch + k·dt; the inbox is
drained before each tick; a frame whose release tick has already passed is
counted late.
"""

from __future__ import annotations

import contextlib
import json
import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wavebed.core.files import atomic_write
from wavebed.core.loop import DIVERGENCE_CHECK_TICKS
from wavebed.core.playout import PlayoutBuffer
from wavebed.core.ports import SideBlock
from wavebed.core.run import EndedBy
from wavebed.core.scenario import Scenario
from wavebed.core.signals import SignalLog
from wavebed.split import wire, wire_block
from wavebed.split.clock import TickClock, no_gc_pauses
from wavebed.split.session import (
    IN_CHANNEL,
    OUT_CHANNEL,
    NodeOptions,
    Start,
    Stop,
    outbox,
    provisional_session,
    say,
)
from wavebed.split.wire import Channel, Flag, Frame

MAX_BATCH = 1000  # frames per message in virtual time
CHECKPOINT_TICKS = 5000  # real time: results rewritten every 5 s of ticks
NO_HORIZON = 1 << 62
LATE_TICK_S = 0.5e-3  # a tick more than 0.5 ms behind its deadline is "late"


class PeerLost(Stop):
    """The proxy (and so the peer) went silent for longer than the peer timeout."""


@dataclass
class SideStats:
    """Counters a side reports in ``<role>.json``."""

    received: int = 0
    late: int = 0
    rejected: wire.RejectCounter = field(default_factory=wire.RejectCounter)
    first_late_tick: int | None = None  # the first tick that missed a late sample
    peer_end: int | None = None
    peer_diverged: bool = False


class SideNode:
    """Runs one side block against the proxy; ``run()`` returns how it ended."""

    recorder: Any = None  # a wavebed.recording.SideRecorder when Rerun is on (set by run_node)
    session: str | None = None  # the session id from START, in every report (split/merge.py)
    scheduling: dict[str, Any] | None = None  # real time: what took effect (set by run_node)

    def __init__(
        self, role: str, block: SideBlock, scenario: Scenario, options: NodeOptions, status=None
    ):
        self.role, self.block, self.scenario, self.options = role, block, scenario, options
        self.status = status or (lambda: "")
        self.run_id = options.run_id
        self.in_channel, self.out_channel = IN_CHANNEL[role], OUT_CHANNEL[role]
        ports = block.ports
        self.buffer = PlayoutBuffer(ports.received, ports.wave)
        self.in_width = ports.received
        steps = scenario.steps
        self.log = SignalLog(steps, ports.widths())
        self.used = np.full(steps, -1, dtype=np.int64)
        self.lateness = np.full(steps, np.nan)
        self.stats = SideStats()
        self.stop_at = steps
        self.horizon = -1
        self.ended_by: str = EndedBy.FINISHED
        self.wall_time_s = 0.0
        self.last_rx = time.monotonic()

    # -- receiving ---------------------------------------------------------
    def absorb(self, data: bytes, tick: int) -> None:
        """Take one message apart: samples to the buffer, horizons and ENDs noted."""
        parts = wire_block.split_message(data, self.run_id)
        if parts is None:  # not a clean block: the general decoder counts what is bad
            for frame in wire.decode_batch(data, self.run_id, None, self.stats.rejected):
                self._take_frame(frame, tick)
            return
        controls, block = parts
        for frame in controls:
            self._take_frame(frame, tick)
        if block.size:
            self._take_block(block, tick)

    def _take_frame(self, frame: Frame, tick: int) -> None:
        if frame.flags & Flag.END_OF_RUN:
            self.stats.peer_end = frame.send_tick
            self.stats.peer_diverged = bool(frame.flags & Flag.DIVERGED)
            self.stop_at = min(self.stop_at, frame.send_tick + 1)
            self.horizon = NO_HORIZON
            if frame.flags & Flag.STOP and self.ended_by == "finished":
                self.ended_by = "interrupted"  # the peer was stopped, so this run was too
        elif frame.flags & Flag.HORIZON:
            self.horizon = max(self.horizon, frame.release_tick)
        elif frame.channel == self.in_channel:
            self._take_sample(frame, tick)
        elif frame.channel != Channel.CONTROL:
            self.stats.rejected.add(wire.Reason.CHANNEL)

    def _take_block(self, block: np.ndarray, tick: int) -> None:
        """Samples of a clean block (all valid, one width): the same as frame by frame."""
        self.last_rx = time.monotonic()
        if np.any(block["channel"] != self.in_channel):
            self.stats.rejected.add(
                wire.Reason.CHANNEL, int(np.sum(block["channel"] != self.in_channel))
            )
            block = block[block["channel"] == self.in_channel]
        if block.size and block.dtype["payload"].shape != (self.in_width,):
            self.stats.rejected.add(wire.Reason.LENGTH, block.size)
            return
        releases = block["release_tick"]
        self.stats.received += block.size
        late = releases < tick
        if late.any():
            self._note_late(int(late.sum()), int(releases[late].min()))
        push = self.buffer.push
        for release, send, payload in zip(
            releases.tolist(), block["send_tick"].tolist(), block["payload"], strict=True
        ):
            push(release, send, payload)

    def _take_sample(self, frame: Frame, tick: int) -> None:
        if frame.payload.size != self.in_width:
            self.stats.rejected.add(wire.Reason.LENGTH)
            return
        self.stats.received += 1
        self.last_rx = time.monotonic()
        if frame.release_tick < tick:
            self._note_late(1, frame.release_tick)
        self.buffer.push(frame.release_tick, frame.send_tick, frame.payload)

    def _note_late(self, count: int, release_tick: int) -> None:
        """Late samples: their release tick had passed; from it on, results may differ."""
        self.stats.late += count
        first = self.stats.first_late_tick
        self.stats.first_late_tick = release_tick if first is None else min(first, release_tick)

    # -- one tick ----------------------------------------------------------
    def tick(self, k: int) -> np.ndarray:
        """Step the block at tick k and log it; returns the outgoing sample."""
        sample = self.buffer.take(k)
        out = self.block.step(k, sample)
        self.log.write(k, *out.signals)
        self.used[k] = sample.send_tick
        if k % DIVERGENCE_CHECK_TICKS == 0 and self.block.diverged(
            self.scenario.evaluation.divergence_limit
        ):
            self.ended_by = EndedBy.DIVERGED
            self.stop_at = k + 1
        return out.sent

    def publish(self, transport, first_tick: int, outs: list[np.ndarray]) -> None:
        """Send the samples of ticks first_tick, first_tick + 1, ... as blocks."""
        room = transport.max_message - 2 * wire.HEADER_SIZE  # the proxy prepends a horizon
        key = outbox(self.options.run, self.role)
        for message in wire_block.encode_block(
            self.out_channel, self.run_id, first_tick, np.stack(outs), room
        ):
            transport.publish(key, message)

    def end_frame(self) -> Frame:
        flags = Flag.END_OF_RUN | {"diverged": Flag.DIVERGED, "finished": Flag.NONE}.get(
            self.ended_by,
            Flag.STOP,  # stopped early: interrupted, peer lost, error
        )
        return Frame(
            channel=self.out_channel,
            flags=flags,
            run=self.run_id,
            seq=self.stop_at,
            send_tick=self.log.rows - 1,
        )

    # -- the two loops -----------------------------------------------------
    def run_virtual(self, transport, subscription, start: Start) -> None:
        """Compute every tick up to the horizon, publish the batch, wait for more."""
        self.horizon = start.horizon
        k = 0
        while k < self.stop_at:
            while self.horizon < k and k < self.stop_at:
                data = subscription.recv(timeout=self.options.peer_timeout)
                if data is None:
                    raise PeerLost(f"no message from the proxy for {self.options.peer_timeout:g} s")
                self.absorb(data, k)
            first, outs = k, list[np.ndarray]()
            while k <= min(self.horizon, self.stop_at - 1) and len(outs) < MAX_BATCH:
                outs.append(self.tick(k))
                k += 1
            if outs:
                self.publish(transport, first, outs)
                if self.recorder is not None:
                    self.recorder.poll(self)

    def run_realtime(self, transport, subscription, start: Start) -> None:
        """Tick k at epoch + k·dt: drain the inbox, step, publish at once."""
        clock = TickClock(start.epoch, self.scenario.dt, self.options.realtime.spin)
        self.last_rx = time.monotonic() + max(0.0, start.epoch - time.time())
        k = 0
        while k < self.stop_at:
            self.lateness[k] = clock.wait(k)
            while (data := subscription.try_recv()) is not None:
                self.absorb(data, k)
            if k >= self.stop_at:
                break
            self.publish(transport, k, [self.tick(k)])
            if self.recorder is not None:
                self.recorder.poll(self)  # at most one small Rerun send per tick
            if k % 1000 == 0 and k:
                self.every_second(k)
            k += 1

    def every_second(self, k: int) -> None:
        """Real time, once a second of ticks: peer check, status, checkpoint."""
        silent = time.monotonic() - self.last_rx
        if silent > self.options.peer_timeout:
            raise PeerLost(f"no sample from the proxy for {silent:.1f} s")
        if self.options.status:
            say(self.status_line(k))
        if k % CHECKPOINT_TICKS == 0:
            self.save(final=False)  # a killed process leaves this last complete result

    def run(self, transport, subscription, start: Start) -> None:
        """Run in the configured mode; Ctrl-C/SIGTERM end it with results kept."""
        began = time.perf_counter()
        self.session = provisional_session(self.run_id, start.epoch)
        try:
            if self.options.mode == "realtime":
                with no_gc_pauses():
                    self.run_realtime(transport, subscription, start)
            else:
                self.run_virtual(transport, subscription, start)
        except PeerLost as why:
            self.ended_by = "peer lost"
            say(f"{self.role}: {why}")
        except (KeyboardInterrupt, Stop):
            self.ended_by = "interrupted"
        except Exception:  # keep what was computed, say how it ended, then fail
            self.ended_by = "error"
            say(f"{self.role}: error:\n{traceback.format_exc()}")
        finally:
            self.wall_time_s = time.perf_counter() - began
            self.stop_at = min(self.stop_at, self.log.rows)
            # the transport may already be gone; the results still count
            with contextlib.suppress(Exception):
                transport.publish(
                    outbox(self.options.run, self.role), wire.encode(self.end_frame())
                )

    # -- reporting ---------------------------------------------------------
    def status_line(self, k: int) -> str:
        t = k * self.scenario.dt
        age = self.buffer.effective_delay(k, self.scenario.dt)
        delay = "n/a" if math.isnan(age) else f"{age * 1e3:.0f} ms"
        extra = self.status()
        return (
            f"{self.role} t={t:6.2f} s {extra} delay in use {delay} "
            f"rx {self.stats.received} late {self.stats.late}"
        )

    def save(self, final: bool = True) -> dict[str, Any]:
        """Write ``<role>.npz`` (signals) and ``<role>.json`` (stats) atomically.

        ``final``: the node's last word; a checkpoint (False) is merged only
        when its process is known to be gone (split/merge.py).
        """
        import io

        out = self.options.out
        out.mkdir(parents=True, exist_ok=True)
        rows = min(self.log.rows, self.stop_at)
        arrays = {name: values[:rows] for name, values in self.log.arrays().items()}
        arrays["used_send_tick"] = self.used[:rows]
        buffer = io.BytesIO()
        np.savez(buffer, allow_pickle=False, **arrays)
        atomic_write(out / f"{self.role}.npz", buffer.getvalue())
        report = self.report(rows, final)
        atomic_write(out / f"{self.role}.json", json.dumps(report, indent=2).encode())
        return report

    def report(self, rows: int, final: bool = True) -> dict[str, Any]:
        report: dict[str, Any] = {
            "role": self.role,
            "run": self.options.run,
            "session": self.session,
            "final": final,
            "scenario": self.scenario.to_dict(),
            "mode": self.options.mode,
            "ended_by": self.ended_by,
            "ticks": rows,
            "wall_time_s": self.wall_time_s,
            "packets_received": self.stats.received,
            "packets_late": self.stats.late,
            "first_late_tick": self.stats.first_late_tick,
            "packets_rejected": dict(self.stats.rejected),
            "stale_dropped": self.buffer.stale_dropped,
            "peer_end_tick": self.stats.peer_end,
        }
        if self.options.mode == "realtime":
            report["timing"] = timing_report(self.lateness[:rows], self.scenario.dt)
            report["scheduling"] = self.scheduling
        return report


def timing_report(lateness: np.ndarray, dt: float) -> dict[str, Any]:
    """Tick lateness statistics (µs) and counts of late ticks and deadline misses."""
    late = lateness[np.isfinite(lateness)]
    if late.size == 0:
        return {"ticks": 0}
    us = late * 1e6
    return {
        "ticks": int(late.size),
        "lateness_p50_us": float(np.percentile(us, 50)),
        "lateness_p99_us": float(np.percentile(us, 99)),
        "lateness_max_us": float(np.max(us)),
        "within_0.5ms_fraction": float(np.mean(late <= LATE_TICK_S)),
        "deadline_misses": int(np.sum(late > dt)),
    }
