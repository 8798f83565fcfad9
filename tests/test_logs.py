"""Run logs on disk (biped_adrc.core.logs): MCAP and NPZ round trips, a killed run, bad files."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import Writer

import biped_adrc
from biped_adrc.core import loop
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.logs import FLUSH_TICKS, FLUSH_TICKS_PACED, open_log, open_writer, schemas
from biped_adrc.core.logs.runlog import RunLog
from biped_adrc.core.transport import LinkLost
from biped_adrc.run.scenario import Scenario, build

FORMATS = ("mcap", "npz")


def _exp(**over):
    return build(Scenario.load(None, {"duration": 0.3, **over}))


def _assert_same_arrays(read: RunLog, log: RunLog, rows: int | None = None):
    rows = log.size if rows is None else rows
    assert set(read.arrays) == set(log.arrays)
    for key in log.arrays:
        a, b = read[key], log[key][:rows]
        assert a.dtype == b.dtype and a.shape == b.shape, key
        # bit for bit: NaN where NaN, -0.0 where -0.0
        assert np.array_equal(a.view(np.uint8), np.ascontiguousarray(b).view(np.uint8)), key


@pytest.fixture
def cli_cmd():
    exe = shutil.which("biped-adrc")
    return [exe] if exe else [sys.executable, "-m", "biped_adrc.apps.cli"]


@pytest.mark.parametrize("fmt", FORMATS)
def test_cli_simulate_log_round_trips_arrays_meta_and_events(cli_cmd, tmp_path, fmt):
    path = tmp_path / f"run.{fmt}"
    done = subprocess.run([*cli_cmd, "simulate", "--duration", "0.3", "--seed", "7", "--quiet", "--log", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    read = open_log(path)
    log = loop.run(_exp(seed=7))
    _assert_same_arrays(read, log)
    assert read.size == 61 and read.meta["complete"] is True and read.meta["status"] == "completed"
    assert {k: v for k, v in read.meta.items() if k not in ("complete", "status")} == log.meta
    meta = read.meta
    assert meta["seed"] == 7 and meta["version"] == biped_adrc.__version__
    assert meta["gains"]["observer"]["H"] == log.meta["gains"]["observer"]["H"]          # the gains it declares
    assert np.shape(meta["gains"]["observer"]["L"]) == (7, 3) and meta["gains"]["observer"]["poles"][0] == [-150.0] * 5
    assert meta["gains"]["controller"]["K"] == [[400.0, 40.0]] * 7
    assert meta["scenario"]["controller"]["name"] == "adrc"
    assert read.events == log.events == []
    assert read.counters[-1]["frames_sent"] == 61


def test_npz_of_a_finished_run_is_plain_numpy(tmp_path):
    log = loop.run(_exp(), log_path=tmp_path / "run.npz")
    with np.load(tmp_path / "run.npz") as z:      # no allow_pickle: plain arrays and strings
        assert np.array_equal(z["q_hat"], log["q_hat"])
        assert z["tip_forces"].shape == (log.size, 2, 3)
        assert json.loads(str(z["meta"]))["coordinates"][:3] == ["x0", "y0", "alpha"]
        assert json.loads(str(z["events"])) == []


def test_mcap_is_readable_by_the_mcap_library_with_json_schemas(tmp_path):
    path = tmp_path / "run.mcap"
    log = loop.run(_exp(), log_path=path)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: c for c in summary.channels.values()}
        assert set(topics) == {*schemas.TICK_TOPICS, schemas.EVENTS_TOPIC, schemas.COUNTERS_TOPIC}
        for channel in topics.values():
            schema = summary.schemas[channel.schema_id]
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            assert json.loads(schema.data)["type"] == "object"
        q_hat = [json.loads(m.data)["q"] for _, _, m in reader.iter_messages(topics=["/estimate"])]
        stamps = [m.log_time for _, _, m in reader.iter_messages(topics=["/measurement"])]
        names = [m.name for m in reader.iter_metadata()]
    assert np.array_equal(np.array(q_hat), log["q_hat"])
    assert stamps == [round(t * 1e9) for t in log["t"]]
    assert names == ["biped_adrc.run", "biped_adrc.end"]


def test_every_runlog_array_has_an_mcap_topic_field():
    carried = {key for _, fields in schemas.TICK_TOPICS.values() for key in fields.values()} | {"t"}
    assert carried == set(RunLog(1, 7, 7, 2, {}).arrays)


@pytest.mark.parametrize("fmt", FORMATS)
def test_nan_infinities_and_signed_zero_survive(tmp_path, fmt):
    log = loop.run(_exp(duration=0.05))
    special = np.array([np.nan, np.inf, -np.inf, -0.0, 5e-324, 1.7976931348623157e308, 1 / 3])
    log.arrays["u_cmd"][: log.size, :] = np.resize(special, (log.size, log.arrays["u_cmd"].shape[1]))
    log.arrays["flags"][3] = 1
    log.event(0.01, "nan_measurement", "coordinates [3] held; NaN and Infinity in a detail stay text")
    log.save(tmp_path / f"special.{fmt}")
    read = open_log(tmp_path / f"special.{fmt}")
    _assert_same_arrays(read, log)
    assert read.events == log.events


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_safe_stop_mid_run_closes_a_complete_log(tmp_path, fmt):
    exp = _exp(duration=1.0)
    real_read, count = exp.transport.read, {"k": 0}

    def read_then_lose_link():
        count["k"] += 1
        if count["k"] > 150:
            raise LinkLost("no reply from the robot")
        return real_read()

    exp.transport.read = read_then_lose_link
    log = loop.run(exp, log_path=tmp_path / f"stop.{fmt}")
    read = open_log(tmp_path / f"stop.{fmt}")
    assert read.size == log.size == 150
    _assert_same_arrays(read, log)
    assert read.meta["complete"] and read.meta["status"] == "safe_stop"
    assert [e["kind"] for e in read.events] == ["safe_stop"]


@pytest.mark.parametrize("fmt", FORMATS)
def test_an_exception_in_the_run_is_logged_as_aborted(tmp_path, fmt):
    def progress(fraction):
        if fraction >= 0.45:                       # told at tick 100 of 201: 0.4975
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        loop.run(_exp(duration=1.0), progress=progress, log_path=tmp_path / f"abort.{fmt}")
    read = open_log(tmp_path / f"abort.{fmt}")
    assert read.meta["complete"] and read.meta["status"] == "aborted"
    assert read.size == 101                        # progress is told every 50 ticks, after tick 100's row
    assert read.events[-1]["kind"] == "aborted" and "KeyboardInterrupt" in read.events[-1]["detail"]


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_killed_run_leaves_a_readable_prefix(cli_cmd, tmp_path, fmt):
    path = tmp_path / f"killed.{fmt}"
    proc = subprocess.Popen([*cli_cmd, "simulate", "--duration", "200", "--quiet", "--log", str(path)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    seen = 0
    deadline = time.monotonic() + 60
    try:
        while seen < 3 * FLUSH_TICKS and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
            try:
                seen = open_log(path).size
            except ConfigError:
                pass                               # not created yet, or read during a write
        assert proc.poll() is None, proc.stderr.read().decode()
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    assert seen >= 3 * FLUSH_TICKS
    read = open_log(path)
    assert read.size >= seen and read.size % FLUSH_TICKS == 0
    assert read.meta["complete"] is False and read.meta["status"] == "incomplete"
    assert read.events[-1]["kind"] == "incomplete"
    # the prefix is exactly the start of the same run
    reference = loop.run(build(Scenario.load(None, {"duration": (read.size - 1) * 0.005})))
    _assert_same_arrays(read, reference, rows=read.size)
    if fmt == "mcap":   # mcap's streaming reader yields every message, then says the file has no end
        stamps = []
        with open(path, "rb") as f, pytest.raises(EndOfFile):
            for _, channel, message in NonSeekingReader(f).iter_messages(log_time_order=False):
                if channel.topic == "/estimate":
                    stamps.append(message.log_time)
        assert len(stamps) == read.size


def _finished(tmp_path, fmt) -> bytes:
    path = tmp_path / f"whole.{fmt}"
    loop.run(_exp(), log_path=path)
    return path.read_bytes()


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("keep", [0.5, 0.9, -3])
def test_truncated_finished_log_is_a_one_line_error_naming_the_file(tmp_path, fmt, keep):
    data = _finished(tmp_path, fmt)
    cut = tmp_path / f"cut.{fmt}"
    cut.write_bytes(data[: int(len(data) * keep) if keep > 0 else keep])
    with pytest.raises(ConfigError) as err:
        open_log(cut)
    message = str(err.value)
    assert message.startswith(f"{cut}: truncated") and "\n" not in message


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_flush_cut_by_a_kill_is_dropped_and_said(tmp_path, fmt):
    """What a kill inside a flush's write leaves: whole earlier flushes, then a cut tail."""
    log = loop.run(_exp(duration=1.0))
    path = tmp_path / f"unfinished.{fmt}"
    writer = open_writer(path, log.meta, log.columns)
    writer.write({k: v[:100] for k, v in log.arrays.items()}, [], None)
    first = path.read_bytes()
    writer.write({k: v[100:200] for k, v in log.arrays.items()}, [{"t": 0.6, "kind": "x", "detail": ""}], None)
    writer.abandon()
    data = path.read_bytes()
    for content, rows, dropped in ((first, 100, False), (data[:(len(first) + len(data)) // 2], 100, True),
                                   (data, 200, False)):
        path.write_bytes(content)
        read = open_log(path)
        assert read.size == rows and read.meta["complete"] is False
        _assert_same_arrays(read, log, rows=rows)
        assert (read.meta["dropped_bytes"] > 0) is dropped
        assert ("bytes, a flush cut while being written, were dropped" in read.events[-1]["detail"]) is dropped
        assert [e["kind"] for e in read.events] == ["incomplete"] if rows == 100 else ["x", "incomplete"]
    path.write_bytes(data[:40])
    with pytest.raises(ConfigError, match=f"^{path}: truncated"):
        open_log(path)


def test_damaged_mcap_chunk_is_an_error(tmp_path):
    data = bytearray(_finished(tmp_path, "mcap"))
    data[len(data) // 2] ^= 0xFF                  # inside the data of a chunk: its CRC no longer matches
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(ConfigError, match=f"^{bad}: damaged MCAP log"):
        open_log(bad)


def _png(path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(1, 1))
    fig.savefig(path, format="png")
    plt.close(fig)


def _mcap_without_run(path):
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        w.finish()


@pytest.mark.parametrize("name, make, says", [
    ("empty.mcap", lambda p: p.write_bytes(b""), "empty file"),
    ("figure.mcap", _png, "this is a PNG image"),
    ("notes.npz", lambda p: p.write_text("t,q\n0,1\n"), "this is a text file"),
    ("array.npz", lambda p: np.save(open(p, "wb"), np.zeros(3)), "this is a single .npy array"),
    ("other.npz", lambda p: np.savez(p, x=np.zeros(3)), "an NPZ archive but not a run log"),
    ("other.mcap", _mcap_without_run, "an MCAP file but not a run log"),
    ("missing.mcap", lambda p: None, "log file not found"),
])
def test_foreign_file_is_a_one_line_error_naming_the_file(tmp_path, name, make, says):
    path = tmp_path / name
    make(path)
    with pytest.raises(ConfigError) as err:
        open_log(path)
    message = str(err.value)
    assert message.startswith(f"{path}: ") and says in message and "\n" not in message


def test_format_is_read_from_content_not_name(tmp_path):
    log = loop.run(_exp(duration=0.05), log_path=tmp_path / "run.npz")
    os.replace(tmp_path / "run.npz", tmp_path / "run.mcap")
    _assert_same_arrays(open_log(tmp_path / "run.mcap"), log)


@pytest.mark.parametrize("name", ["run.csv", "run", "run.MCAP.bak"])
def test_unknown_extension_lists_the_allowed_ones(tmp_path, name):
    with pytest.raises(ConfigError, match=r"allowed: \.mcap, \.npz$"):
        open_writer(tmp_path / name, {}, {})
    assert not (tmp_path / name).exists()


def test_compare_writes_one_log_per_run(cli_cmd, tmp_path):
    done = subprocess.run([*cli_cmd, "compare", "--duration", "0.1", "--quiet", "--log", str(tmp_path / "logs")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    files = sorted(p.name for p in (tmp_path / "logs").iterdir())
    assert files == ["gpi+adrc.mcap", "hosm+adrc.mcap", "st+adrc.mcap", "st+pid.mcap"]
    read = open_log(tmp_path / "logs" / "st+pid.mcap")
    assert read.meta["plugins"]["controller"] == "pid" and read.size == 21
    assert set(read.meta["gains"]["controller"]) >= {"kp", "ki", "kd"}


@pytest.mark.parametrize("clock, every", [("lockstep", FLUSH_TICKS), ("realtime", FLUSH_TICKS_PACED)])
def test_hil_log_keeps_the_transport_counters(cli_cmd, tmp_path, clock, every):
    path = tmp_path / "hil.npz"
    done = subprocess.run([*cli_cmd, "hil", "--transport", "serial", "--emulate", "--clock", clock, "--duration", "0.6",
                           "--quiet", "--set", "transport.max_missed=100", "--log", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    read = open_log(path)
    assert read.meta["plugins"]["transport"] == "serial" and read.meta["complete"]
    # a sample every FLUSH_TICKS ticks (paced: FLUSH_TICKS_PACED) and one at the end
    assert len(read.counters) == read.size // every + 1
    assert read.counters[-1]["frames_sent"] >= read.size
    assert [c["t"] for c in read.counters[:-1]] == read["t"][every - 1::every].tolist()
