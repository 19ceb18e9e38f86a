"""The interruption campaign's seeded subset: every kind of interruption, each case
ending with no process left, the documented exit code, no traceback, and its
result (or, before the first tick, its one-line reason) true to what ran.

The full campaign (>= 300 cases, its table in bench/results/) is
``python bench/interruption_campaign.py``; the harness is tests/split/campaign.py.
"""

from __future__ import annotations

import pytest

from tests.split import campaign
from tests.split.campaign_truth import held_work_s

SEED = 117  # its 20 cases: ~80 s; 10 in the last 20 % of a life, 7 in its first 30 %
CASES = 20  # every kind at least once (12 kinds), then 8 drawn


def test_a_case_is_drawn_from_its_seed_and_index_alone_and_twelve_in_a_row_hold_every_kind():
    first = [campaign.draw(SEED, i) for i in range(24)]
    assert first == [campaign.draw(SEED, i) for i in range(24)]
    assert {c.kind for c in first[:12]} == set(campaign.KINDS)
    assert {c.kind for c in first[12:]} == set(campaign.KINDS)
    assert first != [campaign.draw(SEED + 1, i) for i in range(24)]
    assert all(c.config in campaign.LIFE_S for c in first)


def test_a_stop_is_timed_without_the_saving_and_merging_the_processes_marked_after_it():
    marks = [  # (wall s, role, phase) as wavebed.split.session.console.mark_phase writes them
        (1.0, "robot", "ran"),
        (3.0, "robot", "saved"),  # 2.0-3.0 after the signal at 2.0
        (2.5, "controller", "ran"),
        (3.5, "controller", "saved"),  # overlaps the robot's: 3.0-3.5 more
        (4.0, "run", "children_done"),
        (9.0, "run", "merged"),  # 4.0-8.0 until the process was gone at 8.0
        (0.5, "sim", "loop"),  # not a held phase
    ]
    assert held_work_s(marks, sent=2.0, gone=8.0) == pytest.approx(1.0 + 0.5 + 4.0)
    assert held_work_s(marks, sent=9.5, gone=10.0) == 0.0
    sim = [(1.0, "sim", "saving"), (13.0, "sim", "saved")]
    assert held_work_s(sim, sent=0.5, gone=13.1) == pytest.approx(12.0)


@pytest.mark.slow
def test_every_interruption_ends_cleanly_with_its_result_or_its_reason(tmp_path):
    key, reference = campaign.prepare(tmp_path)
    records = []
    for index in range(CASES):
        case = campaign.draw(SEED, index, quick=True)
        life = campaign.LIFE_S[case.config]
        records.append(campaign.run_case(case, tmp_path, key, life, reference))
    assert {r["kind"] for r in records} == set(campaign.KINDS)
    bad = [r for r in records if not r["ok"]]
    assert not bad, f"{len(bad)} of {len(records)} cases broke a promise:\n" + "\n".join(
        f"{r['describe']} (landed in {r['phase']}): {'; '.join(r['problems'])}\n    {r['facts']}"
        for r in bad
    )
