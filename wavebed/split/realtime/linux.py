"""What Linux tells a process of itself: its C library, ``prctl``, the fields of
``/proc/self/status`` and its capabilities (for real-time scheduling,
docs/ARCHITECTURE.md "The three modes")."""

from __future__ import annotations

import ctypes
from pathlib import Path

CAP_IPC_LOCK, CAP_SYS_NICE = 14, 23


def c_library():
    """This process's C library (None where there is none)."""
    try:
        return ctypes.CDLL(None, use_errno=True)
    except OSError:
        return None


def prctl(option: int) -> int | None:
    """``prctl(option)``'s value (None where it fails or there is no prctl)."""
    libc = c_library()
    if libc is None or not hasattr(libc, "prctl"):
        return None
    value = libc.prctl(option, 0, 0, 0, 0)
    return None if value < 0 else int(value)


def status_field(name: str) -> str | None:
    """The first word of a /proc/self/status field (None where there is none)."""
    try:
        lines = Path("/proc/self/status").read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        if line.startswith(f"{name}:") and len(line.split()) > 1:
            return line.split()[1]
    return None


def status_kib(name: str) -> int | None:
    """A /proc/self/status field in KiB (None where there is none)."""
    value = status_field(name)
    return int(value) if value is not None and value.isdigit() else None


def has_capability(bit: int) -> bool:
    """Whether this process holds capability ``bit`` (CapEff of /proc/self/status)."""
    value = status_field("CapEff")
    try:
        return value is not None and bool(int(value, 16) >> bit & 1)
    except ValueError:
        return False
