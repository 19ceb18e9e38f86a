"""The compiled code's cache: keyed by every compiled module's source (an edit compiles anew)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from wavebed.core import compiled

ROOT = Path(__file__).resolve().parents[2]
NUMBA_IMPORT = re.compile(r"^(from numba\b|import numba\b)", re.M)


def test_every_module_that_imports_numba_keys_the_cache():
    packages = ("robot_side", "controller_side", "netem", "wavebed")
    found = {
        str(path.relative_to(ROOT))
        for package in packages
        for path in (ROOT / package).rglob("*.py")
        if NUMBA_IMPORT.search(path.read_text())
    }
    assert found == set(compiled.COMPILED)


def test_the_digest_changes_with_any_compiled_source(tmp_path, monkeypatch):
    for name in compiled.COMPILED:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / name, tmp_path / name)
    monkeypatch.setattr(compiled, "PACKAGES", tmp_path)
    first = compiled.sources_digest()
    assert first == compiled.sources_digest()
    callee = tmp_path / "robot_side/rigid_body_kernels.py"  # a callee of the robot's tick
    callee.write_text(callee.read_text() + "\n# an edit\n")
    assert compiled.sources_digest() != first


def test_a_process_caches_under_the_user_cache_in_a_folder_of_its_sources(tmp_path):
    env = {
        k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "WAVEBED_NUMBA_BASE")
    }
    env["XDG_CACHE_HOME"] = str(tmp_path)
    code = "import os, wavebed, numba.core.config as c; print(os.environ['NUMBA_CACHE_DIR'])"
    code += "; print(c.CACHE_DIR)"
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    want = str(tmp_path / "wavebed" / "numba" / f"wavebed-{compiled.sources_digest()}")
    assert out == [want, want]
    assert Path(want).is_dir()
