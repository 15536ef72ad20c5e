"""``humps compare``: designs against a street, in process and through the pipeline.

In process: the command's text, JSON and CSV against each other and against
``humps evaluate`` (the same core), the verdicts against their own rows, the
recommendation against the rule (most goals met, ties to the larger least
margin), the plot, bad input.  Through the pipeline (slow): the pipeline's
vehicle goes through the optimiser's EvaluateDesign and gives the in-process
numbers exactly; the other vehicles run in the command's process and say so.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import subprocess

import pytest

from humps_optimiser.core.compare import Street, compare, recommendation_text
from humps_optimiser.core.objectives import FleetMember, ObjectiveSpec
from humps_sim.cli.main import main as humps_main

FLEET = "bmw_e90:car,city_bus:bus"
PRESETS = "us_14ft,uk_round_top,us_22ft_table"
ASKED = ["10", "20", "50"]


def run(*args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = humps_main([str(a) for a in args])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def compared():
    """The same comparison as JSON, text and CSV (the runs are cached by nothing: three
    evaluations of 2 vehicles x 3 designs x 5 speeds, about 3 s)."""
    base = ["compare", "--fleet", FLEET, "--preset", PRESETS, "--speeds-kmh", ",".join(ASKED)]
    code, out, err = run(*base, "--json")
    assert code == 0, err
    data = json.loads(out)
    code, text, err = run(*base)
    assert code == 0, err
    code, table, err = run(*base, "--csv")
    assert code == 0, err
    return data, text, list(csv.DictReader(io.StringIO(table)))


def test_the_limit_and_its_band_are_simulated_and_named(compared):
    data, text, _ = compared
    assert data["speeds_simulated_kmh"] == [10, 20, 30, 40, 50]
    assert data["street"]["speed_limit_kmh"] == 30 and data["street"]["band_kmh"] == 10
    first = text.splitlines()[0]
    assert first.startswith("street: limit 30 km/h, band 10 km/h; metric iso_awz (ISO 2631-1")
    assert first.endswith("speeds simulated 10, 20, 30, 40, 50 km/h")
    # One table per vehicle, each naming its role and thresholds.
    assert "bmw_e90 (car): comfortable <= 0.8 m/s^2 at or below 30 km/h, uncomfortable >= " \
           "1.25 from 40 km/h; unilateral tyre, evaluated in this process" in text
    # A real vehicle runs on the tyre that may leave the road (the vehicles' rule), and says so.
    assert {v["vehicle"]: v["tyre"] for v in data["vehicles"]}["bmw_e90"] == "unilateral"
    assert "city_bus (bus): comfortable <= 0.63 m/s^2 at or below 30 km/h, need not be " \
           "slowed" in text


def test_values_are_humps_evaluate_s(compared):
    data, _, _ = compared
    for v in data["vehicles"]:
        for r in v["designs"]:
            code, out, err = run("evaluate", "--preset", r["design"], "--vehicle", v["vehicle"],
                                 "--speeds-kmh", "30,40", "--json")
            assert code == 0, err
            at30, at40 = (row["iso_awz_wk_head"] for row in json.loads(out)["per_speed"])
            assert r["value_at_limit"] == at30 and r["value_at_limit_plus_band"] == at40


def test_each_verdict_is_its_own_row_s(compared):
    data, _, _ = compared
    for v in data["vehicles"]:
        for r in v["designs"]:
            values = [p["value"] for p in r["per_speed"] if p["speed_kmh"] <= 30]
            calm_to_limit = any(a <= 10 and b >= 30 for a, b in r["comfortable_kmh"])
            assert r["comfort_goal_met"] == (max(values) <= v["comfort_threshold"])
            assert r["comfort_goal_met"] == calm_to_limit
            frm = r["uncomfortable_from_kmh"]
            if v["slowed"]:
                above = [p["value"] for p in r["per_speed"] if p["speed_kmh"] >= 40]
                assert r["discomfort_goal_met"] == (min(above) >= 1.25)
                assert r["discomfort_goal_met"] == (frm is not None and frm <= 40)
            else:
                assert r["discomfort_goal_met"] is None
            if r["goal_met"]:
                assert frm is None or frm > 30


def test_the_recommendation_meets_the_most_goals_with_the_largest_margin(compared):
    data, text, _ = compared
    goals = {}
    for v in data["vehicles"]:
        for r in v["designs"]:
            met, of, margins = goals.get(r["design"], (0, 0, []))
            met += int(r["comfort_goal_met"]) + int(bool(r["discomfort_goal_met"]))
            of += 1 + int(v["slowed"])
            margins = margins + [m for m in (r["comfort_margin"], r["discomfort_margin"])
                                 if m is not None]
            goals[r["design"]] = (met, of, margins)
    best = max(goals, key=lambda d: (goals[d][0], min(goals[d][2])))
    assert data["recommendation"]["design"] == best
    assert data["recommendation"]["goals_met"] == goals[best][0]
    assert data["recommendation"]["goals"] == goals[best][1] == 3   # car 2, bus 1
    assert [r["design"] for r in data["ranking"]][0] == best
    assert text.strip().splitlines()[-1] == data["recommendation_text"]
    assert data["recommendation_text"].startswith(f"recommendation: {best}")


def test_csv_is_the_json(compared):
    data, _, rows = compared
    assert len(rows) == 2 * 3
    by = {(r["vehicle"], r["design"]): r for r in rows}
    for v in data["vehicles"]:
        for r in v["designs"]:
            row = by[(v["vehicle"], r["design"])]
            assert float(row["value_at_limit"]) == r["value_at_limit"]
            assert row["comfort_goal"] == ("met" if r["comfort_goal_met"] else "missed")
            assert row["recommended"] == str(r["design"] == data["recommendation"]["design"])
            assert row["speeds_simulated_kmh"] == "10;20;30;40;50"
            assert row["metric"] == "iso_awz" and row["evaluated_by"] == "process"


def test_ties_go_to_the_larger_least_margin():
    spec = ObjectiveSpec("goal", "iso_awz", fleet=(FleetMember("a", "car"),
                                                   FleetMember("b", "bus")))
    street = Street(spec)
    speeds = [10, 20, 30, 40, 50]
    curves = {
        "a": {"tight": (speeds, [0.3, 0.5, 0.79, 1.26, 1.5]),
              "roomy": (speeds, [0.2, 0.4, 0.6, 1.6, 1.9]),
              "soft": (speeds, [0.2, 0.3, 0.4, 0.5, 0.6])},
        "b": {"tight": (speeds, [0.2, 0.3, 0.5, 0.9, 1.0]),
              "roomy": (speeds, [0.2, 0.3, 0.4, 1.0, 1.2]),
              "soft": (speeds, [0.1, 0.2, 0.3, 0.4, 0.5])},
    }
    result = compare(street, curves)
    assert [(r.design, r.goals_met, r.goals) for r in result.ranking] == [
        ("roomy", 3, 3), ("tight", 3, 3), ("soft", 2, 3)]
    assert result.ranking[0].least_margin == pytest.approx(0.2)   # 0.8 - 0.6 for a
    assert recommendation_text(result).startswith("recommendation: roomy, every goal met")


def test_plot_draws_every_vehicle(tmp_path):
    path = tmp_path / "street.png"
    code, out, err = run("compare", "--vehicle", "bmw_e90", "--preset", "us_14ft",
                         "--speeds-kmh", "20,50", "--plot", path)
    assert code == 0, err
    assert out.strip().endswith(f"plot: {path}")
    data = path.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 10_000


def test_a_design_of_your_own_and_the_default_designs():
    code, out, err = run("compare", "--shape", "circular", "--length", "5", "--height", "0.07",
                         "--name", "mine", "--preset", "us_14ft", "--speeds-kmh", "20,50",
                         "--json")
    assert code == 0, err
    names = [r["design"] for r in json.loads(out)["vehicles"][0]["designs"]]
    assert names == ["us_14ft", "mine"]


@pytest.mark.parametrize("args, needle", [
    (["--speed-limit-kmh", "0"], "--speed-limit-kmh"),
    (["--preset", "bogus"], "preset"),
    (["--fleet", "bmw_e90:plane"], "fleet role of bmw_e90"),
    (["--fleet", "nosuchcar:car"], "vehicle"),
    (["--height", "0.05"], "with --shape and --length"),
    (["--shape", "circular", "--length", "4", "--height", "80"], "did you mean 0.08?"),
    (["--vehicle", "bmw_e90", "--fleet", "city_bus:bus"], "not allowed with"),
])
def test_bad_input_is_one_line_and_exit_2(args, needle, ros_env):
    proc = subprocess.run(["humps", "compare", "--speeds-kmh", "20", *args],
                          capture_output=True, text=True, timeout=120, env=ros_env)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr


# -- through the pipeline ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def pipeline(launch_pipeline):
    return launch_pipeline()


@pytest.mark.slow
def test_through_the_pipeline_the_numbers_are_the_in_process_ones(pipeline, ros_env):
    _, namespace = pipeline
    args = ["compare", "--fleet", "paper:car,city_bus:bus", "--preset", "us_14ft,uk_flat_top",
            "--speeds-kmh", "20,50", "--json"]
    proc = subprocess.run(["humps", *args, "--via", "pipeline", "--namespace", namespace],
                          capture_output=True, text=True, timeout=300, env=ros_env)
    assert proc.returncode == 0, proc.stderr
    remote = json.loads(proc.stdout)
    code, out, err = run(*args)
    assert code == 0, err
    local = json.loads(out)
    assert {v["vehicle"]: v["evaluated_by"] for v in remote["vehicles"]} == {
        "paper": "pipeline", "city_bus": "process"}
    strip = lambda d: [[{k: x for k, x in r.items()} for r in v["designs"]]  # noqa: E731
                       for v in d["vehicles"]]
    assert strip(remote) == strip(local)
    assert remote["recommendation"] == local["recommendation"]
    # A street without the pipeline's vehicle: said, and run here.
    proc = subprocess.run(["humps", "compare", "--vehicle", "bmw_e90", "--preset", "us_14ft",
                           "--speeds-kmh", "20", "--via", "pipeline", "--namespace", namespace,
                           "--json"], capture_output=True, text=True, timeout=300, env=ros_env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip() == ("note: the pipeline holds paper, no vehicle of this street: "
                                   "every vehicle runs in this process")
    assert json.loads(proc.stdout)["vehicles"][0]["evaluated_by"] == "process"


@pytest.mark.slow
def test_a_pipeline_in_another_namespace_is_named(pipeline, ros_env):
    _, namespace = pipeline
    proc = subprocess.run(["humps", "request", "--namespace", "/nowhere", "--preset", "us_14ft",
                           "--speed-kmh", "30", "--timeout", "3"],
                          capture_output=True, text=True, timeout=120, env=ros_env)
    assert proc.returncode == 3, proc.stderr
    [line] = proc.stderr.strip().splitlines()
    assert "no pipeline answered on /nowhere/run_requests" in line
    assert "found a pipeline in" in line and namespace in line
    assert "add --namespace /" in line
    proc = subprocess.run(["humps", "evaluate-remote", "--namespace", "/nowhere", "--preset",
                           "us_14ft", "--wait", "3"],
                          capture_output=True, text=True, timeout=120, env=ros_env)
    assert proc.returncode == 3, proc.stderr
    [line] = proc.stderr.strip().splitlines()
    assert "found an optimiser in" in line and namespace in line


@pytest.mark.slow
def test_request_text_shows_the_iso_value_and_json_the_speed_asked(pipeline, ros_env):
    _, namespace = pipeline
    words = ["humps", "request", "--namespace", namespace, "--preset", "uk_round_top",
             "--speed-kmh", "30"]
    proc = subprocess.run(words, capture_output=True, text=True, timeout=120, env=ros_env)
    assert proc.returncode == 0, proc.stderr
    code, out, err = run("evaluate", "--preset", "uk_round_top", "--speeds-kmh", "30", "--json")
    awz = json.loads(out)["per_speed"][0]["iso_awz_wk_head"]
    from humps_sim.core.iso2631_limits import comfort_reaction

    assert (f"ISO 2631-1 a_wz head (Wk) {awz:.4f} m/s^2   comfort (Annex C): "
            f"{comfort_reaction(awz)}") in proc.stdout
    proc = subprocess.run(words + ["--json"], capture_output=True, text=True, timeout=120,
                          env=ros_env)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["speed_kmh"] == 30
