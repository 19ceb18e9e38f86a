"""Real-time scheduling of a node, where the system allows it (docs/ARCHITECTURE.md "The three
modes").

A real-time node (robot, controller, netem) and ``wavebed rtcheck`` call
:func:`apply_scheduling` once at start, before Zenoh starts its threads, so
the threads inherit what it sets (glibc creates threads with
PTHREAD_INHERIT_SCHED; the memory lock covers their stacks as they grow):

1. SCHED_FIFO at ``priority``, capped by ``RLIMIT_RTPRIO`` unless the
   process has CAP_SYS_NICE (root has);
2. ``mlockall(MCL_CURRENT)``, then ``mlockall(MCL_FUTURE | MCL_ONFAULT)``:
   what is mapped now (the interpreter, numpy, the libraries: ~250 MB) is
   faulted in and locked, and every later page is locked when first touched,
   so nothing is swapped out and no page of the start-up faults again. Not
   plain MCL_FUTURE: it faults in every later mapping whole, and Rerun's and
   Zenoh's threads reserve gigabytes (measured: 3.7 GB locked per node with
   ``--rerun save``, the proxy stalled for seconds faulting them in). Only
   with CAP_IPC_LOCK or an unlimited ``RLIMIT_MEMLOCK``: under a finite
   limit every allocation past it would fail;
3. timer slack 1 µs (``prctl(PR_SET_TIMERSLACK)``; the default 50 µs is
   added to every sleep of a SCHED_OTHER thread; a SCHED_FIFO thread has
   none at all and reads back 0);
4. optionally, one CPU (``--cpu N``).

A side's tick loop then raises its own thread one step above the rest
(:func:`raise_this_thread`): on two cores both sides' loops, each spinning
before its deadline, would otherwise hold the cores against their own Zenoh
threads and the proxy at the same SCHED_FIFO priority (no time slicing at
equal priority), and a loop woken while a peer spins waits for it. One step
up, a loop preempts them at once; they run while the loops sleep, and the
playout margin absorbs the delay of a forwarded packet (docs/ARCHITECTURE.md "The three modes").

``scope`` (``--rt-scope``) says which threads keep SCHED_FIFO once the
loops run: ``process`` (default) all of them, the loop one step above;
``loop`` only the tick loop of a side and the proxy's forwarding loop, every
other thread (Zenoh's, the checkpoint writer) back to SCHED_OTHER
(:func:`keep_fifo_for_this_thread_only`). Where the kernel rations FIFO time
by cgroup (Docker on cgroup v1, docs/decisions/0006-realtime-budgets.md) every FIFO thread of a node
draws on the one budget it has per CPU, and a loop thrown over it is held back for
the rest of the period; there only the loops should draw on it. On a host
without rationing ``process`` is better: a Zenoh callback or the writer
holding the GIL at normal priority can keep the loop waiting.

Each step that is not permitted is skipped; the node says so in one line
and runs on. :func:`apply_scheduling` returns what took effect, read back
from the kernel: the ``"scheduling"`` dict of the node's report.

Starvation: SCHED_FIFO threads run before every ordinary thread, kernel
workers included, until they block. The nodes block in ``time.sleep`` and
in ``recv``; the spin before each deadline (``spin``, TickClock) is the one
busy wait, so it is a parameter here (bench/realtime_vs_rtcheck.py measures
it against no spin). The kernel's RT throttling (sched_rt_runtime_us, 95 %
by default) leaves the rest of the machine 5 % even if a node runs away.
"""

from __future__ import annotations

import ctypes
import os
import resource
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wavebed.split.realtime.budget import rt_budget_share
from wavebed.split.realtime.clock import SPIN_S
from wavebed.split.realtime.linux import (
    CAP_IPC_LOCK,
    CAP_SYS_NICE,
    c_library,
    has_capability,
    prctl,
    status_kib,
)

POLICIES = ("auto", "off")
SCOPES = ("process", "loop")
DEFAULT_PRIORITY = 20  # SCHED_FIFO 1..99; below the kernel's threaded IRQs (50)
TIMER_SLACK_NS = 1000
MCL_CURRENT, MCL_FUTURE, MCL_ONFAULT = 1, 2, 4
PR_SET_TIMERSLACK, PR_GET_TIMERSLACK = 29, 30


