"""Hostile files against every command that reads one: its promises about bad files, tried.

Mutated logs (truncations at many offsets, byte flips, corrupted record
lengths, non-regular files) against info, info --verify, analyze, replay,
mcap-recover and report; hostile CSVs against imu-import and imu-analyze.
Every case checks the promise: exit 0, or the right non-zero code with one
line on stderr and no traceback nor "(a bug"; no hang (an alarm ends a
case after CASE_TIMEOUT_S); for mcap-recover, nothing verifiable lost
(every message in a chunk that still passes its CRC, counted independently
with the mcap library, is in the output, and nothing else is); for an import
that fails, no output file.  The fast part runs the commands in this
process (``humps_sim.cli.main.main``, the console script's function, so a
traceback there is an exception escaping it); the slow part runs the real
``humps`` executable on FIFOs and measures an import's peak memory.

Seeded (random.Random(SEED)); the counts of cases tried and passed are
printed at the end of the module.
"""

import contextlib
import csv
import io
import os
import random
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "recording"))
from rec_helpers import write_small_log  # noqa: E402

SEED = 17
CASE_TIMEOUT_S = 30
COUNTS = {}


class CaseTimeout(Exception):
    pass


@pytest.fixture(scope="module", autouse=True)
def case_summary(request):
    yield
    reporter = request.config.pluginmanager.get_plugin("terminalreporter")
    lines = [f"hostile files: {group}: {c['passed']} of {c['tried']} cases kept the promise"
             for group, c in sorted(COUNTS.items())]
    total = sum(c["tried"] for c in COUNTS.values())
    passed = sum(c["passed"] for c in COUNTS.values())
    lines.append(f"hostile files: total: {passed} of {total} cases kept the promise")
    for line in lines:
        if reporter is not None:
            reporter.write_line(line)
        else:
            print(line)


def count(group: str, ok: bool) -> None:
    c = COUNTS.setdefault(group, {"tried": 0, "passed": 0})
    c["tried"] += 1
    c["passed"] += bool(ok)


