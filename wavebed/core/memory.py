"""The memory a run needs, estimated before anything is allocated.

Every command that writes a result folder streams its signals to disk
(docs/ARCHITECTURE.md "Streamed signals"): ``wavebed sim``, and the split modes (the sides' chunks,
the proxy's packet chunks, the merge chunk by chunk). Such a run keeps
:data:`STREAMED_TICKS` rows at most, whatever t_end (:func:`resident_ticks`),
and its signals are checked against the free disk space instead
(:func:`check_run_disk`). A run held whole in memory (the API without a
folder, sweeps) keeps one row per tick: the signal columns of both sides
(:class:`wavebed.core.signals.SignalLog`, shape (steps, width), float64;
width 0 is one value) and the per-tick bookkeeping (the send tick of the
sample in use on each side, the effective delays: :data:`BOOKKEEPING_VALUES`
of 8 bytes). The results are copied once more when written (the derived
signals of the analysis), hence :data:`COPIES`.

The limit is half of this machine's physical RAM (``os.sysconf``:
SC_PHYS_PAGES × SC_PAGE_SIZE), or :data:`FALLBACK_LIMIT_BYTES` where the
system does not say; a run above it is refused with both numbers
(:func:`check_run_memory`), instead of failing in ``numpy`` mid-start.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping
from pathlib import Path

from wavebed.core.schema import ScenarioError
from wavebed.core.signals import CHUNK_ROWS

BYTES_PER_VALUE = 8  # float64 signals, int64 send ticks
BOOKKEEPING_VALUES = 4  # per tick: send tick in use (x2 sides), lateness, effective delay
COPIES = 2  # the columns, and the copy made while the results are written
DERIVED_VALUES = 18  # per tick on disk: t, T1, T2, energies and S, the links' decisions
RAM_FRACTION = 0.5
FALLBACK_LIMIT_BYTES = 4 << 30  # 4 GiB where os.sysconf cannot tell the RAM
# a streamed run: the chunk being filled, the chunk analysed, the figure's rows
STREAMED_TICKS = 2 * CHUNK_ROWS + 20_000


def resident_ticks(steps: int, streamed: bool) -> int:
    """Rows a run of ``steps`` ticks holds in memory (streamed: a bounded few)."""
    return min(steps, STREAMED_TICKS) if streamed else steps


def bytes_per_tick(*widths: Mapping[str, int]) -> int:
    """Bytes one tick needs, from each side's signal widths (name → width, 0: a scalar)."""
    values = sum(max(1, w) for side in widths for w in side.values()) + BOOKKEEPING_VALUES
    return COPIES * BYTES_PER_VALUE * values


def physical_ram_bytes() -> int | None:
    """This machine's physical RAM in bytes, or None where os.sysconf does not say."""
    try:
        pages, page = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None
    return pages * page if pages > 0 and page > 0 else None


def memory_limit_bytes() -> tuple[int, str]:
    """(the limit in bytes, where it comes from, for messages)."""
    ram = physical_ram_bytes()
    if ram is None:
        return FALLBACK_LIMIT_BYTES, "a fixed cap: this system does not report its RAM"
    return int(ram * RAM_FRACTION), f"half of this machine's {human_bytes(ram)} RAM"


def check_run_memory(steps: int, dt: float, *widths: Mapping[str, int]) -> int:
    """The estimated bytes of a run of ``steps`` ticks; ScenarioError (on t_end) above the limit."""
    per_tick = bytes_per_tick(*widths)
    need = steps * per_tick
    limit, source = memory_limit_bytes()
    if need > limit:
        raise ScenarioError(
            f"t_end: a run of {steps:,} ticks (dt = {dt:g} s) needs about {human_bytes(need)} "
            f"of memory ({per_tick} B per tick), above the limit of {human_bytes(limit)} "
            f"({source}); shorten t_end or lengthen dt"
        )
    return need


def disk_bytes_per_tick(*widths: Mapping[str, int]) -> int:
    """Bytes a streamed run writes per tick, at the end: its journal of completed chunks
    and ``signals.npz`` (the signals, bookkeeping, derived and per-channel values)."""
    values = sum(max(1, w) for side in widths for w in side.values())
    return 2 * BYTES_PER_VALUE * (values + BOOKKEEPING_VALUES + DERIVED_VALUES)


def check_run_disk(steps: int, dt: float, folder: Path, *widths: Mapping[str, int]) -> int:
    """A streamed run's bytes on disk; ScenarioError (on t_end) above the free space
    of ``folder`` (or of its nearest existing parent)."""
    per_tick = disk_bytes_per_tick(*widths)
    need = steps * per_tick
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    free = shutil.disk_usage(existing).free
    if need > free:
        raise ScenarioError(
            f"t_end: a run of {steps:,} ticks (dt = {dt:g} s) writes about {human_bytes(need)} "
            f"of signals ({per_tick} B per tick), more than the {human_bytes(free)} free "
            f"in {existing}; shorten t_end or lengthen dt"
        )
    return need


def human_bytes(n: float) -> str:
    """``21.8 TiB``: binary units, three significant digits."""
    units = ("B", "KiB", "MiB", "GiB", "TiB", "PiB")
    i = 0
    while abs(n) >= 1024 and i < len(units) - 1:
        n /= 1024
        i += 1
    if i == 0:
        return f"{n:.0f} B"
    return f"{n:.3g} {units[i]}" if abs(n) < 999.5 else f"{n:,.0f} {units[i]}"
