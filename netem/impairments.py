"""Packet impairments of one link direction, reproducible to the bit.

Every random draw is a pure function of (scenario seed, channel, sequence
number, purpose) — a counter-based generator (SplitMix64 of the packed key)
— so the same scenario and seed lose, duplicate and jitter the same packets
in every mode, on every machine, whatever the arrival order (docs/ARCHITECTURE.md "Time and delay").
The Gilbert-Elliott chain is the one stateful part: it is stepped once per
sequence number, in order, from draws keyed the same way.

Port: ``fate(seq, send_tick)`` → the extra delay (ticks, ≥ 0) of each copy
that is delivered: ``[]`` lost, ``[j]`` delivered, ``[j1, j2]`` duplicated.
"""

from __future__ import annotations

import math

import numpy as np

from wavebed.core.scenario import ImpairmentConfig

MASK = (1 << 64) - 1
CHANNEL_CODE = {"T1": 1, "T2": 2}
LOSS, BURST, DUPLICATE, JITTER, JITTER_COPY = range(5)
MAX_COPIES = 2  # ``fate`` delivers a packet at most twice (a duplicate)


def _splitmix(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & MASK
    return x ^ (x >> 31)


def uniform(seed: int, channel: int, seq: int, purpose: int) -> float:
    """A uniform draw in [0, 1) keyed by (seed, channel, seq, purpose)."""
    x = _splitmix(seed & MASK)
    x = _splitmix(x ^ (channel << 56) ^ (purpose << 48) ^ (seq & ((1 << 48) - 1)))
    return (x >> 11) * (1.0 / (1 << 53))


def _splitmix_array(x: np.ndarray) -> np.ndarray:
    """:func:`_splitmix` of every element (uint64 arithmetic wraps as ``& MASK`` does)."""
    x = x + np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def uniforms(seed: int, channel: int, first: int, count: int, purpose: int) -> np.ndarray:
    """:func:`uniform` for seq = first … first + count − 1, the same bits (numpy uint64)."""
    key = _splitmix(seed & MASK) ^ (channel << 56) ^ (purpose << 48)
    seqs = np.arange(first, first + count, dtype=np.uint64) & np.uint64((1 << 48) - 1)
    x = _splitmix_array(np.uint64(key) ^ seqs)
    return (x >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


class Impairments:
    """Loss (Bernoulli and Gilbert-Elliott), duplication, jitter, blackouts."""

    def __init__(self, config: ImpairmentConfig, seed: int, channel: str, dt: float):
        self.config, self.seed, self.dt = config, seed, dt
        self.channel = CHANNEL_CODE[channel]
        self.jitter_ticks = config.jitter / dt
        self.windows = [
            (math.ceil(w.start / dt - 1e-9), math.ceil(w.end / dt - 1e-9)) for w in config.blackout
        ]
        self._bad = False
        self._stepped = -1
        ge = config.gilbert_elliott
        self.active = bool(
            config.loss or ge.p_enter_bad or config.duplicate or config.jitter or self.windows
        )

    def _draw(self, seq: int, purpose: int) -> float:
        return uniform(self.seed, self.channel, seq, purpose)

    def fate(self, seq: int, send_tick: int) -> list[int]:
        """Extra delay, in ticks, of each delivered copy of packet ``seq``."""
        if not self.active:
            return [0]
        lost_in_burst = self._burst_loss(seq)
        if any(a <= send_tick < b for a, b in self.windows):
            return []
        if lost_in_burst or self._draw(seq, LOSS) < self.config.loss:
            return []
        copies = [self._jitter(seq, JITTER)]
        if self._draw(seq, DUPLICATE) < self.config.duplicate:
            copies.append(self._jitter(seq, JITTER_COPY))
        return copies

    def fates(self, first: int, count: int) -> list[list[int]]:
        """``[fate(s, s) for s in range(first, first + count)]``, the draws made with numpy
        at once (the Gilbert-Elliott chain stepped in order, as ``fate`` steps it)."""
        if not self.active:
            return [[0] for _ in range(count)]
        cfg = self.config

        def draw(purpose: int) -> np.ndarray:
            return uniforms(self.seed, self.channel, first, count, purpose)

        u_loss, ticks = draw(LOSS), np.arange(first, first + count)
        lost = (u_loss < cfg.loss) | self._burst_losses(first, count, u_loss)
        for a, b in self.windows:
            lost |= (a <= ticks) & (ticks < b)
        first_copy = self._jitters(draw, JITTER, count)
        copies = [[] if gone else [j] for gone, j in zip(lost.tolist(), first_copy, strict=True)]
        if cfg.duplicate:
            second = self._jitters(draw, JITTER_COPY, count)
            for i in np.flatnonzero((draw(DUPLICATE) < cfg.duplicate) & ~lost).tolist():
                copies[i].append(second[i])
        return copies

    def _jitters(self, draw, purpose: int, count: int) -> list[int]:
        """:meth:`_jitter` of each packet of a window, ticks."""
        if not self.jitter_ticks:
            return [0] * count
        return (draw(purpose) * self.jitter_ticks).astype(np.int64).tolist()

    def _burst_losses(self, first: int, count: int, u_loss: np.ndarray) -> np.ndarray:
        """:meth:`_burst_loss` of seq = first … first + count − 1 (the chain at first − 1)."""
        ge = self.config.gilbert_elliott
        if not ge.p_enter_bad:
            return np.zeros(count, dtype=bool)
        if self._stepped != first - 1:
            raise ValueError(f"the Gilbert-Elliott chain is at {self._stepped}, not {first - 1}")
        bad, states = self._bad, []
        leave, enter = ge.p_leave_bad, ge.p_enter_bad
        for u in uniforms(self.seed, self.channel, first, count, BURST).tolist():
            bad = u >= leave if bad else u < enter
            states.append(bad)
        self._bad, self._stepped = bad, first + count - 1
        loss = np.where(states, ge.loss_bad, ge.loss_good)
        return u_loss < loss

    def _jitter(self, seq: int, purpose: int) -> int:
        return int(self._draw(seq, purpose) * self.jitter_ticks) if self.jitter_ticks else 0

    def _burst_loss(self, seq: int) -> bool:
        """Step the Gilbert-Elliott chain to ``seq``; is this packet lost?"""
        ge = self.config.gilbert_elliott
        if not ge.p_enter_bad:
            return False
        while self._stepped < seq:
            self._stepped += 1
            u = self._draw(self._stepped, BURST)
            self._bad = u >= ge.p_leave_bad if self._bad else u < ge.p_enter_bad
        loss = ge.loss_bad if self._bad else ge.loss_good
        return self._draw(seq, LOSS) < loss if loss else False
