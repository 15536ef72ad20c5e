"""The search layer on synthetic evaluators (known answers, no ROS)."""

import math

import pytest

from humps_optimiser.core.search import (
    CachingEvaluator,
    Evaluation,
    EvaluationError,
    SearchSettings,
    SearchSpace,
    pareto_front,
    run_search,
)
from humps_sim.core.params import ParameterError


class Bowl:
    """Objective (L - centre)^2 + 1 (+ height term); counts the designs asked for."""

    def __init__(self, centre=3.87, height_centre=None):
        self.centre = centre
        self.height_centre = height_centre
        self.asked = 0

    def evaluate(self, designs):
        self.asked += len(designs)
        out = []
        for d in designs:
            value = (d.length_m - self.centre) ** 2 + 1.0
            if self.height_centre is not None:
                value += 100 * (d.height_m - self.height_centre) ** 2
            out.append(Evaluation(d, value, d.length_m, 1.0 / d.length_m))
        return out


@pytest.mark.parametrize("algorithm,tolerance_m", [("ga", 0.01), ("de", 0.01), ("sweep", 0.025)])
def test_each_algorithm_finds_a_known_interior_optimum(algorithm, tolerance_m):
    evaluator = CachingEvaluator(Bowl())
    result = run_search(SearchSpace("half_sine"), evaluator,
                        SearchSettings(algorithm, population=12, generations=10, sweep_points=31))
    assert result.best.design.length_m == pytest.approx(3.87, abs=tolerance_m)
    assert not result.bound_notes
    assert result.generations_done >= 1


def test_two_variables_ga():
    evaluator = CachingEvaluator(Bowl(centre=4.1, height_centre=0.07))
    space = SearchSpace("sinusoidal", height_bounds_m=(0.05, 0.1))
    result = run_search(space, evaluator, SearchSettings("ga", population=20, generations=15))
    assert result.best.design.length_m == pytest.approx(4.1, abs=0.05)
    assert result.best.design.height_m == pytest.approx(0.07, abs=0.005)


def test_optimum_on_a_bound_is_reported():
    evaluator = CachingEvaluator(Bowl(centre=5.0))
    result = run_search(SearchSpace("half_sine"), evaluator, SearchSettings("sweep", sweep_points=7))
    assert result.best.design.length_m == 4.5
    assert result.bound_notes and "upper bound 4.5" in result.bound_notes[0]


def test_repeated_designs_are_evaluated_once():
    bowl = Bowl()
    evaluator = CachingEvaluator(bowl)
    space = SearchSpace("circular")
    designs = [space.design([3.5]), space.design([3.5]), space.design([4.0])]
    evaluator.evaluate(designs)
    evaluator.evaluate([space.design([4.0 + 1e-12])])
    assert bowl.asked == 2 and evaluator.evaluations == 2 and evaluator.requested == 4


def test_progress_every_generation_and_cancel_between_generations():
    seen = []
    evaluator = CachingEvaluator(Bowl())
    result = run_search(SearchSpace("half_sine"), evaluator,
                        SearchSettings("ga", population=8, generations=20),
                        on_progress=seen.append, cancelled=lambda: len(seen) >= 3)
    assert result.cancelled and result.generations_done == 3
    assert [p.generation for p in seen] == [1, 2, 3]
    assert all(p.best is not None for p in seen)


def test_nsga2_front_is_non_dominated():
    evaluator = CachingEvaluator(Bowl())
    result = run_search(SearchSpace("half_sine"), evaluator,
                        SearchSettings("nsga2", population=10, generations=4))
    front = result.pareto
    assert len(front) >= 2
    for a in front:
        for b in evaluator.history:
            assert not (b.mean_head_vertical_rms_mps2 < a.mean_head_vertical_rms_mps2 and b.mean_head_horizontal_rms_mps2 < a.mean_head_horizontal_rms_mps2)


def test_pareto_front_of_known_points():
    from humps_sim.core.params import HumpDesign

    d = HumpDesign("circular", 3.5)
    points = [Evaluation(d, 0, az, ax) for az, ax in [(1, 5), (2, 3), (3, 4), (4, 1), (2.5, 3)]]
    assert [(e.mean_head_vertical_rms_mps2, e.mean_head_horizontal_rms_mps2) for e in pareto_front(points)] == [(1, 5), (2, 3), (4, 1)]


@pytest.mark.parametrize("kwargs,field", [
    ({"length_bounds_m": (4.5, 3.0)}, "length_bounds_m"),
    ({"length_bounds_m": (-1.0, 3.0)}, "length_m"),
    ({"length_bounds_m": (3.0, math.nan)}, "length_bounds_m"),
    ({"height_bounds_m": (0.1, 0.05)}, "height_bounds_m"),
    ({"ramp_ratio_bounds": (0.1, 0.3)}, "ramp_ratio_bounds"),
])
def test_bad_space_names_the_field(kwargs, field):
    with pytest.raises(ParameterError) as info:
        SearchSpace("half_sine", **kwargs)
    assert field in str(info.value)


@pytest.mark.parametrize("kwargs,field", [
    ({"algorithm": "annealing"}, "algorithm"), ({"population": 1}, "population"),
    ({"generations": 0}, "generations"), ({"sweep_points": 1}, "sweep_points"),
])
def test_bad_settings_name_the_field(kwargs, field):
    with pytest.raises(ParameterError) as info:
        SearchSettings(**kwargs)
    assert field in str(info.value)


def test_evaluator_failure_propagates():
    class Broken:
        def evaluate(self, designs):
            raise EvaluationError("pipeline gone", "PIPELINE_TIMEOUT")

    with pytest.raises(EvaluationError, match="pipeline gone"):
        run_search(SearchSpace("half_sine"), CachingEvaluator(Broken()), SearchSettings("ga"))
