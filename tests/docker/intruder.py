"""An intruder for the Docker tests: it tries to put frames on a run's inputs.

Run inside the wavebed image (``python3 /intruder.py ...``), placed by the
test on some network with some (or no) credentials. It opens a Zenoh session
to the ``--connect`` endpoints it is given, in client mode by default (a peer
routes its clients' publications to its other peers: the way in, if the
proxy let it), then until the file ``--until`` exists (the run's summary;
at most ``--seconds``) publishes, every few ms, on ``wavebed/<run>/robot/in`` and
``wavebed/<run>/controller/in``: frames a receiver would reject (unsealed,
another wire version, a wrong length, NaN) and well-formed ones that would
move the robot off its trajectory (the right channel and width, the newest
send tick, already released) sealed under a key of its own, since it has not
the run's (wire version 3: every message carries a MAC). It prints one JSON
line: the Zenoh ids of the peers and routers it reached, how many messages it
published, and how many times it tried to open a session.
"""

from __future__ import annotations

import argparse
import json
import secrets
import struct
import sys
import time
from pathlib import Path

import numpy as np
import zenoh

from wavebed.split.protocol import wire
from wavebed.split.protocol.seal import MacKey, Sealer, Sender

ROBOT_IN_WIDTH = 3  # z1 of the 3-joint Omni
CONTROLLER_IN_WIDTH = 6  # v1 and q, position feedback


def frames(run: str, channel: wire.Channel, width: int) -> list[bytes]:
    """Messages for one inbox: four malformed, then one a receiver would use if it
    were sealed with the run key (this one is sealed with the intruder's)."""

    def frame(value: float) -> wire.Frame:
        return wire.Frame(
            channel=channel,
            session=1,  # a guess: the session id is random
            seq=1 << 40,
            send_tick=1 << 40,  # newer than anything the proxy sends: it would win
            release_tick=0,  # released from the first tick on
            payload=np.full(width, value),
        )

    good = wire.encode(frame(0.5))
    version = bytearray(good)
    version[2] = 1  # what a version 1 node sent
    length = bytearray(good)
    length[8:12] = struct.pack("<I", width + 1)
    nan = bytearray(good)
    nan[wire.HEADER_SIZE : wire.HEADER_SIZE + 8] = struct.pack("<d", float("nan"))
    route = f"wavebed/{run}/{'robot' if channel == wire.Channel.ROBOT_IN else 'controller'}/in"
    sealer = Sealer(MacKey(secrets.token_bytes(32)), Sender.NETEM, 1)
    return [good, bytes(version), bytes(length), bytes(nan), sealer.seal(route, good)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--connect", action="append", default=[])
    parser.add_argument("--zenoh-config", help="json5: TLS and credentials, if it has any")
    parser.add_argument("--mode", choices=("client", "peer"), default="client")
    parser.add_argument("--run", required=True)
    parser.add_argument("--seconds", type=float, default=120.0, help="at most this long")
    parser.add_argument("--until", type=Path, help="stop once this file exists")
    args = parser.parse_args()
    inboxes = {
        f"wavebed/{args.run}/robot/in": frames(args.run, wire.Channel.ROBOT_IN, ROBOT_IN_WIDTH),
        f"wavebed/{args.run}/controller/in": frames(
            args.run, wire.Channel.CONTROLLER_IN, CONTROLLER_IN_WIDTH
        ),
    }
    config = zenoh.Config.from_file(args.zenoh_config) if args.zenoh_config else zenoh.Config()
    config.insert_json5("mode", json.dumps(args.mode))
    config.insert_json5("connect/endpoints", json.dumps(args.connect))
    config.insert_json5("listen/endpoints", "[]")
    config.insert_json5("scouting/multicast/enabled", "false")
    published = attempts = 0
    peers: set[str] = set()
    end = time.monotonic() + args.seconds

    def going() -> bool:
        return time.monotonic() < end and not (args.until and args.until.exists())

    while going():
        attempts += 1
        try:  # a client fails at once when it cannot get in: try again until the end
            session = zenoh.open(config)
        except zenoh.ZError:
            time.sleep(0.5)
            continue
        print("intruder: connected", file=sys.stderr, flush=True)
        with session:
            publishers = {key: session.declare_publisher(key) for key in inboxes}
            while going():
                for key, messages in inboxes.items():
                    for data in messages:
                        publishers[key].put(data)
                        published += 1
                info = session.info
                peers |= {str(z) for z in [*info.peers_zid(), *info.routers_zid()]}
                time.sleep(0.005)
    report = {"peers": sorted(peers), "published": published, "attempts": attempts}
    print(json.dumps(report), flush=True)


if __name__ == "__main__":
    main()
