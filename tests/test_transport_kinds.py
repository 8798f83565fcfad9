"""Transports by kind, from the registry (framework/run/transports.py): the commands that run
a simulator refuse a device and the reverse, each in one line, and the transport flags of
hil and bench --transport set the chosen device's [transport] keys of their names."""

from __future__ import annotations

import pytest
from test_cli_usability import one_line

from biped_adrc.core.errors import ConfigError
from biped_adrc.core.transport import DEVICE, SIMULATOR
from biped_adrc.run import transports


def test_the_kinds_come_from_the_registry():
    assert {"sim"} <= set(transports.names_of(SIMULATOR)) and {"can", "serial"} <= set(transports.names_of(DEVICE))
    assert not set(transports.names_of(SIMULATOR)) & set(transports.names_of(DEVICE))


@pytest.mark.parametrize("argv, command", [
    (["simulate", "--set", "transport.name=serial"], "simulate"),
    (["compare", "--set", "transport.name=can"], "compare"),
    (["tune", "--check", "--set", "transport.name=can"], "tune --check"),
    (["gait", "check", "planar_walk", "--set", "transport.name=can"], "gait check"),
])
def test_a_device_where_a_simulator_runs_is_one_line(cli, argv, command):
    one_line(cli(*argv), "[transport] name: ", "is a device; ", f"{command} runs a simulator (", "sim",
             "'biped-adrc hil'")


@pytest.mark.parametrize("argv, command", [
    (["hil", "--transport", "sim"], "hil"),
    (["bench", "--transport", "sim"], "bench --transport"),
    (["hil", "--transport", "can", "--emulate", "--set", "transport.name=sim"], "hil"),
])
def test_a_simulator_where_a_device_runs_is_one_line(cli, argv, command):
    one_line(cli(*argv, "--duration", "0.05"), "'sim' is a simulator; ", f"{command} runs a device (", "can", "serial",
             "'biped-adrc simulate'")


def test_a_sweep_over_a_device_is_refused_before_it_runs(cli, tmp_path):
    (tmp_path / "s.toml").write_text('runs = ["gpi+adrc"]\n[axes]\n"transport.name" = {list = ["sim", "can"]}\n')
    one_line(cli("sweep", "s.toml", "--out", "out"), "s.toml: [axes] transport.name: 'can' is a device")
    assert not (tmp_path / "out").exists()


def test_an_unknown_transport_lists_the_ones_of_the_kind(cli):
    err = one_line(cli("hil", "--transport", "nope"), "--transport: unknown transport 'nope'; hil runs a device: ")
    assert "sim" not in err.split("device: ")[1].split(", ")


def test_a_flag_the_device_has_no_key_for_is_one_line(cli):
    one_line(cli("hil", "--transport", "can", "--emulate", "--port", "/dev/ttyACM0"),
             "--port: transport 'can' has no key 'port'; its keys: interface, channel")
    one_line(cli("bench", "--transport", "serial", "--buses", "2"), "--buses: transport 'serial' has no key 'channel'")


def test_the_flags_are_the_devices_keys_and_a_bare_emulate_its_first_emulator():
    over = transports.flag_overrides
    assert over("serial", "hil", [("--emulate", "emulate", True), ("--baud", "baud", 115200), ("--port", "port", None)]) \
        == {"transport.emulate": "python", "transport.baud": 115200}
    assert over("serial", "hil", [("--emulate", "emulate", "simavr")]) == {"transport.emulate": "simavr"}
    assert over("can", "hil", [("--emulate", "emulate", True), ("--channel", "channel", "can0")]) == \
        {"transport.emulate": True, "transport.channel": "can0"}
    with pytest.raises(ConfigError, match="--port: needs a value"):
        over("serial", "hil", [("--port", "port", True)])


def test_the_help_and_the_listing_name_the_kinds(cli):
    assert "a transport of kind 'device'" in " ".join(cli("hil", "--help").stdout.split())
    listing = cli("plugins").stdout
    assert "sim          simulator" in listing and "can          device" in listing