def run_cli(argv, timeout_s=CASE_TIMEOUT_S):
    """(exit code, stdout, stderr) of `humps ARGV` run in this process, under an alarm."""
    from humps_sim.cli.main import main

    out, err = io.StringIO(), io.StringIO()

    def alarm(*_):
        raise CaseTimeout(f"humps {' '.join(argv)}: no answer within {timeout_s} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(timeout_s)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in argv])
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 1
            except CaseTimeout:
                raise
            except BaseException as exc:  # noqa: BLE001 - an escape is a traceback to a user
                code = "escaped"
                err.write(f"Traceback: {type(exc).__name__}: {exc}\n")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    return code, out.getvalue(), err.getvalue()


def promise(code, stderr, allowed=(0, 1)) -> str | None:
    """None if the promise holds, else what broke."""
    if code not in allowed:
        return f"exit {code!r}, allowed {allowed}"
    if "Traceback" in stderr or "(a bug" in stderr:
        return "traceback or bug report: " + stderr.strip()[:300]
    if code != 0:
        lines = [line for line in stderr.splitlines() if line.strip()]
        if len(lines) != 1:
            return f"{len(lines)} lines on stderr: {stderr.strip()[:300]}"
    return None


# -- logs ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def good_log(tmp_path_factory):
    return write_small_log(tmp_path_factory.mktemp("hostile") / "good.mcap", runs=4)


def chunk_offsets(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return sorted((c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes)


def verifiable(data: bytes, chunks) -> list:
    """(topic id, log time, payload) of every message in a chunk (at the original's offset)
    that still passes its CRC in ``data``: what recovery must keep (mcap's own reader)."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk

    kept = []
    for start, length in chunks:
        try:
            if data[start] != 6:
                continue
            chunk = Chunk.read(ReadDataStream(io.BytesIO(data[start + 9:start + length])))
            for record in breakup_chunk(chunk, validate_crc=True):
                if isinstance(record, Message):
                    kept.append((record.channel_id, record.log_time, record.data))
        except Exception:  # noqa: BLE001 - a chunk mcap cannot verify is not owed
            continue
    return kept


def record_openings(data: bytes) -> list[int]:
    """Offsets of the top-level records of a finished file (walking their lengths)."""
    pos, out = 8, []
    while pos + 9 <= len(data) - 8:
        out.append(pos)
        pos += 9 + int.from_bytes(data[pos + 1:pos + 9], "little")
    return out


def mutations(good: Path, tmp: Path, rng: random.Random, heavy: bool):
    """(name, path) of mutated copies of ``good``."""
    data = good.read_bytes()
    n = len(data)
    cases = []
    cuts = sorted({0, 1, 7, 8, 12, 30, n - 1, n - 8, n - 37} |
                  {rng.randrange(9, n - 1) for _ in range(40 if heavy else 12)})
    for cut in cuts:
        cases.append((f"truncated_at_{cut}", data[:cut]))
    for _ in range(40 if heavy else 12):
        at = rng.randrange(8, n)
        b = bytearray(data)
        b[at] ^= 1 << rng.randrange(8)
        cases.append((f"bit_flip_at_{at}", bytes(b)))
    openings = record_openings(data)
    for at in rng.sample(openings, min(len(openings), 16 if heavy else 8)):
        b = bytearray(data)
        b[at + 1:at + 9] = rng.choice([
            (0).to_bytes(8, "little"), (2 ** 64 - 1).to_bytes(8, "little"),
            rng.randrange(1, 4096).to_bytes(8, "little"),
            (int.from_bytes(data[at + 1:at + 9], "little") ^ (1 << rng.randrange(20)))
            .to_bytes(8, "little")])
        cases.append((f"length_of_record_at_{at}", bytes(b)))
    out = []
    for name, content in cases:
        path = tmp / f"{name}.mcap"
        path.write_bytes(content)
        out.append((name, path))
    return out


def non_regular(tmp: Path):
    """(kind, path) of a FIFO, a directory, a character device and a socket."""
    fifo = tmp / "fifo.mcap"
    if not fifo.exists():
        os.mkfifo(fifo)
    directory = tmp / "dir.mcap"
    directory.mkdir(exist_ok=True)
    sock_path = tmp / "sock.mcap"
    sock = socket.socket(socket.AF_UNIX)
    if not sock_path.exists():
        sock.bind(str(sock_path))
    return [("fifo", fifo), ("directory", directory), ("char_device", Path("/dev/zero")),
            ("socket", sock_path)], sock


LOG_COMMANDS = {
    "info": lambda log, tmp: ["info", log],
    "info --verify": lambda log, tmp: ["info", "--verify", log],
    "analyze": lambda log, tmp: ["analyze", log],
    "replay": lambda log, tmp: ["replay", log, "--wait", "0", "--quiet"],
}


def check_recover(name, path, tmp, original, chunks, failures, mutated_at):
    from humps_sim.io.mcap_reader import open_log

    fixed = tmp / f"fixed_{name}.mcap"
    fixed.unlink(missing_ok=True)
    code, _, err = run_cli(["mcap-recover", path, fixed])
    broken = promise(code, err)
    if broken is None and code == 0:
        try:
            log = open_log(fixed)
            got = [(r.topic.name, r.log_time, r.data) for r in log.records()]
            names = {cid: topic for topic, cid in original["channels"].items()}
            owed = [(names.get(cid), t, d) for cid, t, d in verifiable(path.read_bytes(),
                                                                        chunks)]
            if not set(got) <= set(original["messages"]):
                broken = "recovered a message the original does not have"
            elif not set(owed) <= set(got):
                broken = (f"lost verifiable messages: {len(set(owed) - set(got))} of "
                          f"{len(owed)}")
        except Exception as exc:  # noqa: BLE001 - an unreadable output breaks the promise
            broken = f"output unreadable: {exc}"
    elif broken is None:
        # A refusal is owed only when nothing could be verified, or the header record
        # (magic, profile 'ros2') that says what the file is was hit.
        if verifiable(path.read_bytes(), chunks) and original["header_end"] <= mutated_at:
            broken = "refused a file with verifiable messages: " + err.strip()
    if broken:
        failures.append(f"mcap-recover {name}: {broken}")
    count("mcap-recover", broken is None)


def original_contents(good):
    from humps_sim.io.mcap_reader import open_log

    log = open_log(good)
    data = good.read_bytes()
    return {"messages": [(r.topic.name, r.log_time, r.data) for r in log.records()],
            "channels": {t.name: t.channel_id for t in log.topics.values()},
            "header_end": 8 + 9 + int.from_bytes(data[9:17], "little")}


def _log_cases(good_log, tmp_path, heavy, commands):
    rng = random.Random(SEED + heavy)
    original = original_contents(good_log)
    chunks = chunk_offsets(good_log)
    failures = []
    for name, path in mutations(good_log, tmp_path, rng, heavy):
        for command in commands:
            code, _, err = run_cli(LOG_COMMANDS[command](path, tmp_path))
            broken = promise(code, err)
            if broken:
                failures.append(f"{command} {name}: {broken}")
            count(command, broken is None)
        check_recover(name, path, tmp_path, original, chunks, failures,
                      int(name.rsplit("_", 1)[1]))
    return failures


def test_mutated_logs_against_every_log_command(good_log, tmp_path, ros_env, monkeypatch):
    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    failures = _log_cases(good_log, tmp_path, heavy=False, commands=list(LOG_COMMANDS))
    assert not failures, "\n".join(failures)


@pytest.mark.slow
def test_more_mutated_logs_and_report(good_log, tmp_path, ros_env, monkeypatch):
    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    failures = _log_cases(good_log, tmp_path, heavy=True, commands=["info --verify",
                                                                    "analyze", "replay"])
    rng = random.Random(SEED)
    for name, path in rng.sample(mutations(good_log, tmp_path, rng, False), 6):
        code, _, err = run_cli(["report", path, "--out", tmp_path / f"report_{name}"])
        broken = promise(code, err)
        if broken:
            failures.append(f"report {name}: {broken}")
        count("report", broken is None)
    assert not failures, "\n".join(failures)


def test_non_regular_files_never_hang(good_log, tmp_path, ros_env, monkeypatch):
    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    paths, sock = non_regular(tmp_path)
    good_csv = _write(tmp_path / "good.csv", "time_s,az_mps2\n" + "".join(
        f"{i / 100:.2f},9.81\n" for i in range(100)))
    failures = []
    try:
        for kind, path in paths:
            commands = [LOG_COMMANDS[c](path, tmp_path) for c in LOG_COMMANDS] + [
                ["mcap-recover", path, tmp_path / "out.mcap"],
                ["mcap-recover", good_log, path],               # as the output
                ["imu-import", good_csv, "--out", path],         # as the output
                ["report", path, "--out", tmp_path / "rep"],
                ["imu-import", path, "--out", tmp_path / "imu.mcap"],
                ["imu-import", path.with_suffix(".csv") if kind == "fifo" else path,
                 "--out", tmp_path / "imu.mcap"],
                ["imu-analyze", path],
                ["imu-play", path, "--wait", "0"],
            ]
            if kind == "fifo":
                os.mkfifo(path.with_suffix(".csv")) if not path.with_suffix(".csv").exists() \
                    else None
            for argv in commands:
                if kind == "directory" and argv[0] == "report":
                    continue  # a folder is a report source (and says what it lacks)
                try:
                    code, _, err = run_cli(argv, timeout_s=20)
                    broken = promise(code, err, allowed=(1,))
                except CaseTimeout as exc:
                    broken = f"hang: {exc}"
                if broken:
                    failures.append(f"{kind}: humps {' '.join(map(str, argv))}: {broken}")
                count(f"non-regular ({argv[0]})", broken is None)
    finally:
        sock.close()
    assert not failures, "\n".join(failures)


def test_replay_refuses_a_message_that_does_not_decode(tmp_path, ros_env, monkeypatch):
    from rclpy.serialization import serialize_message

    from humps_msgs.msg import RunRequest
    from humps_sim.io.mcap_writer import LogWriter

    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    path = tmp_path / "undecodable.mcap"
    writer = LogWriter(path)
    topic = writer.add_topic("/humps/run_requests", "humps_msgs/msg/RunRequest")
    t = 1_700_000_000_000_000_000
    writer.write(topic, serialize_message(RunRequest(run_id=1)), t, t)
    writer.write(topic, b"\x00\x01\x00\x00\x07", t + 5_000_000, t)   # CRC-valid, not CDR
    writer.finish()
    code, out, err = run_cli(["replay", path, "--wait", "0", "--quiet"])
    ok = (promise(code, err, allowed=(1,)) is None and "/humps/run_requests" in err
          and "0.005 s into the log" in err and "replayed" not in out)
    count("replay (undecodable message)", ok)
    assert ok, (code, out, err)


# -- CSVs ------------------------------------------------------------------------------

def _write(path: Path, content) -> Path:
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path


def hostile_csvs(tmp: Path, rng: random.Random):
    """(name, path, extra args, needles) of CSVs an import must refuse in one line."""
    good_rows = "".join(f"{i / 100:.2f},0.1,0.2,9.81\n" for i in range(200))
    head = "time_s,ax_mps2,ay_mps2,az_mps2\n"
    cases = [
        ("latin1", (head + "".join(good_rows.splitlines(True)[:40])).encode()
         + "0.50,0.1,0.2,9.81 \xb0C\n".encode("latin1"), [], ["not UTF-8", ":42:"]),
        ("long_field", head + "0.0,0.1,0.2," + "9" * 200_000 + "\n", [], [":2:"]),
        ("open_quote", head + '0.0,0.1,"0.2,9.81\n' + good_rows * 400, [], ["quote"]),
        ("epoch_ns_as_s", head + "".join(f"{1_700_000_000_000_000_000 + i * 10_000_000},"
                                         "0.1,0.2,9.81\n" for i in range(50)), [],
         ["--units ns", ":2:"]),
        ("epoch_ms_as_s", head + "".join(f"{1_700_000_000_000 + i * 10},0.1,0.2,9.81\n"
                                         for i in range(50)), [], ["--units ms"]),
        ("nul_bytes", head + "0.0,0.1\x00,0.2,9.81\n", [], [":2:"]),
        ("binary", bytes(rng.randrange(256) for _ in range(5000)), [], []),
        ("empty", "", [], ["empty"]),
        ("header_only", head, [], ["no data rows"]),
        ("ragged", head + "0.0,0.1\n", [], [":2:", "fields"]),
        ("nan_time", head + "nan,0.1,0.2,9.81\n", [], ["finite"]),
        ("inf_time", head + "inf,0.1,0.2,9.81\n", [], ["finite"]),
        ("text_value", head + "0.0,0.1,abc,9.81\n", [], [":2:", "ay_mps2"]),
        ("g_on_mps2", head + good_rows, ["--units", "g"], ["9.81", "drop 'g'", "--force"]),
        ("gravity_removed", head + "".join(f"{i / 100:.2f},0.1,0.2,0.05\n"
                                           for i in range(200)), [], ["gravity"]),
        ("huge_line", "time_s," + "a" * (2 << 20) + "\n", [], ["line over"]),
        ("no_acceleration", "time_s,foo\n0,1\n", [], ["no acceleration"]),
        ("bad_format_header", head + good_rows, ["--format", "sensor-logger"], ["time"]),
    ]
    out = []
    for name, content, extra, needles in cases:
        out.append((name, _write(tmp / f"{name}.csv", content), extra, needles))
    return out


def test_hostile_csvs_against_imu_import_and_analyze(tmp_path):
    rng = random.Random(SEED)
    failures = []
    for name, path, extra, needles in hostile_csvs(tmp_path, rng):
        out = tmp_path / f"{name}.mcap"
        code, _, err = run_cli(["imu-import", path, "--out", out, *extra])
        broken = promise(code, err, allowed=(1, 2))
        if broken is None:
            missing = [n for n in needles if n not in err]
            if missing:
                broken = f"stderr lacks {missing}: {err.strip()}"
            elif out.exists() or list(tmp_path.glob(f".{out.name}.partial*")):
                broken = "a failed import left output behind"
        if broken:
            failures.append(f"imu-import {name}: {broken}")
        count("imu-import", broken is None)
        code, _, err = run_cli(["imu-analyze", path, *extra])
        broken = promise(code, err, allowed=(1, 2))
        if broken is None and name in ("g_on_mps2", "gravity_removed"):
            # The same at-rest check as imu-import (cli.imu.gravity_verdict).
            missing = [n for n in needles + ["--force"] if n not in err]
            broken = f"stderr lacks {missing}: {err.strip()}" if missing else None
        if broken:
            failures.append(f"imu-analyze {name}: {broken}")
        count("imu-analyze", broken is None)
    # --force imports the suspicious one, with one warning line, and an existing --out
    # survives a failed import untouched.
    path = tmp_path / "g_on_mps2.csv"
    out = tmp_path / "forced.mcap"
    code, _, err = run_cli(["imu-import", path, "--out", out, "--units", "g", "--force"])
    ok = code == 0 and out.exists() and err.count("\n") == 1 and "warning" in err
    count("imu-import --force", ok)
    before = out.read_bytes()
    code, _, err = run_cli(["imu-import", tmp_path / "nan_time.csv", "--out", out])
    ok = ok and code == 2 and out.read_bytes() == before
    count("imu-import keeps an existing --out", ok)
    assert ok, err
    assert not failures, "\n".join(failures)


# -- the real executable and memory ---------------------------------------------------------

@pytest.mark.slow
def test_fifo_through_the_real_executable(tmp_path, ros_env):
    fifo = tmp_path / "log.mcap"
    os.mkfifo(fifo)
    failures = []
    for argv in (["info", fifo], ["analyze", fifo], ["replay", fifo, "--wait", "0"],
                 ["mcap-recover", fifo, tmp_path / "x.mcap"], ["imu-import", fifo, "--out",
                                                              tmp_path / "y.mcap"]):
        try:
            proc = subprocess.run(["humps", *map(str, argv)], env=ros_env, capture_output=True,
                                  text=True, timeout=60)
            broken = promise(proc.returncode, proc.stderr, allowed=(1, 2))
            if broken is None and "FIFO" not in proc.stderr:
                broken = f"does not say FIFO: {proc.stderr.strip()}"
        except subprocess.TimeoutExpired:
            broken = "hang"
        if broken:
            failures.append(f"humps {argv[0]}: {broken}")
        count("real executable on a FIFO", broken is None)
    assert not failures, "\n".join(failures)


def _peak_rss_mb(argv, env) -> float:
    """Peak RSS of the command itself: GNU time measures the exec'd program (os.wait4 on a
    child of this process would count the forked copy of pytest's memory too)."""
    proc = subprocess.run(["/usr/bin/time", "-f", "MAXRSS_KB %M", *argv], env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    line = [x for x in proc.stderr.splitlines() if x.startswith("MAXRSS_KB ")][-1]
    return int(line.split()[1]) / 1024.0


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/usr/bin/time"), reason="needs GNU time")
def test_import_memory_does_not_grow_with_the_length(tmp_path, ros_env):
    def write(path, rows):
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["time_s", "ax_mps2", "ay_mps2", "az_mps2"])
            rng = random.Random(SEED)
            for i in range(rows):
                w.writerow([f"{i / 1000:.3f}", f"{rng.gauss(0, 0.3):.4f}",
                            f"{rng.gauss(0, 0.3):.4f}", f"{9.81 + rng.gauss(0, 0.5):.4f}"])
        return path

    short = write(tmp_path / "short.csv", 20_000)
    long = write(tmp_path / "long.csv", 400_000)     # 400 s at 1 kHz
    peaks = {}
    for name, path in (("short", short), ("long", long)):
        peaks[name] = _peak_rss_mb(["humps", "imu-import", str(path), "--out",
                                    str(tmp_path / f"{name}.mcap")], ros_env)
    print(f"peak RSS of imu-import: {peaks['short']:.0f} MB for 20k rows, "
          f"{peaks['long']:.0f} MB for 400k rows")
    # The old import held ~1.4 kB per row: 380k more rows would be +500 MB.
    ok = peaks["long"] - peaks["short"] < 30
    count("imu-import memory bounded", ok)
    assert ok, peaks
