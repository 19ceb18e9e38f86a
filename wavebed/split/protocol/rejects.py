"""Why a received message or frame was refused, and the counters of it (docs/ARCHITECTURE.md
"Sessions and the wire").

Every check of the split runtime ends in one :class:`Reason`; receivers count
each refusal in a :class:`RejectCounter`, which the node reports write as
``packets_rejected`` (every reason present, zero or not). The reasons, by the
layer that raises them:

- decoding a frame (:mod:`wavebed.split.protocol.wire`): ``short``, ``magic``,
  ``version``, ``channel``, ``length``, ``non_finite``; ``session`` for a frame
  of another session (the u64 in its header).
- opening a sealed message (:mod:`wavebed.split.protocol.seal`): ``mac`` (forged or
  modified: the tag does not verify under the run key), ``replay`` (a counter
  already seen from that sender), ``session`` (authentic, but not from this
  session's proxy, or from a side that is not a member), ``handshake`` (an
  authentic handshake message that does not parse).
- receiver sanity, independent of the MAC (:mod:`wavebed.split.side.inbox`,
  :mod:`wavebed.split.proxy.inbox`): ``tick`` (send tick in the receiver's
  future or outside the run), ``release`` (release tick not after the send
  tick, or a side's frame already stamped), ``horizon`` (a HORIZON going
  backwards or past the last tick), ``flags`` (a control frame its sender may
  not send).
"""

from __future__ import annotations

import enum
from collections.abc import Iterator, Mapping


class Reason(enum.StrEnum):
    """Why a frame or message was rejected (the keys of :class:`RejectCounter`)."""

    SHORT = "short"
    MAGIC = "magic"
    VERSION = "version"
    CHANNEL = "channel"
    LENGTH = "length"
    NON_FINITE = "non_finite"
    MAC = "mac"
    REPLAY = "replay"
    SESSION = "session"
    HANDSHAKE = "handshake"
    TICK = "tick"
    RELEASE = "release"
    HORIZON = "horizon"
    FLAGS = "flags"


class FrameRejected(ValueError):
    """A received frame or message failed validation; ``reason`` says which check."""

    def __init__(self, reason: Reason, detail: str = ""):
        super().__init__(f"{reason.value}: {detail}" if detail else reason.value)
        self.reason = reason


class RejectCounter(Mapping[str, int]):
    """Rejected frames per :class:`Reason` (every reason present, zero or not).

    Read it like a dict (``counter["mac"]``, ``dict(counter)`` for the reports).
    """

    def __init__(self) -> None:
        self._counts = {reason.value: 0 for reason in Reason}

    def add(self, reason: Reason | str, n: int = 1) -> None:
        """Count ``n`` rejections for ``reason``."""
        self._counts[Reason(reason).value] += n

    @property
    def total(self) -> int:
        """All rejections, whatever the reason."""
        return sum(self._counts.values())

    def __getitem__(self, reason: str) -> int:
        return self._counts[Reason(reason).value]

    def __iter__(self) -> Iterator[str]:
        return iter(self._counts)

    def __len__(self) -> int:
        return len(self._counts)

    def __repr__(self) -> str:
        nonzero = {k: v for k, v in self._counts.items() if v}
        return f"RejectCounter({nonzero})"
