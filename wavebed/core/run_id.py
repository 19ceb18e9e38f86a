"""A run's id: a stable u64 from its name, written as 16 hex digits (keys, Rerun ids)."""

from __future__ import annotations

import hashlib


def run_id_from_name(name: str) -> int:
    """A stable u64 run id from a run name (BLAKE2b, 8 bytes, little-endian)."""
    digest = hashlib.blake2b(name.encode("utf-8"), digest_size=8).digest()
    return int.from_bytes(digest, "little")


def run_hex(run: int) -> str:
    """The run id as 16 lowercase hex digits (for key expressions, Rerun ids)."""
    return f"{run:016x}"
