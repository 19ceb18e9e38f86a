"""A side's checkpoints, written off its tick loop
(docs/decisions/0005-checkpoints-off-the-loop.md).

Every 5 s of real-time ticks a side leaves what a ``kill -9`` should not
lose: the rows since its last checkpoint as one chunk of ``<role>.chunks/``
(:class:`wavebed.core.chunks.Journal`) and its report ``<role>.json``
(final: False). The loop only queues them: views of the new rows (rows a tick
has written are never written again) and the report as a fresh dict (building
it ~0.2 ms). One writer thread encodes the chunk (an ``.npz`` of ~0.9 MB for
5000 rows) and the report (JSON, ~0.25 ms, in the loop before 2026-12-24) and
does the atomic writes and their fsyncs, in order, the chunk before the report
that counts its rows. The thread is started with the node, so it has the node's
scheduling (SCHED_FIFO 20 in real time), one step below the tick loop, which
preempts it; zlib's CRC and the file writes release the GIL.

Measured, 16–40 s real-time fig9 runs on the 2-core VM (max tick lateness,
deadline misses): the whole ``.npz`` rewritten in the loop, 45 ms and ~220 in
40 s (the file grows with the run); the chunk encoded and written in the loop,
9 ms and ~57; the chunk encoded in the loop, written here, 2.5–3.7 ms and 8–15; all
of it here, 0.8–1.0 ms and 0–1 in 16 s (docs/decisions/0005-checkpoints-off-the-loop.md).
"""

from __future__ import annotations

import json
import queue
import threading
from collections.abc import Callable, Mapping, Sized
from pathlib import Path
from typing import Any

from wavebed.core.chunks import Columns, Journal
from wavebed.core.files import atomic_write


class Checkpoints:
    """Ports: ``put(first, columns, report_path, report, make)`` queues one
    checkpoint (rows [first, first + len) and the report: bytes, or a dict the
    writer encodes as JSON, which the caller no longer changes; no report: the
    chunk alone; ``make``: turns ``columns`` into the chunk, in the writer
    thread); ``close()`` waits for every queued write and raises the first error
    any of them met; ``saved``: the rows on disk so far (the chunks written)."""

    def __init__(self, folder: Path, role: str):
        self.journal = Journal(folder)
        self.rows = 0  # rows queued so far
        self.saved = 0  # rows written so far (set by the writer thread)
        self._queue: queue.Queue[tuple[Path, Callable[[], bytes], int] | None] = queue.Queue()
        self._error: OSError | None = None
        self._thread = threading.Thread(target=self._write, name=f"{role}-checkpoints")
        self._thread.daemon = True  # a write still queued at a crash is what a crash loses
        self._thread.start()

    def put(
        self,
        first: int,
        columns: Mapping[str, Sized],
        report_path: Path | None = None,
        report: bytes | dict[str, Any] = b"",
        make: Callable[[Any], Columns] | None = None,
    ) -> None:
        if self._error is not None:
            raise self._error
        self.rows = first + len(next(iter(columns.values()), ()))
        if self.rows > first:  # views: rows a tick has written are never written again
            self._queue.put((self.journal.path(first), _chunk_bytes(columns, make), self.rows))
        if report_path is not None:
            self._queue.put((report_path, _report_bytes(report), -1))

    def close(self) -> None:
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        if self._error is not None:
            raise self._error

    def _write(self) -> None:
        while (item := self._queue.get()) is not None:
            if self._error is not None:
                continue
            path, encode, rows = item
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                atomic_write(path, encode())
            except Exception as err:  # said at the next checkpoint or at the end
                # as an OSError whatever it was: the rows are not saved, the run is in error
                self._error = err if isinstance(err, OSError) else OSError(f"{err!r}")
            else:
                self.saved = max(self.saved, rows)


def _chunk_bytes(columns: Any, make: Callable[[Any], Columns] | None) -> Callable[[], bytes]:
    """What the writer thread calls to encode a chunk (``make`` first, if given)."""
    return lambda: Journal.encode(columns if make is None else make(columns))


def _report_bytes(report: bytes | dict[str, Any]) -> Callable[[], bytes]:
    """What the writer thread calls to encode a report (a dict: as indented JSON)."""
    if isinstance(report, bytes):
        return lambda: report
    return lambda: json.dumps(report, indent=2).encode()
