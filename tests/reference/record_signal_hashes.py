"""Record the SHA-256 of q, qdot and tau_s for every shipped scenario.

Run once before a change that must not alter numerics; the test
``tests/test_bit_identity.py`` compares every later run against the file this
writes. Usage: ``python tests/reference/record_signal_hashes.py`` (writes
``tests/reference/signal_hashes.json``; in-process and split virtual time).
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).with_name("signal_hashes.json")
SIGNALS = ("q", "qdot", "tau_s")
MODES = {"sim": ("sim", "--no-figure"), "split_virtual": ("run",)}


def signal_hashes(folder: Path, names: tuple[str, ...] = SIGNALS) -> dict[str, str]:
    """SHA-256 of each signal's bytes in ``folder/signals.npz``."""
    with np.load(folder / "signals.npz") as data:
        return {name: hashlib.sha256(data[name].tobytes()).hexdigest() for name in names}


def run_mode(
    scenario: Path, mode: str, out: Path, names: tuple[str, ...] = SIGNALS
) -> dict[str, str]:
    """Run one scenario in one mode through the CLI and hash its signals ``names``."""
    command, *extra = MODES[mode]
    args = [sys.executable, "-m", "wavebed.cli", command, str(scenario), "--out", str(out)]
    done = subprocess.run([*args, "--quiet", *extra], cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{scenario.name} {mode}: {done.stdout}{done.stderr}")
    return signal_hashes(out, names)


def main() -> None:
    table: dict[str, dict[str, dict[str, str]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for scenario in sorted((ROOT / "scenarios").glob("*.toml")):
            table[scenario.stem] = {
                mode: run_mode(scenario, mode, Path(tmp) / scenario.stem / mode) for mode in MODES
            }
            print(scenario.stem, "done", flush=True)
    OUT.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
