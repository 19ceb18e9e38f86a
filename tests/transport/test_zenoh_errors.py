"""Opening a Zenoh transport fails with one line that says what to change."""

from __future__ import annotations

import pytest

from wavebed.transport.base import TransportSetupError, free_port
from wavebed.transport.zenoh_transport import ZenohTransport


def test_an_endpoint_in_use_says_so_and_suggests_another_listen():
    # it was `zenoh.ZError: Can not create a new TCP listener ... Address already in use`
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    with ZenohTransport([endpoint]), pytest.raises(TransportSetupError) as info:
        ZenohTransport([endpoint])
    assert str(info.value) == (
        f"{endpoint}: the port is in use (another wavebed netem?); listen on a free one with "
        f"--listen, e.g. --listen tcp/127.0.0.1:{port + 1}, and give the robot and the "
        "controller the same --connect"
    )


@pytest.mark.parametrize(
    ("listen", "connect", "message"),
    [
        (["nonsense"], [], "Zenoh listen/endpoints: Endpoints must be of the form <protocol>/"),
        ([], ["bogus/host:1"], "cannot open the Zenoh session on bogus/host:1: Unicast not"),
        (["tcp/127.0.0.1:99999"], [], "cannot open the Zenoh session on tcp/127.0.0.1:99999"),
    ],
)
def test_a_malformed_endpoint_is_one_line_without_rust_locations(listen, connect, message):
    with pytest.raises(TransportSetupError) as info:
        ZenohTransport(listen, connect)
    text = str(info.value)
    assert text.startswith(message) and "\n" not in text and ".rs:" not in text


def test_a_missing_config_file_names_the_file(tmp_path):
    missing = tmp_path / "absent.json5"
    with pytest.raises(TransportSetupError) as info:
        ZenohTransport([], [], missing)
    assert str(info.value) == f"Zenoh config {missing}: No such file or directory (os error 2)"
