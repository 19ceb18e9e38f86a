"""The in-process ticks, compiled: :func:`wavebed.core.loop.run_loop`'s tick over the
shipped blocks' own compiled ticks and the receivers' playout buffers.

:func:`run` steps ticks first … first + count − 1 (tick k: the robot takes the
downlink sample in use, its tick (robot_side.tick.tick: the wave end, the
command, the plant one period on); its uplink goes to the planned release
ticks; the controller takes the uplink sample in use and its tick
(controller_side.tick.tick) sends the downlink; |q| is checked every
``every`` ticks, as the Python loop does), writing each tick's signals into
row i of the segment's columns. ``@njit(cache=True)``, no fastmath: the very
functions the Python blocks call, so the signals are the Python loop's bits.

Arguments are grouped as the blocks hold them (wavebed/native/loop.py builds
them): ``robot`` (ints, floats, limit, push, the model packed
(robot_side.rigid_body.pack) and its scratch, budget, counters), ``controller``
(ints, floats, K1, K2, 1/(K1 + b), budget, flags), ``state`` (q rad, q̇ rad/s,
xc rad at t_first), the two buffers (``Pending``,
value in use, wave width), the plans (CSR: send i's copies are
``releases[offsets[i]:offsets[i + 1]]``), ``qd`` (count, n): each tick's set
point (rad).
"""

from __future__ import annotations

import math

from numba import njit

from controller_side import tick as controller_tick
from robot_side import tick as robot_tick
from wavebed.core.playout import SEND_TICK, push, take


@njit(cache=True)
def _diverged(q, limit):
    """|q|∞ exceeds ``limit`` or is not finite (RobotSide.diverged)."""
    largest = 0.0
    for x in q:
        if math.isnan(x):
            return True
        largest = abs(x) if abs(x) > largest else largest
    return not (largest <= limit)


@njit(cache=True)
def _send(buffer, offsets, releases, i, tick, payload):
    for j in range(offsets[i], offsets[i + 1]):
        keys, payloads, meta = buffer[0]
        push(keys, payloads, meta, releases[j], tick, payload)


@njit(cache=True)
def run(robot, controller, state, down, up, plans, qd, first, count, columns, limit, every):
    """Ticks first … first + count − 1 (module doc): (rows written, diverged, the state
    after the last)."""
    r_ints, r_floats, torque_limit, push_torque, model_f, model_i, scratch, r_budget, counters = (
        robot
    )
    c_ints, c_floats, K1, K2, inv_gain, c_budget, flags = controller
    q, v, xc = state
    up_offsets, up_releases, down_offsets, down_releases = plans
    robot_cols, robot_scalars, controller_cols, used = columns
    for i in range(count):
        tick = first + i
        fresh, unused = take(down[0][0], down[0][1], down[0][2], tick, down[2], down[1])
        out, q_next, v_next = robot_tick.tick(
            r_ints, r_floats, torque_limit, push_torque, model_f, model_i, scratch, r_budget,
            counters,
            q, v, down[1], fresh, unused, tick,
        )  # fmt: skip
        uplink, tau_s, motor, z1, v1, kinetic, safe, _ = out
        for c, x in enumerate((q, v, tau_s, motor, z1, v1)):
            robot_cols[c][i, :] = x
        robot_scalars[0][i] = kinetic
        robot_scalars[1][i] = 1.0 if fresh else 0.0
        robot_scalars[2][i] = 1.0 if safe else 0.0
        _send(up, up_offsets, up_releases, i, tick, uplink)
        fresh, unused = take(up[0][0], up[0][1], up[0][2], tick, up[2], up[1])
        sent, v2, uc, yc, z2, last, xc_next = controller_tick.tick(
            c_ints, c_floats, K1, K2, inv_gain, qd[i], c_budget, flags, xc, up[1], fresh,
            unused,
        )  # fmt: skip
        for c, x in enumerate((v2, uc, yc, z2, last)):
            controller_cols[c][i, :] = x
        _send(down, down_offsets, down_releases, i, tick, sent)
        used[0][i] = up[0].meta[SEND_TICK]
        used[1][i] = down[0].meta[SEND_TICK]
        state_q = q
        q, v, xc = q_next, v_next, xc_next
        if tick % every == 0 and _diverged(state_q, limit):
            return i + 1, True, (q, v, xc)
    return count, False, (q, v, xc)