@dataclass(frozen=True)
class RealtimeOptions:
    """How a real-time node asks to be scheduled; built once from the command line.

    policy: ``auto`` (try each step, fall back where not permitted) or ``off``
    (ordinary scheduling). priority: SCHED_FIFO priority, 1..99. cpu: the
    one CPU to run on, or None (any). spin: s TickClock spins before each
    deadline instead of sleeping. scope: the threads that keep SCHED_FIFO,
    ``process`` (all) or ``loop`` (the loop only; module doc).
    """

    policy: str = "auto"
    priority: int = DEFAULT_PRIORITY
    cpu: int | None = None
    spin: float = SPIN_S
    scope: str = "process"


def apply_scheduling(options: RealtimeOptions, who: str, log=print) -> dict[str, Any]:
    """Apply ``options`` to this process; one ``log`` line if a step was not permitted.

    Returns :func:`scheduling_state` plus ``requested`` and ``not_permitted``
    (a list of "step: reason").
    """
    failures: list[str] = []
    if options.policy == "auto":
        for why in (_fifo(options.priority), _lock_memory(), _timer_slack()):
            if why is not None:
                failures.append(why)
    if options.cpu is not None and (why := _pin_cpu(options.cpu)) is not None:
        failures.append(why)
    if failures:
        log(
            f"{who}: real-time scheduling: not permitted: {'; '.join(failures)}; running at "
            f"normal priority ({what_it_needs(who, failures)})"
        )
    return {
        "requested": _requested(options),
        **scheduling_state(),
        "spin_us": options.spin * 1e6,
        "scope": options.scope,
        "not_permitted": failures,
    }


def what_it_needs(who: str, failures: list[str]) -> str:
    """How to get what ``failures`` lists, for the end of the one "not permitted" line:
    a cgroup without a real-time budget (Docker: cgroup v1, cpu_rt_runtime 0) needs
    one; else the capabilities or limits (docs/guide/live-runs.md "Real time",
    docs/decisions/0006-realtime-budgets.md)."""
    from wavebed.split.realtime.budget import rt_budget_share

    fifo = any(f.startswith("SCHED_FIFO") for f in failures)
    if fifo and has_capability(CAP_SYS_NICE) and rt_budget_share() == 0:
        role = who.upper() if who in ("robot", "controller", "netem") else "<ROLE>"
        return (
            "its cgroup has no real-time budget, cpu.rt_runtime_us = 0: in Docker start it "
            f"with docker/run.sh, or give WAVEBED_RT_{role}_US (docker/rt-budget.sh --env)"
        )
    needs = []
    if fifo:
        needs.append("CAP_SYS_NICE or an RLIMIT_RTPRIO (ulimit -r) >= 1")
    if any(f.startswith("mlockall") for f in failures):
        needs.append("CAP_IPC_LOCK or an unlimited RLIMIT_MEMLOCK (ulimit -l)")
    return "it needs " + " and ".join(needs) if needs else 'see docs/guide/live-runs.md "Real time"'


def raise_this_thread(step: int = 1) -> int | None:
    """The calling thread (only) ``step`` SCHED_FIFO priorities higher, if it runs
    SCHED_FIFO; the priority it has now (None: not SCHED_FIFO, or not permitted).

    Linux applies sched_setscheduler(0, ...) to the calling thread alone, so
    threads started before keep theirs (and threads started later inherit it).
    """
    if not hasattr(os, "sched_getscheduler") or os.sched_getscheduler(0) != os.SCHED_FIFO:
        return None
    priority = min(
        os.sched_getparam(0).sched_priority + step, os.sched_get_priority_max(os.SCHED_FIFO)
    )
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError:  # RLIMIT_RTPRIO below it, without CAP_SYS_NICE
        return None
    return priority


def keep_fifo_for_this_thread_only() -> int:
    """Every other thread of this process that runs SCHED_FIFO back to SCHED_OTHER
    (``--rt-scope loop``); how many."""
    return _threads_to_normal(skip=threading.get_native_id())


def end_realtime() -> int:
    """Every thread of this process back to SCHED_OTHER, once a side's loop is over:
    its final save and the merge must not hold the cores against what still runs in
    real time (the proxy forwarding the packets in flight, or the other side's last
    ticks). Measured before: the proxy forwarded the last packets up to 16 ms after
    their due time, held off both cores by the two sides' saves at FIFO 21."""
    return _threads_to_normal(skip=None)


def _threads_to_normal(skip: int | None) -> int:
    """Each SCHED_FIFO thread but ``skip`` to SCHED_OTHER; how many. A thread that
    ended meanwhile is skipped."""
    moved = 0
    for task in Path("/proc/self/task").iterdir():
        tid = int(task.name)
        try:
            if tid != skip and os.sched_getscheduler(tid) == os.SCHED_FIFO:
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
                moved += 1
        except OSError:  # gone, or not ours to change
            continue
    return moved


