"""How a session ends under a node: a peer that did not join, refused it, or went silent
(the real-time liveness rule, docs/ARCHITECTURE.md "Sessions and the wire")."""

from __future__ import annotations


class PeerTimeout(RuntimeError):
    """A peer did not join, or stopped answering, within the timeout."""


class Refused(RuntimeError):
    """The proxy refused this side (``code``: the exit code to end with)."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code


LIVENESS_CHECK_S = 0.02  # real time: how often a loop checks its peers' silence
SILENCE_S = 0.45  # real time: a peer silent this long is lost if its process is gone...
STALLED_S = 2.0  # ...and, still connected (stalled, or starved by a loaded machine), this long


def transport_id(transport) -> str:
    """The transport's own peer id ("" if it has none to give)."""
    return str(getattr(transport, "peer_id", "") or "")


def peer_lost(silent: float, transport, peer: str) -> bool:
    """Real-time liveness (docs/ARCHITECTURE.md "Sessions and the wire"): a peer that sent nothing
    for ``silent`` s is lost after SILENCE_S when its transport session is gone (a killed process:
    its socket closes at once), or after STALLED_S when it is still connected or the
    transport cannot tell (UDP has no connection)."""
    if silent <= SILENCE_S:
        return False
    check = getattr(transport, "connected", None)
    if check is None:
        return silent > STALLED_S
    alive = bool(peer) and check(peer)
    return silent > STALLED_S or not alive
