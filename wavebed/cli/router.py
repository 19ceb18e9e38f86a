"""``wavebed router``: a Zenoh router that the nodes of live runs join as clients
(docs/ARCHITECTURE.md "Beyond one machine").

wavebed router [--listen ENDPOINT ...] [--zenoh-config FILE] [--quiet]

Robot, controller and netem proxy started with ``--router ENDPOINT`` open
Zenoh sessions in client mode connected only to this router, so no node needs
a route to another: across hosts (or Docker networks) only the router's port
must be reachable. The router forwards Zenoh messages and nothing else: the
session handshake, the MAC on every message and the merge are the nodes'
and unchanged. It uses the nodes' transport settings (low latency, no QoS,
no multicast scouting; ``wavebed.transport.zenoh_transport.zenoh_config``),
which a Zenoh link needs on both of its ends. Any ``zenohd`` with those
settings serves as well. It runs until Ctrl-C or SIGTERM (exit 0).
"""

from __future__ import annotations

import argparse
import logging
import time

from wavebed.cli import checks
from wavebed.split.session.options import DEFAULT_ENDPOINT

log = logging.getLogger(__name__)


def add_command(sub) -> None:
    """Add ``router`` to the ``wavebed`` parser."""
    router = sub.add_parser(
        "router",
        help="run a Zenoh router that robot, controller and netem join with --router",
        description="Run a Zenoh router (a session in router mode) until Ctrl-C or SIGTERM. "
        "Start the nodes with --router ENDPOINT (this router's address, as they reach it): "
        "they then talk only to it, never to each other directly.",
    )
    router.add_argument(
        "--listen",
        action="append",
        default=[],
        type=checks.endpoint,
        help=f"endpoint to listen on, repeatable (default {DEFAULT_ENDPOINT}; "
        "tcp/0.0.0.0:7447 for other hosts)",
    )
    router.add_argument(
        "--zenoh-config",
        type=checks.existing_file,
        help="a Zenoh json5 config file applied first (TLS, auth, ACL)",
    )
    router.add_argument("--quiet", action="store_true", help="print nothing but errors")


def main(args: argparse.Namespace) -> int:
    from wavebed.transport.zenoh_transport import open_session, zenoh_config

    listen = tuple(args.listen) or (DEFAULT_ENDPOINT,)
    config = zenoh_config(listen, (), args.zenoh_config, mode="router")
    session = open_session(config, listen)
    try:
        if not args.quiet:
            log.info(
                "wavebed router %s: listening on %s; Ctrl-C to stop",
                session.info.zid(),
                ", ".join(listen),
            )
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (wavebed.core.stops)
        return 0
    finally:
        session.close()
