"""A pipeline launched with --vehicle: its runs use and name that vehicle, a request for
another is refused, an ISO 8608 road travels with the run; the optimiser's fleet goal."""

import math
import subprocess

import pytest
from processes import run_together
from waiting import wait_for, wait_until

from humps_msgs.action import OptimiseHump
from humps_msgs.msg import RunRequest
from humps_msgs.srv import EvaluateDesign
from humps_sim.core import runner
from humps_sim.core.iso8608 import RoadSurface
from humps_sim.core.params import HumpDesign, RunOptions
from humps_sim.core.presets import preset
from humps_sim.core.vehicles import get_vehicle
from humps_sim.ros import conversions
from humps_sim.ros.reliable_calls import call_service, send_goal

VEHICLE = "bmw_e90"
REAL_TYRE = RunOptions(unilateral_tyre=True)     # every vehicle's but paper's


@pytest.fixture(scope="module")
def pipeline(launch_pipeline):
    return launch_pipeline("--vehicle", VEHICLE)


@pytest.fixture(scope="module")
def client(pipeline, ros_client):
    with ros_client.pipeline_client(pipeline[1], "vehicle_client") as pipeline_client:
        yield pipeline_client


def run(client, **fields):
    # Matching is two-sided: a request sent just after the client's side matched can be lost
    # before the road node's side has; as `humps request` does, a late run is sent again.
    pending = client.submit(RunRequest(**fields))
    for _ in range(6):
        if wait_for(pending.done.is_set, 20):
            return pending.result
        pending = client.resend(pending)
    wait_until(pending.done.is_set, 20, "the run's metrics")
    return pending.result


def test_launch_generates_the_vehicle_parameters(pipeline):
    process, _ = pipeline
    text = (process.log_dir / "vehicle_params.yaml").read_text()
    assert f"vehicle_name: {VEHICLE}" in text


def test_runs_use_and_name_the_pipelines_vehicle(client):
    design = HumpDesign("circular", 3.7)
    got = run(client, design=conversions.design_to_msg(design), speed_mps=30 / 3.6)
    assert got.success, got.error_msg
    assert got.vehicle_name == VEHICLE and got.road_class == ""
    expected = runner.run(design, 30 / 3.6, get_vehicle(VEHICLE).params).metrics
    assert got.rms_az_head_mps2 == expected.head_vertical_rms_mps2
    assert got.iso_awz_wk_mps2 == expected.iso.head_vertical_wk_rms_mps2
    named = run(client, design=conversions.design_to_msg(design), speed_mps=30 / 3.6,
                vehicle_name=VEHICLE)
    assert named.success and named.rms_az_head_mps2 == expected.head_vertical_rms_mps2


def test_a_request_for_another_vehicle_is_refused_clearly(client):
    got = run(client, design=conversions.design_to_msg(HumpDesign("circular", 3.7)),
              speed_mps=30 / 3.6, vehicle_name="paper")
    assert not got.success
    assert "vehicle_name = 'paper'" in got.error_msg and VEHICLE in got.error_msg
    assert "launch.sh --vehicle paper" in got.error_msg
    assert got.vehicle_name == "paper"


def test_road_class_travels_and_equals_the_core(client):
    design = HumpDesign("half_sine", 3.5)
    got = run(client, design=conversions.design_to_msg(design), speed_mps=25 / 3.6,
              road_class="c", road_seed=3)
    assert got.success, got.error_msg
    assert (got.road_class, got.road_seed) == ("C", 3)
    expected = runner.run(design, 25 / 3.6, get_vehicle(VEHICLE).params,
                          surface=RoadSurface("C", 3)).metrics
    assert got.rms_az_head_mps2 == expected.head_vertical_rms_mps2
    bad = run(client, design=conversions.design_to_msg(design), speed_mps=25 / 3.6,
              road_class="Q")
    assert not bad.success and "request.road_class" in bad.error_msg


def test_humps_request_names_the_vehicle(pipeline, ros_env):
    _, namespace = pipeline
    base = ["humps", "request", "--namespace", namespace, "--preset", "uk_round_top",
            "--speed-kmh", "30", "--timeout", "60"]
    ok, bilateral, refused = run_together(
        [base, base + ["--bilateral-tyre"], base + ["--vehicle", "city_bus"]], ros_env)
    assert ok.returncode == 0, ok.stderr
    # The pipeline's vehicle's tyre, asked of its half-car node: unilateral for a real car.
    assert f"vehicle {VEHICLE}, unilateral tyre, smooth road" in ok.stdout
    assert bilateral.returncode == 0, bilateral.stderr
    assert f"vehicle {VEHICLE}, bilateral tyre, smooth road" in bilateral.stdout
    assert refused.returncode == 1
    assert "vehicle_name = 'city_bus'" in refused.stderr


