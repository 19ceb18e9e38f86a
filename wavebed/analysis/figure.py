"""The paper-style figure (Figs. 6-9): (a) joint angles with q_d dashed,
(b) the torque to the robot (−τs plus gravity compensation, N·m).

q_d is the constant set point, or the reference q_d(t) when the run logged
one (the controller side's ``qd`` signal, wavebed/core/reference.py).
"""

from __future__ import annotations

import io
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from wavebed.core.resolved import ResolvedScenario


def paper_figure(
    resolved: ResolvedScenario, sig: dict[str, np.ndarray], summary: dict[str, Any]
) -> bytes:
    """PNG bytes of the two-panel figure."""
    fig = draw(resolved, sig, summary)
    buffer = io.BytesIO()
    # zlib level 1: a third of the time of the default 6, the file ~1.3x (start-up,
    # docs/decisions/0003-forked-nodes.md)
    fig.savefig(buffer, format="png", dpi=110, pil_kwargs={"compress_level": 1})
    plt.close(fig)
    return buffer.getvalue()


def draw(resolved: ResolvedScenario, sig: dict[str, np.ndarray], summary: dict[str, Any]) -> Figure:
    """The two-panel figure as a matplotlib Figure (the caller closes it)."""
    t, q, tau = sig["t"], sig["q"], sig["tau_motor"]
    scenario, n = resolved.scenario, resolved.n
    tracking = "qd" in sig
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i in range(n):
        color = colors[i % len(colors)]
        name = resolved.joint_names[i]  # the URDF's
        top.plot(t, q[:, i], color=color, label=f"q {name}")
        if tracking:
            top.plot(t, sig["qd"][:, i], color=color, linestyle="--", linewidth=1)
        else:
            top.axhline(resolved.qd[i], color=color, linestyle="--", linewidth=1)
        bottom.plot(t, tau[:, i], color=color, label=name)
    top.set_ylabel("joint angle (rad)")
    top.set_title(f"{scenario.name}: {scenario.architecture}, {summary['status']}")
    top.set_xlim(0, t[-1] if len(t) else 1)
    top.legend(loc="best", fontsize="small")
    dashed = "q_d(t) dashed" if tracking else "qd dashed"
    top.text(0.01, 0.02, f"(a) joint angles, {dashed}", transform=top.transAxes, fontsize="small")
    bottom.set_ylabel("torque to the robot (N·m)")
    bottom.set_xlabel("time (s)")
    bottom.legend(loc="best", fontsize="small")
    bottom.text(0.01, 0.02, "(b) control torque", transform=bottom.transAxes, fontsize="small")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    # fixed margins for this layout instead of tight_layout, which draws the whole
    # figure once more to measure it (~0.15 s of a 20 s run's merge,
    # docs/decisions/0003-forked-nodes.md)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.08, top=0.95, hspace=0.08)
    return fig
