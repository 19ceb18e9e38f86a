"""The default playout margin of a real-time run (docs/decisions/0004-margin-rule.md).

The proxy forwards a sample ``margin`` s before its release instant
epoch + r·dt; the receiver's playout buffer holds it until tick r whenever
it arrives, so a larger margin changes only when packets arrive, never which
sample a tick uses. A packet is late only when a stall (of the sender, the
proxy or the receiver) exceeds the margin, so the margin should be as large
as the scenario allows:

    margin = clamp(T_min − dt, dt, 50 ms),  T_min = min over t of T1(t) and T2(t)

- T_min − dt: the proxy forwards at r·dt − margin ≥ (s + 1)·dt for a sample
  sent at tick s (r − s ≥ T_min/dt, netem/release.py), so it never has to
  forward a sample before the tick after it was sent; a smaller delay gives
  the proxy no time to receive it first.
- at most 50 ms: the longest stalls measured on the 2-core CI VMs
  (``--margin 0.035`` gave 0 late packets where 5 ms gave 3–15
  in 20 s); a bound keeps a large-delay scenario's packets from sitting in
  the receiver for seconds.
- at least one tick, for scenarios whose delay is below two ticks.

``paper_fig9`` (T2 = 0.23 − 0.19 sin, T_min = 40 ms): 39 ms. ``paper_fig6``
(T2 = 0.2 s): 50 ms. ``--margin`` overrides the rule.
"""

from __future__ import annotations

from netem.delay import scenario_delay
from wavebed.core.scenario import Scenario

MARGIN_CAP_S = 0.050


def margin_rule(smallest_delay: float, dt: float) -> float:
    """clamp(smallest_delay − dt, dt, MARGIN_CAP_S), all in s (rounded to 1 ns)."""
    return round(max(dt, min(smallest_delay - dt, MARGIN_CAP_S)), 9)


def default_margin(scenario: Scenario) -> float:
    """The margin (s) of ``scenario`` by :func:`margin_rule` on its smallest delay bound."""
    smallest = min(scenario_delay(scenario, channel).min_delay for channel in ("T1", "T2"))
    return margin_rule(smallest, scenario.dt)
