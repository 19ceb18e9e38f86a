"""A node's sending half: every body sealed for its route, then published
(docs/ARCHITECTURE.md "Sessions and the wire")."""

from __future__ import annotations

import secrets
from dataclasses import dataclass
from typing import Any

from wavebed.split.protocol.seal import TRAILER_SIZE, Kind, MacKey, Sealer, Sender


def new_instance_id() -> int:
    """A random non-zero u64: a side process's id, or a proxy's session id."""
    return secrets.randbits(64) or 1


@dataclass
class Postman:
    """A node's sending half: every body sealed for its route, then published."""

    transport: Any
    sealer: Sealer

    @classmethod
    def of(cls, transport, key: MacKey, sender: Sender, instance: int) -> Postman:
        return cls(transport, Sealer(key, sender, instance))

    def send(self, route: str, body: bytes, kind: Kind = Kind.FRAMES, to: Any = None) -> None:
        """Seal and publish; ``to``: the source address of the message this answers
        (a UDP proxy sends there; Zenoh publishes on ``route`` whatever ``to`` is)."""
        sealed = self.sealer.seal(route, body, kind)
        send_to = getattr(self.transport, "send_to", None)
        if to is not None and send_to is not None:
            send_to(route, sealed, to)
        else:
            self.transport.publish(route, sealed)

    @property
    def room(self) -> int:
        """The largest body one message can carry, bytes."""
        return int(self.transport.max_message) - TRAILER_SIZE
