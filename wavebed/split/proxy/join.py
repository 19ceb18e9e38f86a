"""The proxy's admission: one robot and one controller, with its scenario (docs/ARCHITECTURE.md
"Sessions and the wire").

Port: ``on_hello(opened, hello)`` → the replies (role, handshake body) to
publish on that role's inbox. The proxy has a random session id from its
start; a side becomes a *member* when its HELLO carries that id (it has seen
the proxy's READY and bound to it, :mod:`wavebed.split.side.join`). A HELLO is
refused (REFUSE, one line, also said by the proxy and kept in ``netem.json``)
when

- its role already has another member (exit code 1: one robot and one
  controller per session; the running pair is not disturbed: a refused side
  never gets START, and its frames are not a member's, so they are rejected),
- its scenario differs from the proxy's (exit code 2; the reason names the
  differing keys, :func:`wavebed.split.protocol.handshake.mismatch_reason`).

A HELLO bound to another proxy's session is ignored (that proxy's side).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from wavebed.split.protocol.handshake import (
    REFUSED_DUPLICATE,
    REFUSED_MISMATCH,
    encode_message,
    fingerprint,
    hex_id,
    mismatch_reason,
)
from wavebed.split.protocol.rejects import FrameRejected, Reason
from wavebed.split.protocol.seal import SENDER_OF_ROLE, Opened
from wavebed.split.session import clock_offset
from wavebed.split.session.keys import ROLES

Reply = tuple[str, bytes]  # (role whose inbox it goes to, handshake body)


class Admission:
    """Who is in the session; ``members[role]`` is the instance id of its one side."""

    def __init__(self, run: str, canonical: dict[str, Any], session: int, log: Callable):
        self.run, self.canonical, self.session, self.log = run, canonical, session, log
        self.members: dict[str, int] = {}
        self.zids: dict[str, str] = {}  # role → the member's transport peer id
        self.clock_stamps: dict[str, tuple[float, float] | None] = {}  # (t1, t2), last HELLO
        self.refused: list[str] = []
        self._refused: set[int] = set()
        self._foreign: set[str] = set()
        self.started = False

    @property
    def complete(self) -> bool:
        return set(self.members) == set(ROLES)

    def on_hello(self, opened: Opened, hello: dict[str, Any]) -> list[Reply]:
        """The replies to one authentic HELLO (FrameRejected if it is not a side's)."""
        role, instance = hello["role"], opened.instance
        if role not in ROLES or SENDER_OF_ROLE[role] != opened.sender:
            raise FrameRejected(Reason.HANDSHAKE, f"a hello of role {role!r} from {opened.sender}")
        member = self.members.get(role)
        if member is not None and member != instance:
            why = (
                f"a {role} has already joined session {hex_id(self.session)} of run "
                f"'{self.run}' (one {role} per session)"
            )
            return [self._refuse(role, instance, REFUSED_DUPLICATE, why)]
        theirs = hello["scenario"]
        if theirs != self.canonical or hello["fingerprint"] != fingerprint(theirs):
            why = mismatch_reason(role, self.canonical, theirs)
            return [self._refuse(role, instance, REFUSED_MISMATCH, why)]
        if hello["session"] not in ("", hex_id(self.session)):
            self._note_foreign(role, hello["session"])
            return []
        if hello["session"]:
            self._admit(role, instance, hello["zid"])
            self.clock_stamps[role] = clock_offset.proxy_receipt(hello)
        return [(role, self._ready(instance))]

    def start_message(
        self, role: str, epoch: float, horizon: int, margin: float, zid: str
    ) -> Reply:
        """START for the member of ``role`` (``zid``: the proxy's transport peer id)."""
        body = encode_message(
            "start",
            to=hex_id(self.members[role]),
            session=hex_id(self.session),
            epoch=epoch,
            horizon=horizon,
            margin=margin,
            zid=zid,
            **clock_offset.start_fields(self.clock_stamps.get(role)),
        )
        return role, body

    def _admit(self, role: str, instance: int, zid: str) -> None:
        if role not in self.members:
            self.members[role], self.zids[role] = instance, zid
            waiting = [r for r in ROLES if r not in self.members]
            rest = f", waiting for the {waiting[0]}" if waiting else ""
            self.log(f"netem: the {role} joined session {hex_id(self.session)}{rest}")

    def _ready(self, instance: int) -> bytes:
        present = {r: r in self.members for r in ROLES}
        session = hex_id(self.session)
        return encode_message("ready", to=hex_id(instance), session=session, present=present)

    def _refuse(self, role: str, instance: int, code: int, why: str) -> Reply:
        if instance not in self._refused:
            self._refused.add(instance)
            self.refused.append(f"{role} {hex_id(instance)}: {why}")
            self.log(f"netem: refused a {role}: {why}")
        body = encode_message(
            "refuse", to=hex_id(instance), session=hex_id(self.session), code=code, reason=why
        )
        return role, body

    def _note_foreign(self, role: str, session: str) -> None:
        if session not in self._foreign:
            self._foreign.add(session)
            self.log(f"netem: a {role} of this run is in another proxy's session ({session})")
