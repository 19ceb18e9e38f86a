"""The Zenoh session config and opening, errors as one line (docs/ARCHITECTURE.md "Sessions and the
wire").

Split from :mod:`wavebed.transport.zenoh_transport` (whose module doc says
what the settings buy): :func:`zenoh_config` builds the config, a json5 file
first; :func:`open_session` opens it, an endpoint in use or malformed, or a
config file that is missing or not json5, raising
:class:`~wavebed.transport.base.TransportSetupError` with one line that says
what to change.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path

import zenoh

from wavebed.transport.base import TransportSetupError

# A peer that connects before the other listens retries after 50 ms, then every
# 100 ms, not Zenoh's default 1 s (the three nodes of `wavebed run` start at once:
# docs/decisions/0003-forked-nodes.md); doubling to 1 s made a side that missed the proxy's first
# 350 ms wait until 750 ms: the nodes' phase took 0.48 s or 0.84-0.92 s, bimodal.
CONNECT_RETRY = '{"period_init_ms": 50, "period_max_ms": 100, "period_increase_factor": 2}'


def zenoh_config(
    endpoints_listen: Sequence[str],
    endpoints_connect: Sequence[str],
    config_file: str | Path | None = None,
    low_latency: bool = True,
    mode: str = "peer",
) -> zenoh.Config:
    """The session config: the json5 file (if any) first, then our settings.

    ``mode``: ``peer`` (nodes reaching each other directly), ``client`` (a node
    that talks only to the router it connects to) or ``router`` (``wavebed
    router``, docs/ARCHITECTURE.md "Beyond one machine"). Each of our settings (mode,
    listen/connect endpoints, multicast scouting off, a connect retry every 50 ms at first and, if
    ``low_latency``, lowlatency on with QoS off) is applied unless the file
    sets that key to something other than Zenoh's default; the file wins
    there, so TLS, authentication, access control and even other endpoints
    need no code. (A file cannot be told apart from the
    default when it sets a default value, hence the explicit ``low_latency``
    switch: False keeps Zenoh's or the file's transport settings.)
    """
    try:
        config = zenoh.Config.from_file(str(config_file)) if config_file else zenoh.Config()
    except zenoh.ZError as err:
        raise TransportSetupError(f"Zenoh config {config_file}: {zenoh_message(err)}") from None
    default = zenoh.Config()

    def file_sets(*keys: str) -> bool:
        return config_file is not None and any(
            config.get_json(k) != default.get_json(k) for k in keys
        )

    ours = {
        "mode": json.dumps(mode),
        "listen/endpoints": json.dumps(list(endpoints_listen)),
        "connect/endpoints": json.dumps(list(endpoints_connect)),
        "scouting/multicast/enabled": "false",
        "connect/retry": CONNECT_RETRY,
        # open() returns once our own endpoints are connected, not after waiting up to
        # Zenoh's scouting delay (0.5 s) for the peers gossip tells of: a node needs
        # only the proxy it connects to (1 start-up in 4 took 0.5 s longer,
        # docs/decisions/0003-forked-nodes.md)
        "open/return_conditions/connect_scouted": "false",
    }
    for k, value in ours.items():
        if not file_sets(k):
            try:
                config.insert_json5(k, value)
            except zenoh.ZError as err:
                raise TransportSetupError(f"Zenoh {k}: {zenoh_message(err)}") from None
    latency_keys = ("transport/unicast/lowlatency", "transport/unicast/qos/enabled")
    if low_latency and not file_sets(*latency_keys):
        config.insert_json5("transport/unicast/qos/enabled", "false")
        config.insert_json5("transport/unicast/lowlatency", "true")
    return config


def open_session(config: zenoh.Config, endpoints: Sequence[str] = ()) -> zenoh.Session:
    """``zenoh.open``, its errors as one-line TransportSetupError (naming ``endpoints``)."""
    try:
        return zenoh.open(config)
    except zenoh.ZError as err:
        text = zenoh_message(err)
        in_use = re.search(r"bound to (\S+?):? \[.*Address already in use", text)
        if in_use:
            taken = in_use.group(1)
            raise TransportSetupError(
                f"{taken}: the port is in use (another wavebed netem?); listen on a free one "
                f"with --listen, e.g. --listen {_next_port(taken)}, and give the robot and the "
                "controller the same --connect"
            ) from None
        where = f" on {', '.join(endpoints)}" if endpoints else ""
        raise TransportSetupError(f"cannot open the Zenoh session{where}: {text}") from None


def _next_port(endpoint: str) -> str:
    """``tcp/127.0.0.1:7447`` → ``tcp/127.0.0.1:7448`` (a suggestion)."""
    host, colon, port = endpoint.rpartition(":")
    return f"{host}:{int(port) + 1}" if colon and port.isdigit() else "tcp/127.0.0.1:7448"


def zenoh_message(err: Exception) -> str:
    """A Zenoh error on one line, without its Rust source locations."""
    text = re.sub(r" at /\S+?\.rs:\d+\.?", "", str(err))
    json5 = re.search(r'msg: "(.*?)"', text)  # Json5Err(Message { msg: "...", location: ... })
    return " ".join((json5.group(1) if json5 else text).split())
