"""The order in which the suite's files go to the workers, and the stored durations behind it."""

from pathlib import Path
from types import SimpleNamespace

import file_order
import pytest

TESTS = Path(__file__).resolve().parents[1]


def items(*nodeids):
    return [SimpleNamespace(nodeid=n) for n in nodeids]


def test_files_in_decreasing_stored_time_and_each_file_whole_in_its_order():
    run = items("tests/a.py::one", "tests/b.py::one", "tests/a.py::two", "tests/c.py::x[1]",
                "tests/c.py::x[2]")
    seconds = {"tests/a.py::one": 1.0, "tests/a.py::two": 2.0, "tests/b.py::one": 5.0,
               "tests/c.py::x[1]": 0.5, "tests/c.py::x[2]": 0.5}
    ordered = [i.nodeid for i in file_order.longest_files_first(run, seconds)]
    assert ordered == ["tests/b.py::one", "tests/a.py::one", "tests/a.py::two",
                       "tests/c.py::x[1]", "tests/c.py::x[2]"]


def test_only_the_selected_tests_count_and_an_unknown_test_counts_as_the_median():
    seconds = {"tests/a.py::slow": 100.0, "tests/a.py::quick": 1.0, "tests/b.py::one": 3.0}
    # Without its slow test (deselected by -m), a.py is the shorter file.
    assert [i.nodeid for i in file_order.longest_files_first(
        items("tests/a.py::quick", "tests/b.py::one"), seconds)] == [
        "tests/b.py::one", "tests/a.py::quick"]
    # A new test of c.py counts 3 s (the median), two of them 6 s: c.py goes first.
    assert file_order.longest_files_first(
        items("tests/b.py::one", "tests/c.py::new", "tests/c.py::newer"), seconds)[0].nodeid \
        == "tests/c.py::new"


def test_every_test_file_has_stored_durations():
    stored = {nodeid.split("::", 1)[0] for nodeid in file_order.read_durations()}
    files = {p.relative_to(TESTS.parent).as_posix() for p in TESTS.rglob("test_*.py")}
    missing = sorted(files - stored)
    if missing:
        pytest.fail(f"{len(missing)} test files have no stored durations ({', '.join(missing)}): "
                    "regenerate tests/durations.json with `ros_ws/test.sh --store-durations` on a "
                    "quiet machine", pytrace=False)


@pytest.mark.parametrize("text, needle", [
    ("{not json", "not a durations file"),
    ('{"about": "no seconds"}', "not a durations file"),
    ('{"seconds": [1, 2]}', "'seconds' must map"),
    ('{"seconds": {"tests/a.py::t": -1}}', "'seconds' must map"),
    ('{"seconds": {"tests/a.py::t": "slow"}}', "'seconds' must map"),
])
def test_a_damaged_durations_file_is_named_with_what_is_wrong(tmp_path, text, needle):
    path = tmp_path / "durations.json"
    path.write_text(text)
    with pytest.raises(file_order.DurationsError) as raised:
        file_order.read_durations(path)
    assert str(path) in str(raised.value) and needle in str(raised.value)


def test_a_damaged_durations_file_stops_the_run_with_one_line(tmp_path):
    """Through pytest itself: a usage error naming the file, no traceback, exit 4."""
    import shutil
    import subprocess
    import sys

    tests = tmp_path / "tests"
    tests.mkdir()
    for name in ("conftest.py", "file_order.py", "waiting.py"):
        shutil.copy(TESTS / name, tests / name)
    (tests / "durations.json").write_text("{broken")
    (tests / "test_one.py").write_text("def test_one():\n    pass\n")
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           str(tests)], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 4, done.stdout + done.stderr
    assert "durations.json: not a durations file" in done.stderr
    assert "Traceback" not in done.stderr + done.stdout


def test_durations_that_cannot_be_stored_are_one_line_and_the_file_unchanged(tmp_path):
    """--store-durations where it cannot write (here: a file-size limit of 0, which binds root
    too, as a full disk would): the tests' own result, then one line naming the file and why,
    exit 4; the stored file as it was and no partial file left."""
    import resource
    import shutil
    import signal
    import subprocess
    import sys

    tests = tmp_path / "tests"
    tests.mkdir()
    for name in ("conftest.py", "file_order.py", "waiting.py"):
        shutil.copy(TESTS / name, tests / name)
    stored = '{"about": "", "seconds": {"tests/test_one.py::test_one": 1.0}}\n'
    (tests / "durations.json").write_text(stored)
    (tests / "test_one.py").write_text("def test_one():\n    pass\n")

    def no_file_growth():
        # A write past the limit is then EFBIG ("File too large"), not the signal's kill.
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0))

    # Output captured in memory (pytest's default is a temporary file, which the limit stops).
    done = subprocess.run([sys.executable, "-B", "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "--capture=sys", "--store-durations", str(tests)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120, preexec_fn=no_file_growth)
    assert done.returncode == 4, done.stdout + done.stderr
    assert "1 passed" in done.stdout
    lines = [line for line in done.stderr.splitlines() if "durations.json" in line]
    assert lines == [f"ERROR: {tests / 'durations.json'}: cannot store the durations "
                     "(File too large); the stored file is unchanged"], done.stderr
    assert "Traceback" not in done.stderr + done.stdout
    assert (tests / "durations.json").read_text() == stored
    assert [p.name for p in tests.iterdir() if p.name.endswith(".partial")] == []


def test_stored_durations_merge_this_runs_and_drop_removed_files(tmp_path, monkeypatch):
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "test_kept.py").write_text("")
    path = tmp_path / "durations.json"
    path.write_text('{"about": "", "seconds": {"tests/test_kept.py::test_a": 1.0, '
                    '"tests/test_gone.py::test_b": 2.0}}\n')
    monkeypatch.setattr(file_order, "MEASURED", {"tests/test_kept.py::test_c": 0.12345})
    file_order.store_durations(tmp_path, path)
    assert file_order.read_durations(path) == {"tests/test_kept.py::test_a": 1.0,
                                               "tests/test_kept.py::test_c": 0.123}
