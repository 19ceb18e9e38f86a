"""Reading the text files a user names, bounded: never a hang, never unbounded memory.

Every file a scenario or an option names (the scenario itself, delay traces,
reference CSVs, URDFs, Zenoh configs, key files) is read by :func:`read_text`:
opened without blocking (a FIFO does not wait for a writer), refused unless it
is a regular file (``/dev/zero``, a device, a socket, a folder), refused above
its size bound before anything is read (and read with that bound, so a file
that grows meanwhile is refused too), and refused unless it is UTF-8 text
without NUL bytes. Each refusal is one line naming the key or option and the
file (:class:`~wavebed.core.schema.ScenarioError`, or the ``error`` given).

The bounds (bytes) are far above any real file of the kind and far below what
would take long to read or parse: :data:`SCENARIO_MAX_BYTES` for a scenario
TOML or a Zenoh config, :data:`URDF_MAX_BYTES` for a URDF, and
:data:`DATA_MAX_BYTES` for a CSV of samples (an hour of 1 kHz rows is ~70 MB).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from wavebed.core.schema import ScenarioError

SCENARIO_MAX_BYTES = 1 << 20  # 1 MiB: a scenario file, a Zenoh json5 config
URDF_MAX_BYTES = 16 << 20  # 16 MiB: a URDF (meshes are separate files)
DATA_MAX_BYTES = 128 << 20  # 128 MiB: a delay trace, a reference trajectory
KEY_MAX_BYTES = 4096  # a run key file (hex digits)


def read_text(
    path: str | Path, limit: int, name: str, error: type[Exception] = ScenarioError
) -> str:
    """The UTF-8 text of the regular file ``path`` of at most ``limit`` bytes.

    ``name`` starts every message (e.g. ``"delay.T1.file /data/t.csv"``);
    ``error`` is the exception raised (one line).
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{name}: no such file") from None
    except IsADirectoryError:
        raise error(f"{name}: is a directory, not a file") from None
    except OSError as err:
        raise error(f"{name}: cannot read it: {err.strerror}") from None
    try:
        data = _read_bounded(fd, limit, name, error)
    finally:
        os.close(fd)
    if b"\0" in data:
        raise error(f"{name}: not a text file (it holds NUL bytes)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise error(f"{name}: not UTF-8 text (byte {err.start})") from None


def _read_bounded(fd: int, limit: int, name: str, error: type[Exception]) -> bytes:
    info = os.fstat(fd)
    if stat.S_ISDIR(info.st_mode):
        raise error(f"{name}: is a directory, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{name}: not a regular file (a device, pipe or socket)")
    if info.st_size > limit:
        raise error(f"{name}: {info.st_size:,} bytes, above the bound of {limit:,} for this file")
    chunks, size = [], 0
    try:
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as err:
        raise error(f"{name}: cannot read it: {err.strerror}") from None
    if size > limit:
        raise error(f"{name}: grew above the bound of {limit:,} bytes while read")
    return b"".join(chunks)