def loop_scheduling(options: RealtimeOptions, raise_by: int) -> None:
    """A real-time loop's own thread: ``raise_by`` FIFO steps up, and with scope
    ``loop`` the only FIFO thread of the process."""
    if options.policy != "auto":
        return
    if raise_by:
        raise_this_thread(raise_by)
    if options.scope == "loop" and os.sched_getscheduler(0) == os.SCHED_FIFO:
        keep_fifo_for_this_thread_only()


def scheduling_state() -> dict[str, Any]:
    """What this thread has now: policy, priority, memory lock, timer slack, CPUs,
    and its cgroup's real-time budget (None: none; wavebed.split.realtime.budget)."""
    state: dict[str, Any] = {"policy": "unknown", "priority": 0}
    if hasattr(os, "sched_getscheduler"):
        names = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO"}
        names |= {os.SCHED_RR: "SCHED_RR", os.SCHED_BATCH: "SCHED_BATCH"}
        state["policy"] = names.get(os.sched_getscheduler(0), "other")
        state["priority"] = os.sched_getparam(0).sched_priority
    state["memory_locked_kib"] = status_kib("VmLck")
    state["rt_budget_share"] = rt_budget_share()  # cgroup v1's FIFO time per period
    state["timer_slack_ns"] = prctl(PR_GET_TIMERSLACK)
    if hasattr(os, "sched_getaffinity"):
        state["cpus"] = sorted(os.sched_getaffinity(0))
    return state


def _requested(options: RealtimeOptions) -> str:
    if options.policy == "off":
        return "off"
    cpu = "" if options.cpu is None else f", cpu {options.cpu}"
    locking = "mlockall (current, future on fault)"
    return f"SCHED_FIFO {options.priority}, {locking}, timer slack {TIMER_SLACK_NS} ns{cpu}"


def _fifo(requested: int) -> str | None:
    """SCHED_FIFO at the requested priority, or the highest RLIMIT_RTPRIO allows."""
    if not hasattr(os, "sched_setscheduler"):
        return "SCHED_FIFO: not supported on this system"
    top = os.sched_get_priority_max(os.SCHED_FIFO)
    priority = min(max(requested, 1), top)
    if not has_capability(CAP_SYS_NICE):
        soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
        if soft == 0:
            return "SCHED_FIFO: RLIMIT_RTPRIO is 0 and no CAP_SYS_NICE"
        if soft != resource.RLIM_INFINITY:
            priority = min(priority, soft)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as err:
        return f"SCHED_FIFO {priority}: {err.strerror}"
    return None


def _lock_memory() -> str | None:
    soft, _ = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    if soft != resource.RLIM_INFINITY and not has_capability(CAP_IPC_LOCK):
        return f"mlockall: RLIMIT_MEMLOCK is {soft // 1024} KiB and no CAP_IPC_LOCK"
    libc = c_library()
    if libc is None:
        return "mlockall: no C library"
    if libc.mlockall(MCL_CURRENT) != 0:
        return f"mlockall: {os.strerror(ctypes.get_errno())}"
    if libc.mlockall(MCL_FUTURE | MCL_ONFAULT) != 0:  # Linux >= 4.4
        return f"mlockall(MCL_FUTURE|MCL_ONFAULT): {os.strerror(ctypes.get_errno())}"
    return None


def _timer_slack() -> str | None:
    libc = c_library()
    if libc is None or libc.prctl(PR_SET_TIMERSLACK, TIMER_SLACK_NS, 0, 0, 0) != 0:
        return "timer slack: prctl(PR_SET_TIMERSLACK) failed"
    return None


def _pin_cpu(cpu: int) -> str | None:
    if not hasattr(os, "sched_setaffinity"):
        return f"cpu {cpu}: affinity not supported on this system"
    try:
        os.sched_setaffinity(0, {cpu})
    except (OSError, ValueError) as err:
        allowed = sorted(os.sched_getaffinity(0))
        return f"cpu {cpu}: {getattr(err, 'strerror', None) or err} (allowed: {allowed})"
    return None


def parse_cpus(text: str) -> dict[str, int]:
    """``wavebed run --cpus R,C,N``: the CPU of robot, controller and netem."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 3 or not all(p.isdigit() for p in parts):
        raise ValueError(f"--cpus wants three CPU numbers ROBOT,CONTROLLER,NETEM, not {text!r}")
    return dict(zip(("robot", "controller", "netem"), map(int, parts), strict=True))