def test_evaluate_design_refuses_another_vehicle(pipeline, ros_client, ros_env):
    service = ros_client.node.create_client(EvaluateDesign, f"{pipeline[1]}/evaluate_design")
    assert service.wait_for_service(timeout_sec=30)
    request = EvaluateDesign.Request(design=conversions.design_to_msg(HumpDesign("circular", 4)),
                                     speeds_mps=[20 / 3.6], vehicle_name="jeep_cherokee")
    response = call_service(service, request, wait_for, 60)
    assert not response.success and "jeep_cherokee" in response.error_msg
    # The optimiser runs its vehicle with that vehicle's tyre: unilateral for a real car, so
    # bmw_e90 over the round-top hump at 60 km/h leaves the road and never pulls on it.
    request.vehicle_name = ""
    request.design = conversions.design_to_msg(preset("uk_round_top").design)
    request.speeds_mps = [60 / 3.6]
    response = call_service(service, request, wait_for, 120)
    assert response.success and response.per_speed[0].vehicle_name == VEHICLE
    expected = runner.run(preset("uk_round_top").design, 60 / 3.6, get_vehicle(VEHICLE).params,
                          options=REAL_TYRE).metrics
    got = response.per_speed[0]
    assert got.min_tyre_force_n == expected.min_tyre_force_n == 0.0 and got.lift_off
    assert got.rms_az_head_mps2 == expected.head_vertical_rms_mps2
    remote = subprocess.run(["humps", "evaluate-remote", "--preset", "uk_round_top",
                             "--speeds-kmh", "60", "--namespace", pipeline[1]],
                            capture_output=True, text=True, env=ros_env, timeout=180)
    assert remote.returncode == 0, remote.stderr
    assert f"(vehicle {VEHICLE}, unilateral tyre)" in remote.stdout, remote.stdout


@pytest.mark.slow
def test_fleet_goal_pipeline_and_core_vehicles(pipeline, ros_client):
    """The pipeline's car and an ambulance run in the optimiser's process, with a comfort
    threshold the ambulance cannot meet: the result says which constraint binds, per
    vehicle, and that the goals were not met."""
    from rclpy.action import ActionClient

    client = ActionClient(ros_client.node, OptimiseHump, f"{pipeline[1]}/optimise_hump")
    assert client.wait_for_server(timeout_sec=60)
    speeds = [v / 3.6 for v in (20, 30, 40)]
    goal = OptimiseHump.Goal(
        shape=conversions.SHAPE_CONSTANTS["circular"], speeds_mps=speeds, algorithm="sweep",
        sweep_points=3, length_min_m=3.0, length_max_m=6.0, objective="goal",
        fleet_vehicles=[VEHICLE, "uaz_ambulance"], fleet_roles=["car", "emergency"],
        fleet_comfort_thresholds=[0.0, 0.05])
    handle = send_goal(client, goal, wait_for, wait_s=60)
    future = handle.get_result_async()
    assert wait_for(future.done, 600)
    result = future.result().result
    assert result.success, result.error_msg
    assert not result.goals_met
    assert list(result.fleet_vehicles) == [VEHICLE, "uaz_ambulance"]
    assert list(result.fleet_evaluated_by) == ["pipeline", "core"]
    assert list(result.fleet_roles) == ["car", "emergency"]
    assert result.fleet_comfort_thresholds[0] == pytest.approx(0.8)
    assert result.fleet_comfort_thresholds[1] == pytest.approx(0.05)
    assert not result.fleet_goal_met[1] and result.fleet_margin[1] < 0
    assert "uaz_ambulance (emergency): comfort <= 0.05" in result.fleet_binding[1]
    assert result.binding_constraint
    assert result.vehicle_name == VEHICLE
    design = conversions.design_from_msg(result.best_design)
    ambulance = [m for m in result.fleet_per_speed if m.vehicle_name == "uaz_ambulance"]
    car = [m for m in result.fleet_per_speed if m.vehicle_name == VEHICLE]
    assert len(ambulance) == len(car) == 3
    expected = runner.run(design, speeds[1], get_vehicle("uaz_ambulance").params,
                          options=REAL_TYRE).metrics
    assert ambulance[1].iso_awz_wk_mps2 == expected.iso.head_vertical_wk_rms_mps2
    expected_car = runner.run(design, speeds[1], get_vehicle(VEHICLE).params,
                              options=REAL_TYRE).metrics
    assert car[1].iso_awz_wk_mps2 == expected_car.iso.head_vertical_wk_rms_mps2
    assert car[1].run_id != 0 and ambulance[1].run_id == 0
    for value in result.fleet_uncomfortable_from_mps:
        assert math.isnan(value) or speeds[0] <= value <= speeds[-1]
    # A goal naming a vehicle the pipeline does not hold is refused, not run.
    goal.vehicle_name = "paper"
    handle = send_goal(client, goal, wait_for, wait_s=60)
    future = handle.get_result_async()
    assert wait_for(future.done, 120)
    refused = future.result().result
    assert refused.error_code == OptimiseHump.Result.INVALID_SETTINGS
    assert "paper" in refused.error_msg and VEHICLE in refused.error_msg
