"""The naive peer of ``wavebed sim``: the obvious loop a researcher writes first.

Position feedback with scattering (Cor. 1, controller (24) behind the wave
ends (4)) on the PHANToM Omni (robot_side/urdf/phantom_omni.urdf): Pinocchio
ABA, semi-implicit Euler with 4 substeps, exact gravity compensation, and a
ring buffer per direction for the delays T(t) of the scenario (the sample
used at tick k is the one sent round(T(k·dt)/dt) ticks earlier, at least 1).
No impairments, no loss policy, no watchdog, no packet log: numpy arrays
throughout, q, q̇ and τs logged per tick. bench/sim_speed.py times it beside
``wavebed.inprocess.simulate`` in the same run.

    python bench/naive_loop.py [scenarios/paper_fig9.toml] [--t-end 10]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from netem.delay import scenario_delay
from wavebed.core.resolved import resolve
from wavebed.core.scenario import Scenario
from wavebed.core.scenario_load import load_scenario

ROOT = Path(__file__).resolve().parent.parent
OMNI = ROOT / "robot_side" / "urdf" / "phantom_omni.urdf"
SUBSTEPS = 4


def naive_run(scenario: Scenario) -> tuple[dict[str, np.ndarray], float]:
    """Run the scenario's gains and delays as position feedback; (signals, wall s)."""
    model = pin.buildModelFromUrdf(str(OMNI))
    data = model.createData()
    n, dt, steps = model.nv, scenario.dt, scenario.steps
    r = resolve(scenario, n)  # the per-joint vectors of the scenario
    K1, K2, qd = r.K1, r.K2, r.qd
    b, Bn, h = scenario.controller.b, scenario.robot.damping, dt / SUBSTEPS
    root = math.sqrt(2.0 * b)
    T1, T2 = scenario_delay(scenario, "T1"), scenario_delay(scenario, "T2")
    size = int(math.ceil(max(T1.max_delay, T2.max_delay) / dt)) + 2
    up = np.zeros((size, 2 * n))  # ring of [v1, q] sent by the robot
    down = np.zeros((size, n))  # ring of z2 sent by the controller
    q, v = r.q0.copy(), r.qdot0.copy()
    log_q, log_v, log_tau = np.zeros((steps, n)), np.zeros((steps, n)), np.zeros((steps, n))
    start = time.perf_counter()
    for k in range(steps):
        t = k * dt
        # robot: the z2 sent T2(t) ago, the wave end (4), gravity compensation
        d2 = max(1, round(T2(t) / dt))
        z1 = down[(k - d2) % size] if k >= d2 else np.zeros(n)
        tau_s = root * z1 + b * v
        v1 = z1 + root * v
        up[k % size, :n] = v1
        up[k % size, n:] = q
        tau = pin.computeGeneralizedGravity(model, data, q) - tau_s
        log_q[k], log_v[k], log_tau[k] = q, v, tau_s
        for _ in range(SUBSTEPS):  # semi-implicit Euler under the held torque
            a = pin.aba(model, data, q, v, tau - Bn * v)
            v = v + h * a
            q = pin.integrate(model, q, h * v)
        # controller: the [v1, q] sent T1(t) ago, controller (24), wave end (4)
        d1 = max(1, round(T1(t) / dt))
        received = up[(k - d1) % size] if k >= d1 else np.zeros(2 * n)
        v2, q_fb = received[:n], received[n:]
        w = K2 * (q_fb - qd)
        uc = (root * v2 - w) / (K1 + b)
        yc = K1 * uc + w
        down[k % size] = (yc - b * uc) / root
    wall = time.perf_counter() - start
    return {"q": log_q, "qdot": log_v, "tau_s": log_tau}, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "scenario", nargs="?", type=Path, default=ROOT / "scenarios/paper_fig9.toml"
    )
    parser.add_argument("--t-end", type=float, default=None, help="override t_end, s")
    args = parser.parse_args()
    overrides = [] if args.t_end is None else [f"t_end={args.t_end}"]
    scenario = load_scenario(args.scenario, overrides)
    signals, wall = naive_run(scenario)
    error = np.abs(signals["q"][-1] - resolve(scenario, 3).qd)
    print(
        f"{scenario.name}: {scenario.t_end / wall:.1f}x real time "
        f"({scenario.steps / wall:.0f} ticks/s), final |q - qd|max = {error.max():.4f} rad"
    )


if __name__ == "__main__":
    main()
