"""The run key: a per-user secret every process of a run shares (docs/ARCHITECTURE.md "Sessions and
the wire").

``--key-file PATH`` names it; by default it is ``$XDG_CONFIG_HOME/wavebed/key``
(``~/.config/wavebed/key``), created on first use: 32 random bytes written as
64 hex digits, mode 0600 in a 0700 folder. Two terminals of one user share it
with no typing; a process on another host needs a copy of the file
(``scp ~/.config/wavebed/key host:.config/wavebed/key``, mode 0600). A key
file that others may read or write (any group/other permission bit) is
refused, and so is one that is not 32 or more hex digits.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import stat
from pathlib import Path

from wavebed.core.schema import ScenarioError

KEY_BYTES = 32
MIN_HEX_DIGITS = 32  # 16 bytes


class KeyFileError(ScenarioError):
    """The key file is missing, unsafe or malformed (bad input: exit 2)."""


def default_key_path() -> Path:
    """``$XDG_CONFIG_HOME/wavebed/key``, or ``~/.config/wavebed/key``."""
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "wavebed" / "key"


def resolve_key_file(path: Path | None) -> Path:
    """The key file to use: ``path``, or the default one (created if missing)."""
    if path is not None:
        return path
    default = default_key_path()
    try:
        if not default.exists():
            create_key_file(default)
    except OSError as err:  # e.g. a HOME this user may not write or read
        raise KeyFileError(
            f"--key-file: cannot use the default key {str(default)!r}: {err.strerror}; "
            "set XDG_CONFIG_HOME or pass --key-file"
        ) from None
    return default


def create_key_file(path: Path) -> None:
    """A new random key at ``path`` (mode 0600), unless one appears there first."""
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(secrets.token_hex(KEY_BYTES) + "\n")
        with contextlib.suppress(FileExistsError):  # another node made it meanwhile
            os.link(tmp, path)  # atomic: a reader never sees a half-written key
    finally:
        tmp.unlink(missing_ok=True)


def load_key(path: Path | None) -> bytes:
    """The key bytes of ``path`` (None: the default file); KeyFileError if unusable."""
    path = resolve_key_file(path)
    try:
        info = path.stat()
        text = path.read_text().strip()
    except FileNotFoundError:
        raise KeyFileError(f"--key-file: no such file {str(path)!r}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise KeyFileError(f"--key-file: cannot read {str(path)!r}: {err}") from None
    if not stat.S_ISREG(info.st_mode):
        raise KeyFileError(f"--key-file: {str(path)!r} is not a regular file")
    if info.st_mode & 0o077:
        mode = stat.S_IMODE(info.st_mode)
        raise KeyFileError(
            f"--key-file: {str(path)!r} is open to others (mode {mode:04o}); "
            f"make it private: chmod 600 {path}"
        )
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(text) < MIN_HEX_DIGITS or not key:
        raise KeyFileError(
            f"--key-file: {str(path)!r} must hold at least {MIN_HEX_DIGITS} hex digits "
            "(a new one: delete it and run again, or `python -c "
            "'import secrets; print(secrets.token_hex(32))' > FILE; chmod 600 FILE`)"
        )
    return key
