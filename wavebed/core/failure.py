"""A block that failed mid-run: which one, at which tick, with its own error.

The in-process loop (:mod:`wavebed.core.loop`) catches an exception of a
block's ``step`` (or of what the loop does with its Output: a ``sent``
vector of another width than its ports declare is :class:`WidthError`) and
ends the run there, its ticks so far kept: ``ended_by = error``. The run's
owner names the block (:meth:`BlockFailure.name`) and writes the result;
the traceback is kept for ``--log-level debug``.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass, field
from typing import Any

SIDES = ("robot", "controller")


class WidthError(ValueError):
    """A block's Output does not have the widths its ports declare."""


@dataclass
class BlockFailure:
    """The exception ``error`` of the ``side``'s block (robot, controller) at ``tick``;
    ``block``: how the owner names it (a scenario key and its class), t = tick·dt s."""

    side: str
    tick: int
    error: BaseException
    dt: float = 0.0
    block: str = field(default="")

    @property
    def message(self) -> str:
        """The block's own error: ``Type: text``."""
        text = str(self.error)
        return f"{type(self.error).__name__}: {text}" if text else type(self.error).__name__

    def modules(self) -> list[str]:
        """The modules of the traceback's frames, innermost last."""
        frames = traceback.walk_tb(self.error.__traceback__)
        return [str(frame.f_globals.get("__name__", "")) for frame, _ in frames]

    def traceback_text(self) -> str:
        """The whole traceback, as Python prints it."""
        return "".join(traceback.format_exception(self.error)).rstrip()

    def line(self) -> str:
        """One line: the block, the tick and time, its error."""
        who = self.block or f"the {self.side} side"
        return f"{who} failed at tick {self.tick} (t = {self.tick * self.dt:.3f} s): {self.message}"

    def report(self) -> dict[str, Any]:
        """``error`` in summary.json."""
        return {
            "block": self.block or f"the {self.side} side",
            "tick": self.tick,
            "t": self.tick * self.dt,
            "message": self.message,
        }


def check_sent(sent: Any, width: int) -> None:
    """WidthError unless ``sent`` is a vector of ``width`` floats (the ports' ``sent``)."""
    shape = getattr(sent, "shape", None)
    if shape != (width,):
        got = f"shape {shape}" if shape is not None else type(sent).__name__
        raise WidthError(f"its sent vector has {got}, its ports declare ({width},)")
