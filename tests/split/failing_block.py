"""A user's controller block that fails mid-run, for the tests of how a run ends then.

``FailsAtTick501``: examples/pd_wave.py's controller, raising ValueError at tick 501
(``controller.block = "tests.split.failing_block:FailsAtTick501"``, a scattering
scenario such as paper_fig6).
"""

from __future__ import annotations

from examples.pd_wave import PDWaveController
from wavebed.core.ports import Output, Sample

FAILS_AT = 501


class FailsAtTick501(PDWaveController):
    """PDWaveController until tick 501, where its step raises."""

    def step(self, tick: int, received: Sample) -> Output:
        if tick == FAILS_AT:
            raise ValueError(f"the user's block failed at tick {tick}")
        return super().step(tick, received)
