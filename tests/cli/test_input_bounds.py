"""Inputs a user found accepted, hung on or ignored: each refused at once, in one line.

The scenario and every file it names (traces, reference CSVs, URDFs) and the files
options name (Zenoh configs, key files) are read bounded: a device, a FIFO, a binary
or a huge file is refused, never read (``wavebed sim /dev/zero`` grew by 10 GB in 12 s).
Keys the chosen kind ignores, empty per-joint lists, sweeps too big to run and option
values that cannot work with the scenario are refused naming the key or option.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import OMNI_URDF, ROOT
from wavebed.cli.commands import main

BASE = """\
name = "bounds"
t_end = 0.5
[controller]
qd = [0.1, 0.1, 0.1]
"""
FIG9 = str(ROOT / "scenarios" / "paper_fig9.toml")


def refused(capfd, *argv: str) -> str:
    """The one line of a refused command (exit 2), without its ``wavebed: error:``."""
    capfd.readouterr()
    assert main(list(argv)) == 2, argv
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and err.startswith("wavebed: error: "), err
    return err.removeprefix("wavebed: error: ").strip()


@pytest.fixture()
def base(tmp_path) -> Path:
    path = tmp_path / "base.toml"
    path.write_text(BASE)
    return path


@pytest.mark.parametrize("command", ["sim", "check"])
def test_a_device_as_scenario_is_refused_at_once_not_read(command, tmp_path):
    began = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "wavebed", command, "/dev/zero"],
        capture_output=True, text=True, timeout=60, cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 2 and time.perf_counter() - began < 30
    assert done.stderr == (
        "wavebed: error: /dev/zero: not a usable scenario file: not a regular file "
        "(a device, pipe or socket)\n"
    )


def test_a_fifo_binary_or_huge_scenario_file_is_refused_in_one_line(capfd, tmp_path):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)  # opening it to read would wait for a writer forever
    assert "not a regular file" in refused(capfd, "check", str(fifo))
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b'name = "x"\n\0\0')
    assert "not a text file (it holds NUL bytes)" in refused(capfd, "check", str(binary))
    huge = tmp_path / "huge.toml"
    huge.write_text("# " + "x" * (2 << 20) + "\n")
    text = refused(capfd, "check", str(huge))
    assert text.startswith(f"{huge}: not a usable scenario file: 2,097,155 bytes, above")


@pytest.mark.parametrize(
    ("sets", "key"),
    [
        (['delay.T1.kind="trace"', 'delay.T1.file="{}"'], "delay.T1.file"),
        (['reference.kind="csv"', 'reference.file="{}"'], "reference.file"),
    ],
)
def test_a_named_csv_that_is_a_device_fifo_or_binary_is_refused_naming_its_key(
    capfd, base, tmp_path, sets, key
):
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"0,0.1\n\xff\xfe\0")
    for path, why in (("/dev/zero", "not a regular file"), (fifo, "not a regular file")):
        overrides = [f"--set={s.format(path)}" for s in sets]
        assert refused(capfd, "check", str(base), *overrides).startswith(f"{key} {path}: {why}")
    overrides = [f"--set={s.format(binary)}" for s in sets]
    assert (
        refused(capfd, "check", str(base), *overrides)
        == f"{key} {binary}: not a text file (it holds NUL bytes)"
    )


def test_a_delay_trace_out_of_order_names_its_key_and_file(capfd, base, tmp_path):
    trace = tmp_path / "t.csv"
    trace.write_text("0,0.1\n0.2,0.1\n0.1,0.1\n")
    sets = ['--set=delay.T1.kind="trace"', f'--set=delay.T1.file="{trace}"']
    text = refused(capfd, "check", str(base), *sets)
    assert text == f"delay.T1.file {trace}: times must increase strictly"


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('<mass value="0.1"/>', '<mass value="nan"/>', "<mass value='nan'>: expected a finite"),
        ('<mass value="0.1"/>', '<mass value="-1"/>', "link 'turret': mass -1 kg; a mass is >= 0"),
        ('ixx="1.0e-3"', 'ixx="-5"', "link 'turret': inertia not positive semi-definite"),
        ('effort="0.35"', 'effort="-0.35"', "limit effort -0.35; it is >= 0"),
    ],
)
def test_a_urdf_with_non_physical_numbers_is_refused_naming_the_link(
    capfd, base, tmp_path, old, new, message
):
    # urdfdom read a nan mass as 0 and said so only on the process's stderr
    text = OMNI_URDF.read_text()
    assert old in text
    urdf = tmp_path / "bad.urdf"
    urdf.write_text(text.replace(old, new, 1))
    line = refused(capfd, "check", str(base), f'--set=robot.urdf="{urdf}"')
    assert line.startswith(f"robot.urdf {urdf}: ") and message in line


def test_a_urdf_that_is_a_device_is_refused(capfd, base):
    assert refused(capfd, "check", str(base), '--set=robot.urdf="/dev/zero"') == (
        "robot.urdf: '/dev/zero' is not a regular file"
    )


def test_a_key_the_chosen_delay_kind_ignores_is_refused_naming_the_kind(capfd):
    # delay.T1.value = 0.3 ran with paper38's delay, the value ignored
    assert refused(capfd, "check", FIG9, "--set=delay.T1.value=0.3") == (
        "delay.T1.value: not used by delay.T1.kind = 'paper38', which uses no other key; "
        "kind = 'constant' uses it (a value the run would ignore)"
    )
    assert main(["check", FIG9, '--set=delay.T1.kind="constant"', "--set=delay.T1.value=0.3"]) == 0


def test_changing_a_kind_drops_the_keys_the_file_wrote_for_the_old_one(capfd):
    # tracking_sine writes frequency for its sinusoid: a step does not use it
    assert main(["check", "tracking_sine", '--set=reference.kind="step"']) == 0
    text = refused(
        capfd,
        "check",
        "tracking_sine",
        '--set=reference.kind="step"',
        "--set=reference.frequency=1",
    )
    assert text.startswith("reference.frequency: not used by reference.kind = 'step'")


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("controller.K1=[]", "controller.K1: must be a number or one per joint, not []"),
        (
            "reference.amplitude=[]",
            "reference.amplitude: must be a number or one per joint, not []",
        ),
        ("robot.paper36.forearm=0.1", 'robot.paper36: used by gravity_compensation = "paper36"'),
        (".=nan", "--set '.=nan': a key is names joined by single dots"),
    ],
)
def test_an_empty_list_or_an_unused_table_is_refused(capfd, item, message):
    # controller.K1 = [] ran with K1 = 0 (while K1 = 0 itself is refused)
    assert refused(capfd, "check", FIG9, f"--set={item}").startswith(message)


@pytest.mark.parametrize("dt", ["1e-9", "5e-324"])
def test_an_absurd_dt_is_refused_before_any_tick_is_counted(capfd, dt):
    began = time.perf_counter()  # dt = 1e-9: check scanned 2e10 ticks; 5e-324: OverflowError
    text = refused(capfd, "check", FIG9, f"--set=dt={dt}")
    assert text.startswith("t_end, dt: t_end / dt = ") and time.perf_counter() - began < 10


@pytest.mark.parametrize(
    ("grid", "seeds", "message"),
    [
        ("controller.K2=0.1:0.5:1000000", "1", "1,000,000 values, above a sweep's bound of 10,000"),
        ("controller.K2=0.1:0.5:100", "1000", "100 points x 1000 seed(s) = 100,000 runs"),
        ("t_end=1,2000000", "1", "ticks in all (t_end/dt x robot.substeps), above"),
    ],
)
def test_a_sweep_too_big_is_refused_before_it_starts(capfd, tmp_path, grid, seeds, message):
    # the 10^6-point grid was silent for 300 s, without a folder or progress
    began = time.perf_counter()
    out = tmp_path / "sweep"
    argv = ["sweep", FIG9, f"--grid={grid}", f"--seeds={seeds}", "--out", str(out), "--quiet"]
    assert message in refused(capfd, *argv)
    assert time.perf_counter() - began < 20 and not out.exists()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--mode", "realtime", "--spin", "0.0009"], "--spin 0.0009: above a quarter of the"),
        (["--mode", "realtime", "--margin", "0.1"], "--margin 0.1: above the scenario's smallest"),
        (["--mode", "realtime", "--set", "dt=1e-5"], "--mode realtime: the scenario's dt = 1e-05"),
        (["--rerun-every", "10"], "--rerun-every 10: has no effect without --rerun"),
        (["--rerun", "save", "--rerun-every", "100000"], "--rerun-every 100000: above the run's"),
        (["--cpus", "0,0,4096"], "--cpus (netem): CPU 4096 is not one this process may use"),
        (["--peer-timeout", "1e9"], "--peer-timeout 1e+09: above 86400 s"),
        (["--key-file", "/dev/zero"], "--key-file /dev/zero: not a regular file"),
    ],
)
def test_an_option_that_cannot_work_with_the_scenario_is_refused(capfd, tmp_path, options, message):
    # --spin 0.0009 at dt = 1 ms ran with 0 packets received and was called finished
    argv = ["run", FIG9, "--set", "t_end=1", "--out", str(tmp_path / "o"), *options]
    assert refused(capfd, *argv).startswith(message)
    assert not any((tmp_path / "o").glob("*.log"))  # nothing was started


def test_rtcheck_refuses_a_measurement_it_cannot_make(capfd):
    assert refused(capfd, "rtcheck", "--dt", "1e-9").startswith("--dt 1e-09: below the")
    assert refused(capfd, "rtcheck", "--seconds", "inf").startswith("argument --seconds:")
    assert refused(capfd, "rtcheck", "--seconds", "1e9").startswith("--seconds 1e+09: at most")


def test_an_output_that_is_a_file_or_a_folder_where_a_file_goes_is_refused(capfd, tmp_path):
    # export --out FILE raised FileExistsError (a traceback); rtcheck --json DIR too
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    for argv in (["export", str(tmp_path), "--format", "csv"], ["merge", str(tmp_path)]):
        text = refused(capfd, *argv, "--out", str(a_file))
        assert text.startswith(f"argument --out: {a_file}: not a directory")
    text = refused(capfd, "rtcheck", "--json", str(tmp_path), "--seconds", "0.01")
    assert text.startswith(f"argument --json: '{tmp_path}': a folder, not a file to write")
