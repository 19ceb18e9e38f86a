"""wavebed: robot control over delayed networks with scattering variables.

After Liu & Chopra, "Control of Robotic Manipulators under Input/Output
Communication Delays: Theory and Experiments".

The Python API (docs/guide/python-api.md) is re-exported here: ``wavebed.load``,
``wavebed.run``, ``wavebed.check``, ``wavebed.prepare``, ``wavebed.Result`` and
``wavebed.BlockError``
(from :mod:`wavebed.api`, imported on first use, so ``import wavebed.core``
stays light).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from wavebed._version import __version__
from wavebed.core.compiled import ensure_cache_dir

ensure_cache_dir()  # before any compiled module: numba needs a writable cache folder

__all__ = [
    "BlockError",
    "Result",
    "__version__",
    "check",
    "load",
    "prepare",
    "run",
    "scenario_path",
]
API = frozenset(__all__) - {"__version__"}

if TYPE_CHECKING:
    from wavebed.api import BlockError, Result, check, load, prepare, run, scenario_path


def __getattr__(name: str) -> Any:
    if name in API:
        from wavebed import api

        return getattr(api, name)
    raise AttributeError(f"module 'wavebed' has no attribute {name!r}")
