"""A side joins a session: HELLO until the proxy's START, or its REFUSE (docs/ARCHITECTURE.md
"Sessions and the wire").

The side says HELLO (its role, scenario and fingerprint,
:mod:`wavebed.split.protocol.handshake`) on its outbox every 0.1 s; over Zenoh the
first one waits (up to that period) until the proxy's subscription is known,
so it is not lost to a link still being set up (docs/decisions/0003-forked-nodes.md). The proxy
answers each with READY, addressed to the side's instance id and carrying the
proxy's session id; the side *binds* to the first session it is offered and
says HELLO again at once with that session id, which is what makes the proxy
admit it (so a second proxy of the same run name, if one is reachable, never
gets a side half-way: a side is a member of one proxy's session only; its
other offers are reported). Once both sides are members the proxy sends each
START (session id, epoch, first horizon, margin); a REFUSE (another scenario,
or a second robot/controller) ends the side with the refusal's exit code.

Every reply must open under the run key from the netem proxy
(:meth:`wavebed.split.side.inbox.SideInbox.open`); what does not is counted in
the side's ``packets_rejected``, and a join that times out says if messages
failed authentication (another key?) or came in another wire version.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from wavebed.split.protocol.handshake import decode_message, encode_message, fingerprint, hex_id
from wavebed.split.protocol.rejects import FrameRejected, Reason
from wavebed.split.protocol.seal import Kind
from wavebed.split.session import clock_offset
from wavebed.split.session.keys import ROLES, outbox
from wavebed.split.session.liveness import PeerTimeout, Refused, transport_id
from wavebed.split.session.options import NodeOptions
from wavebed.split.session.postman import Postman
from wavebed.split.side.inbox import SideInbox

HELLO_PERIOD_S = 0.1


@dataclass(frozen=True)
class Start:
    """What the proxy's START says."""

    session: int
    epoch: float  # wall-clock s of tick 0 (real time)
    horizon: int  # virtual time: every tick up to it has its input
    margin: float  # s the proxy forwards a sample before its release tick
    zid: str = ""  # the proxy's transport peer id (liveness)
    clock_offset: dict | None = None  # real time: measured at join (split/session/clock_offset.py)


@dataclass
class _Offers:
    """The session this side is bound to, and what it heard while joining."""

    bound: str = ""
    waiting_for: tuple[str, ...] = ()
    others: frozenset[str] = frozenset()


def join(
    role: str,
    canonical: dict[str, Any],
    postman: Postman,
    subscription,
    inbox: SideInbox,
    options: NodeOptions,
    log: Callable[[str], None],
) -> Start:
    """HELLO until START; Refused or PeerTimeout (after ``peer_timeout`` s) otherwise."""
    me = hex_id(postman.sealer.instance)
    offers = _Offers()
    route, print_ = outbox(options.run, role), fingerprint(canonical)

    def hello() -> None:
        body = encode_message(
            "hello",
            role=role,
            session=offers.bound,
            zid=transport_id(postman.transport),
            fingerprint=print_,
            scenario=canonical,
            t1=clock_offset.side_now(options.clock_offset),
        )
        postman.send(route, body, Kind.HANDSHAKE)

    deadline = time.monotonic() + options.peer_timeout
    said = ""
    wait_matched = getattr(postman.transport, "wait_matched", None)
    while time.monotonic() < deadline:
        if wait_matched is not None:
            wait_matched(route, HELLO_PERIOD_S)
        hello()
        next_hello = time.monotonic() + HELLO_PERIOD_S
        while (left := next_hello - time.monotonic()) > 0:
            data = subscription.recv(timeout=left)
            if data is None:
                break
            reply = _reply_to(me, inbox, data)
            if reply is None:
                continue
            was_bound = offers.bound
            start = _take_reply(reply, offers, role, log)
            if start is not None:
                return clock_offset.at_start(start, reply, options.clock_offset, log)
            if offers.bound and not was_bound:
                hello()  # bound now: tell the proxy at once
        waiting = ", ".join(offers.waiting_for) or "the netem proxy"
        if waiting != said:
            log(f"{role}: waiting for {waiting} to join run '{options.run}'")
            said = waiting
    raise PeerTimeout(_timeout_text(role, offers, inbox, options))


def _reply_to(me: str, inbox: SideInbox, data: bytes) -> dict[str, Any] | None:
    """The authentic handshake addressed to this side in ``data``, or None."""
    opened = inbox.open(data)
    if opened is None:
        return None
    if opened.kind != Kind.HANDSHAKE:
        inbox.stats.rejected.add(Reason.SESSION)  # frames of a session this side is not in
        return None
    try:
        reply = decode_message(opened.body)
    except FrameRejected as err:
        inbox.stats.rejected.add(err.reason)
        return None
    if reply.get("to") != me:
        return None  # for another side of this role (a second robot, say)
    if reply.get("session", hex_id(opened.instance)) != hex_id(opened.instance):
        inbox.stats.rejected.add(Reason.SESSION)
        return None
    return reply


def _take_reply(
    reply: dict[str, Any], offers: _Offers, role: str, log: Callable[[str], None]
) -> Start | None:
    session = reply.get("session", "")
    if offers.bound and session != offers.bound:
        if session not in offers.others:
            offers.others |= {session}
            log(
                f"{role}: another netem proxy (session {session}) answers for this run; "
                f"staying with session {offers.bound}"
            )
        return None
    if reply["type"] == "refuse":
        raise Refused(f"{role}: refused by the netem proxy: {reply['reason']}", reply["code"])
    if reply["type"] == "ready":
        present = reply["present"]
        offers.bound = offers.bound or session
        offers.waiting_for = tuple(r for r in ROLES if r != role and not present.get(r))
    elif reply["type"] == "start":
        epoch, margin = float(reply["epoch"]), float(reply["margin"])
        return Start(int(session, 16), epoch, reply["horizon"], margin, reply["zid"])
    return None


def _timeout_text(role: str, offers: _Offers, inbox: SideInbox, options: NodeOptions) -> str:
    who = ", ".join(offers.waiting_for) or f"the netem proxy (at {', '.join(options.connect)})"
    text = f"{who} did not join run '{options.run}' within {options.peer_timeout:g} s"
    rejected = inbox.stats.rejected
    if rejected["mac"]:
        text += (
            f"; {rejected['mac']} messages on its inbox failed authentication "
            "(a proxy with another key? --key-file)"
        )
    if rejected["version"]:
        text += f"; {rejected['version']} messages of another wire version"
    return text
