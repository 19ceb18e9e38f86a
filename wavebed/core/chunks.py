"""A run's signals as a journal of chunks on disk (docs/ARCHITECTURE.md "Streamed signals").

A chunk is rows [first, first + n) of every signal of the run, one file
``chunk-<first>.npz`` (12 digits), written whole or not at all
(:func:`wavebed.core.files.atomic_write`): after a crash, even ``kill -9``,
the journal holds every chunk completed before it, and :meth:`Journal.chunks`
reads them in order (up to the first gap, of which there is none unless a
file was removed by hand). numpy and the standard library only: the core
writes it, analysis and the merge read it.

:class:`ChunkJoin` turns the chunks of several logs of the same ticks (the
two sides' :class:`~wavebed.core.signals.SignalLog`, the loop's
bookkeeping) into one chunk of the run, which ``extras(first, chunk)`` may
complete (the links' decisions, the effective delays).
"""

from __future__ import annotations

import io
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from wavebed.core.files import atomic_write
from wavebed.core.signals import ChunkSink

Columns = dict[str, np.ndarray]
PREFIX, SUFFIX = "chunk-", ".npz"
JOURNAL = "signals.chunks"  # the journal's folder in a run's result folder


class Journal:
    """The chunk files of one run in ``folder`` (created on the first write)."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.written = 0  # chunks this object wrote

    def write(self, first: int, columns: Columns) -> None:
        """One chunk, rows [first, first + rows of columns), atomically."""
        self.folder.mkdir(parents=True, exist_ok=True)
        atomic_write(self.path(first), self.encode(columns))
        self.written += 1

    def path(self, first: int) -> Path:
        """The file of the chunk that starts at row ``first``."""
        return self.folder / f"{PREFIX}{first:012d}{SUFFIX}"

    @staticmethod
    def encode(columns: Columns) -> bytes:
        """A chunk's file content (an uncompressed ``.npz``)."""
        buffer = io.BytesIO()
        np.savez(buffer, allow_pickle=False, **columns)
        return buffer.getvalue()

    def paths(self) -> list[tuple[int, Path]]:
        """(first row, file) of each complete chunk, in row order, up to the first gap."""
        if not self.folder.is_dir():
            return []
        found = sorted(
            (int(p.name[len(PREFIX) : -len(SUFFIX)]), p)
            for p in self.folder.glob(f"{PREFIX}*{SUFFIX}")
        )
        out, expected = [], 0
        for first, path in found:
            if first != expected:
                break
            out.append((first, path))
            with np.load(path) as data:
                expected = first + len(data[data.files[0]])
        return out

    def chunks(self) -> Iterator[tuple[int, Columns]]:
        """(first row, columns) of each chunk, one chunk in memory at a time."""
        for first, path in self.paths():
            with np.load(path) as data:
                yield first, {name: data[name] for name in data.files}

    def rows(self) -> int:
        """Rows in the journal's complete chunks."""
        last = self.paths()[-1:]
        if not last:
            return 0
        first, path = last[0]
        with np.load(path) as data:
            return first + len(data[data.files[0]])

    def column(self, name: str) -> np.ndarray:
        """One signal over every chunk, concatenated (the whole series in memory)."""
        parts = []
        for _, path in self.paths():
            with np.load(path) as data:
                parts.append(data[name])
        return np.concatenate(parts)

    def remove(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


def aligned(journals: list[Journal]) -> Iterator[tuple[int, list[Columns]]]:
    """The journals of several logs of the same ticks, read together: each
    (first, parts) holds rows [first, first + n) of every journal, n the most
    their current chunks share (chunks need not line up); it ends with the
    shortest journal. One chunk of each in memory at a time."""
    readers = [j.chunks() for j in journals]
    current: list[Columns] = []
    for reader in readers:
        chunk = next(reader, None)
        if chunk is None:
            return
        current.append(chunk[1])
    first, offsets = 0, [0] * len(readers)
    while True:
        n = min(_length(c) - o for c, o in zip(current, offsets, strict=True))
        parts = [
            {name: v[o : o + n] for name, v in c.items()}
            for c, o in zip(current, offsets, strict=True)
        ]
        yield first, parts
        first += n
        for i, reader in enumerate(readers):
            offsets[i] += n
            if offsets[i] == _length(current[i]):
                chunk = next(reader, None)
                if chunk is None:
                    return
                current[i], offsets[i] = chunk[1], 0


def _length(columns: Columns) -> int:
    return len(next(iter(columns.values())))


def slices(sig: Columns, rows: int, chunk_rows: int) -> Iterator[tuple[int, Columns]]:
    """An in-memory run as chunks of ``chunk_rows`` rows (views, no copy)."""
    for first in range(0, rows, chunk_rows):
        yield first, {name: v[first : first + chunk_rows] for name, v in sig.items()}


class ChunkJoin:
    """Chunks of ``parts`` logs of the same ticks → one chunk of the run, to ``write``.

    ``sink(i)`` is the :data:`~wavebed.core.signals.ChunkSink` of log i. The
    logs hand over the same rows, each in its turn; the last one completes
    the chunk. At the end (``finish``) the logs' last chunks may differ by
    the tick a stop interrupted: the chunk keeps the rows all of them have.
    """

    def __init__(
        self,
        parts: int,
        write: Callable[[int, Columns], None],
        extras: Callable[[int, Columns], Columns] | None = None,
    ):
        self.parts, self.write, self.extras = parts, write, extras
        self.pending: dict[int, Columns] = {}
        self.first = 0
        self.rows = 0  # rows written out

    def sink(self, i: int) -> ChunkSink:
        def take(first: int, columns: Columns) -> None:
            assert first == self.first, (first, self.first)
            self.pending[i] = {name: np.array(v) for name, v in columns.items()}  # a copy
            if len(self.pending) == self.parts:
                self._complete()

        return take

    def finish(self) -> None:
        """Write what every log handed over of the last chunk (after their ``close``)."""
        if len(self.pending) == self.parts:
            self._complete()
        self.pending.clear()

    def _complete(self) -> None:
        rows = min(len(next(iter(c.values()))) for c in self.pending.values())
        chunk = {name: v[:rows] for part in self.pending.values() for name, v in part.items()}
        self.pending.clear()
        if rows == 0:
            return
        first, stop = self.first, self.first + rows
        if self.extras is not None:
            chunk = self.extras(first, chunk)
        self.write(first, chunk)
        self.first = self.rows = stop
