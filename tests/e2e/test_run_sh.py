"""ros_ws/run.sh end to end with a reduced study, as a user runs it."""

import csv
import json
import subprocess

import pytest
from processes import processes_in


@pytest.mark.slow
def test_run_sh_quick_study(quick_study_run, ros_env):
    out, proc = quick_study_run
    assert "humps pipeline ready" in proc.stdout
    assert "Optimisation of the hump length" in proc.stdout
    assert "generation 3/3" in proc.stderr, "progress is printed while it works"
    study = json.loads((out / "study.json").read_text())
    assert set(study["circular_vs_half_sine"]) == {"3.5", "4.5"}
    entry = study["optimisation"]["half_sine"]
    assert 3.0 <= entry["optimum_length_m"] <= 4.5
    assert entry["objective_after"] <= entry["objective_before"]
    assert isinstance(entry["on_bound"], bool)
    assert study["relative_maximum"]["half_sine"]["az_relative_maximum_kmh"] is not None
    with (out / "optimisation.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert rows[0]["shape"] == "half_sine"
    assert float(rows[0]["optimum_length_m"]) == entry["optimum_length_m"]
    assert (out / "logs" / "road.log").is_file()
    # The study's log holds every run the optimiser requested, each complete,
    # and recomputing it offline gives the metrics the study used.
    assert f"log of every run: {out / 'study.mcap'}" in proc.stdout
    analyzed = subprocess.run(["humps", "analyze", str(out / "study.mcap"), "--json"],
                              env=ros_env, capture_output=True, text=True, timeout=300)
    assert analyzed.returncode == 0, analyzed.stderr
    log = json.loads(analyzed.stdout)
    summary = log["runs_summary"]
    assert summary["runs"] == summary["exact"] >= entry["ga"]["runs"] + entry["sweep"]["runs"]
    info = json.loads(subprocess.run(["humps", "info", str(out / "study.mcap"), "--json"],
                                     env=ros_env, capture_output=True, text=True,
                                     timeout=60).stdout)
    counts = {t["name"].rsplit("/", 1)[1]: t["count"] for t in info["topics"]}
    assert counts["run_requests"] == counts["comfort_metrics"] == summary["runs"]
    # Nothing of this run's pipeline is left running (its namespace is in the
    # ready line; other pipelines on the machine are not ours to check).
    import re

    namespace = re.search(r"namespace (/humps_run_\d+)", proc.stdout).group(1)
    assert processes_in(namespace) == []


def test_run_sh_help(repo_root):
    proc = subprocess.run([str(repo_root / "ros_ws" / "run.sh"), "--help"], capture_output=True,
                          text=True, timeout=30)
    assert proc.returncode == 0 and "--quick" in proc.stdout and "--shape" in proc.stdout
