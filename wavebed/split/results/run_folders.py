"""A result folder per run, when no ``--out`` is given (docs/guide/results.md "Result folders").

Every run without ``--out`` gets a new folder under ``results/<scenario>/``:

- ``wavebed sim`` and ``wavebed run``: ``<UTC time>-sim`` / ``<UTC time>-run``,
  e.g. ``results/paper_fig9/2026-12-24T23-40-05-sim`` (``-2``, ``-3`` ... if two
  start in the same second), made at once by :func:`reserve`;
- nodes started by hand (three terminals, or compose): the folder of their
  session, which all three know once they joined, without talking: the
  proxy's session id holds its start time in its first 8 hex digits
  (:func:`new_session_id`), so :func:`session_folder` gives each of them
  ``<UTC time>-<the id's last 8 hex digits>``.

``results/<scenario>/latest`` is a symlink to the newest complete run
(:func:`link_latest`), replaced atomically. Nothing here deletes anything.
"""

from __future__ import annotations

import os
import secrets
import time
from pathlib import Path

LATEST = "latest"
_STAMP = "%Y-%m-%dT%H-%M-%S"


def stamp(at: float | None = None) -> str:
    """A UTC time as a folder name part: ``2026-12-24T23-40-05``."""
    return time.strftime(_STAMP, time.gmtime(time.time() if at is None else at))


def reserve(root: Path, kind: str) -> Path:
    """A new, empty folder ``root/<UTC time>-<kind>`` (made here, so two runs never share one)."""
    root.mkdir(parents=True, exist_ok=True)
    base = f"{stamp()}-{kind}"
    for n in range(1, 1000):
        folder = root / (base if n == 1 else f"{base}-{n}")
        try:
            folder.mkdir()
        except FileExistsError:
            continue
        return folder
    raise FileExistsError(f"{root}: 999 runs named {base} already")


def new_session_id() -> int:
    """A proxy's session id: its start time (unix s, 32 bits) then 32 random bits."""
    return ((int(time.time()) & 0xFFFFFFFF) << 32) | (secrets.randbits(32) or 1)


def session_folder(root: Path, session: str) -> Path:
    """The folder of session ``session`` (16 hex digits) under ``root``, the same for
    the three nodes of the session: the proxy's start time and the id's random half."""
    return root / f"{stamp(int(session[:8], 16))}-{session[8:]}"


def link_latest(folder: Path) -> bool:
    """Point ``folder.parent/latest`` at ``folder`` (a relative symlink, replaced
    atomically); False if it could not be (a file or folder of that name is not replaced)."""
    link = folder.parent / LATEST
    if link.exists() and not link.is_symlink():
        return False
    temporary = folder.parent / f".{LATEST}.{os.getpid()}"
    try:
        temporary.unlink(missing_ok=True)
        os.symlink(folder.name, temporary)
        os.replace(temporary, link)
    except OSError:
        temporary.unlink(missing_ok=True)
        return False
    return True


def at_session(options, session: str):
    """``options`` (NodeOptions) with ``out`` the folder of ``session`` when no ``--out``
    was given (``options.out_root``); else ``options`` as they are."""
    import dataclasses

    if options.out_root is None:
        return options
    return dataclasses.replace(options, out=session_folder(options.out_root, session))
