"""Speed-discriminating objectives on synthetic responses with known answers."""

from types import SimpleNamespace

import pytest

from humps_optimiser.core.objectives import ObjectiveSpec, score
from humps_optimiser.core.search import (
    CachingEvaluator,
    Evaluation,
    SearchSettings,
    SearchSpace,
    run_search,
)
from humps_sim.core.params import ParameterError

SPEEDS_KMH = (10, 20, 30, 40, 50, 60)


class Synthetic:
    """Discomfort d(v, L) = slope(L) * v: a longer hump is gentler at every speed.

    With slope = 0.1 / L (m/s^2 per km/h), d(30 km/h) = 3 / L and d(40) = 4 / L.
    """

    def evaluate(self, designs):
        out = []
        for d in designs:
            rows = tuple(SimpleNamespace(speed_mps=v / 3.6, head_vertical_wk_rms_mps2=0.1 / d.length_m * v,
                                         head_vertical_rms_mps2=0.0, head_vertical_peak_mps2=0.0,
                                         head_vertical_vdv_mps175=0.0) for v in SPEEDS_KMH)
            out.append(Evaluation(d, 0.0, 0.0, 0.0, rows))
        return out


def search(spec, algorithm="sweep", bounds=(2.0, 6.0), points=401):
    evaluator = CachingEvaluator(Synthetic())
    return run_search(SearchSpace("half_sine", length_bounds_m=bounds), evaluator,
                      SearchSettings(algorithm, population=16, generations=15,
                                     sweep_points=points, objective=spec))


def test_limit_objective_finds_the_longest_hump_still_uncomfortable_above():
    # Minimise d(30) = 3/L subject to d(v) >= 1.0 for v >= 40 km/h, i.e. 4/L >= 1,
    # L <= 4: the answer is L = 4 m with objective 0.75.
    spec = ObjectiveSpec("limit", "iso_awz", speed_limit_mps=30 / 3.6,
                         tolerance_band_mps=10 / 3.6, discomfort_threshold=1.0)
    result = search(spec)
    assert result.feasible
    assert result.best.design.length_m == pytest.approx(4.0, abs=0.01)
    assert result.best_score.scalar == pytest.approx(0.75, abs=0.003)
    ga = search(spec, "ga")
    assert ga.feasible and ga.best.design.length_m == pytest.approx(4.0, abs=0.03)


def test_limit_infeasible_reports_the_closest_design():
    # d(40) = 4/L >= 5 needs L <= 0.8 m, outside [2, 6]: infeasible; the
    # closest design is the shortest, L = 2 m, missing by 5 - 2 = 3 m/s^2.
    spec = ObjectiveSpec("limit", "iso_awz", discomfort_threshold=5.0)
    result = search(spec)
    assert not result.feasible
    assert result.best.design.length_m == pytest.approx(2.0)
    # Violations at 40, 50, 60 km/h: 5 - 2, 5 - 2.5, 5 - 3.
    assert result.best_score.violation == pytest.approx(7.5)
    assert max(result.best_score.constraints) == pytest.approx(3.0)


def test_goal_attainment_balances_the_two_shortfalls():
    # Comfort goal d(v <= 30) <= 0.6, discomfort goal d(v >= 40) >= 1.2, equal
    # weights: shortfalls 3/L - 0.6 and 1.2 - 4/L; the worst is smallest where
    # they are equal: 7/L = 1.8, L = 3.889 m, shortfall 0.1714.
    spec = ObjectiveSpec("goal", "iso_awz", comfort_threshold=0.6, discomfort_threshold=1.2)
    result = search(spec)
    assert result.best.design.length_m == pytest.approx(7 / 1.8, abs=0.01)
    assert result.best_score.scalar == pytest.approx(3 / (7 / 1.8) - 0.6, abs=0.002)
    heavier = ObjectiveSpec("goal", "iso_awz", comfort_threshold=0.6, discomfort_threshold=1.2,
                            comfort_weight=2.0)
    # Weighting the comfort shortfall by 2: (3/L - 0.6)/2 = 1.2 - 4/L -> L = 11/3.
    assert search(heavier).best.design.length_m == pytest.approx(11 / 3, abs=0.01)


def test_goal_nsga2_front_trades_the_two_shortfalls():
    spec = ObjectiveSpec("goal", "iso_awz", comfort_threshold=0.6, discomfort_threshold=1.2)
    result = search(spec, "nsga2")
    assert len(result.pareto) >= 3
    firsts = [result.scores[k].objectives for k in result.scores]
    front = [result.scores[(e.design.shape, round(e.design.length_m, 9), 0.1, 0.2)].objectives
             for e in result.pareto]
    for a in front:
        assert not any(b[0] < a[0] and b[1] < a[1] for b in firsts)


def test_paper_objective_is_unchanged():
    e = Evaluation(None, 2.5, 4.0, 1.0, ())
    assert score(ObjectiveSpec(), e).scalar == 2.5
    assert score(ObjectiveSpec(), e, two_objectives=True).objectives == (4.0, 1.0)


@pytest.mark.parametrize("kwargs,field", [
    ({"name": "fastest"}, "objective"), ({"metric": "loudness"}, "metric"),
    ({"speed_limit_mps": 0.0}, "speed_limit_mps"), ({"comfort_weight": -1.0}, "comfort_weight"),
    ({"tolerance_band_mps": -1.0}, "tolerance_band_mps"),
])
def test_bad_objective_settings_name_the_field(kwargs, field):
    with pytest.raises(ParameterError) as info:
        ObjectiveSpec(**kwargs)
    assert field in str(info.value)


def test_speeds_must_straddle_the_limit():
    spec = ObjectiveSpec("limit")
    with pytest.raises(ParameterError, match="speeds_mps"):
        spec.check_speeds([10 / 3.6, 20 / 3.6])
    spec.check_speeds([10 / 3.6, 45 / 3.6])


def test_de_with_limit_is_refused():
    with pytest.raises(ParameterError, match="algorithm"):
        SearchSettings("de", objective=ObjectiveSpec("limit"))
