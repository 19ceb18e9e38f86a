"""A result file is replaced whole or left as it was, and no temporary file stays behind."""

from __future__ import annotations

import pytest

from wavebed.core.files import atomic_write, replacing


def test_atomic_write_replaces_the_file_whole(tmp_path):
    path = tmp_path / "summary.json"
    path.write_bytes(b"old")
    atomic_write(path, b"new")
    assert path.read_bytes() == b"new"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


@pytest.mark.parametrize("error", [KeyboardInterrupt, OSError, TypeError])
def test_an_interrupted_write_leaves_the_old_file_and_no_temporary_one(tmp_path, error):
    path = tmp_path / "signals.npz"
    path.write_bytes(b"old")
    with pytest.raises(error), replacing(path) as tmp:
        tmp.write_bytes(b"half")
        raise error()
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["signals.npz"]


def test_atomic_write_of_what_is_not_bytes_leaves_no_temporary_file(tmp_path):
    with pytest.raises(TypeError):
        atomic_write(tmp_path / "figure.png", "not bytes")  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []
