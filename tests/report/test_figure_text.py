"""What the report's figures and tables write: lengths and heights one way everywhere (not
"3.500 m" in one legend and "3.5 m" in another), and the VDV figure's reference lines.

Unit level: the figure functions are called on a small study dict, and ``figures._save`` is
wrapped to read each figure's legend and horizontal lines before it is closed. No core runs
(Figs. 13 and 14, which compute time series, are not drawn here).
"""

import re

import pytest

from humps_sim.apps.report import figures, page
from humps_sim.apps.report.formatting import (
    design_text,
    height_text,
    height_value,
    length_text,
    length_value,
    size_text,
)
from humps_sim.core import iso2631
from humps_sim.core.params import HumpDesign

SPEEDS = [10, 20, 30, 40, 50, 60]
BASELINE, OPTIMUM = 3.5, 4.4999871     # a GA optimum just short of the bound: "4.5 m"


def rows(scale):
    return [{"speed_kmh": v, "rms_az_head": scale * v / 10, "rms_ax_head": 0.01 * v,
             "iso_awz_wk": scale * v / 20, "iso_vdv_z": scale * v / 3} for v in SPEEDS]


def study():
    limit_settings = {"speed_limit_kmh": 30.0, "tolerance_band_kmh": 10.0, "metric": "iso_awz",
                      "metric_unit": "m/s^2", "metric_meaning": "Wk-weighted head RMS",
                      "comfort_threshold": 0.8, "discomfort_threshold": 1.25}
    return {
        "settings": {"baseline_length_m": BASELINE, "height_m": 0.1, "ramp_ratio": 0.2,
                     "speeds_kmh": SPEEDS, "length_bounds_m": [3.0, 4.5]},
        "circular_vs_half_sine": {"3.5": {"circular": {"per_speed": rows(1.1)},
                                          "half_sine": {"per_speed": rows(1.0)}}},
        "optimisation": {"half_sine": {
            "optimum_length_m": OPTIMUM, "objective_before": 1.0, "objective_after": 0.8,
            "on_bound": True,
            "ga": {"baseline_per_speed": rows(1.0), "best_per_speed": rows(0.8),
                   "evaluated": [{"length_m": 3.25, "objective": 0.9},
                                 {"length_m": OPTIMUM, "objective": 0.8}]}}},
        "relative_maximum": {},
        "speed_limit_study": {"settings": limit_settings, "designs": [
            {"name": "uk_round_top", "kind": "preset", "shape": "circular", "length_m": 3.7,
             "height_m": 0.1, "ramp_ratio": 0.2, "per_speed": rows(2.0)},
            {"name": "optimised_trapezoidal", "kind": "optimised", "shape": "trapezoidal",
             "length_m": 6.0799, "height_m": 0.02604, "ramp_ratio": 0.15,
             "per_speed": rows(0.5)}]},
    }


@pytest.fixture
def drawn(monkeypatch, tmp_path):
    """Draw the figures that need no core run; {file name: (legend texts, hlines [(y, label)])}."""
    seen = {}
    real_save = figures._save

    def spy(fig, out_dir, figure):
        legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
        texts = [t.get_text() for legend in legends for t in legend.get_texts()]
        texts += [ax.get_title() for ax in fig.axes] + [fig.get_suptitle()]
        hlines = [(float(line.get_ydata()[0]), line.get_label()) for ax in fig.axes
                  for line in ax.get_lines()
                  if len(set(map(float, line.get_ydata()))) == 1 and len(line.get_ydata()) == 2]
        seen[figure.name] = (texts, hlines, figure)
        return real_save(fig, out_dir, figure)

    monkeypatch.setattr(figures, "_save", spy)
    s, model = study(), figures.Model()
    with figures.plt.rc_context(figures.STYLE):
        figures.fig11_comparison(s, model, tmp_path)
        figures.fig12_before_after(s, model, tmp_path, "half_sine")
        figures.fig_objective(s, model, tmp_path, "half_sine")
        figures.fig_iso(s, model, tmp_path, 0.8, "at most 'fairly uncomfortable'")
        figures.fig_vdv(s, model, tmp_path)
        figures.fig_speed_limit(s, model, tmp_path)
    return seen


# -- one format -------------------------------------------------------------------------------

@pytest.mark.parametrize("value, cell, text", [
    (3.5, "3.5", "3.5 m"), (3.0, "3", "3 m"), (4.4999871, "4.5", "4.5 m"),
    (3.87234, "3.872", "3.872 m"), (0.0004, "0", "0 m"), (-0.0021, "-0.002", "-0.002 m"),
])
def test_lengths_to_the_millimetre_without_trailing_zeros(value, cell, text):
    assert length_value(value) == cell and length_text(value) == text


@pytest.mark.parametrize("value, cell", [(0.1, "100"), (0.026, "26"), (0.0254, "25.4"),
                                         (0.02604, "26"), (0.07620001, "76.2")])
def test_heights_in_millimetres_to_a_tenth(value, cell):
    assert height_value(value) == cell and height_text(value) == f"{cell} mm"


def test_missing_values_are_a_dash_and_designs_read_alike():
    assert length_value(None) == height_value(float("nan")) == "–"
    assert size_text(3.7, 0.1) == "3.7 m x 100 mm"
    assert design_text(HumpDesign("trapezoidal", 6.08, 0.026, 0.15)) == \
        "trapezoidal L = 6.08 m, H = 26 mm, ramp ratio 0.15"


NUMBER_WITH_UNIT = re.compile(r"(-?\d+(?:\.\d+)?) (m|mm)\b")


def test_every_legend_and_title_writes_lengths_and_heights_one_way(drawn):
    found = []
    for name, (texts, _, _) in drawn.items():
        for text in texts:
            for number, _unit in NUMBER_WITH_UNIT.findall(text):
                found.append((name, text))
                # The one format: no trailing zero after the decimal point.
                assert not (("." in number) and number.endswith("0")), (name, text)
    names = {name for name, _ in found}
    assert {"fig11_rms_circular_half_sine.png", "fig12_rms_before_after_half_sine.png",
            "objective_vs_length_half_sine.png", "iso2631_awz_vs_speed.png",
            "speed_limit_study.png"} <= names
    texts = [t for _, t in found]
    # The optimum, 4.4999871 m, is "4.5 m" in every figure that names it.
    assert "after: L = 4.5 m" in texts and "optimum L = 4.5 m" in texts
    assert "half-sine L = 4.5 m (optimum)" in texts and "before: L = 3.5 m" in texts
    assert "optimised_trapezoidal (6.08 m x 26 mm)" in texts
    assert "uk_round_top (3.7 m x 100 mm)" in texts


def test_tables_use_the_same_format():
    s = study()
    [limit] = page.limit_tables(s)
    by_name = {r[0]: r for r in limit.rows}
    L, H = limit.columns.index("L [m]"), limit.columns.index("H [mm]")
    assert (by_name["optimised_trapezoidal"][L], by_name["optimised_trapezoidal"][H]) == \
        ("6.08", "26")
    assert (by_name["uk_round_top"][L], by_name["uk_round_top"][H]) == ("3.7", "100")
    [opt, _] = page.optimisation_tables(s)
    assert opt.rows[0][opt.columns.index("L opt GA [m]")] == "4.5"
    assert "L = 3.5 m" in opt.title and "y(3.5 m) [m/s²]" in opt.columns
    summary = page.comparison_tables(s)[-1]
    assert {r[0] for r in summary.rows} == {"3.5"}


# -- the VDV figure ---------------------------------------------------------------------------

def test_vdv_figure_draws_the_reference_lines_the_project_uses(drawn):
    from humps_optimiser.core.objectives import DEFAULT_THRESHOLDS

    texts, hlines, figure = drawn["iso2631_vdv_vs_speed.png"]
    levels = {round(y, 9): label for y, label in hlines}
    # The same numbers as the optimiser's vdv thresholds: one definition, in core.iso2631.
    assert DEFAULT_THRESHOLDS["vdv"] == (iso2631.VDV_COMFORTABLE_MPS175,
                                         iso2631.VDV_HEALTH_CAUTION_MPS175) == (4.25, 8.5)
    assert set(levels) == {4.25, 8.5}
    assert "Annex B caution, 8.5" in levels[8.5]
    assert levels[8.5] in texts and levels[4.25] in texts, "in the legend"
    assert "8.5 m/s^1.75" in figure.caption and "4.25 m/s^1.75" in figure.caption


def test_figures_fit_the_page_width(drawn):
    """6.5 in at 150 dpi, give or take the tight bounding box (test_report's bounds): a
    legend too wide for the figure widens the image."""
    import struct

    for name, (_, _, figure) in drawn.items():
        header = figure.path.read_bytes()[:24]
        assert header[:8] == b"\x89PNG\r\n\x1a\n", name
        width = struct.unpack(">I", header[16:20])[0]
        assert 850 <= width <= 1050, f"{name}: {width} px wide"


def test_vdv_figure_shows_the_line_above_small_values(monkeypatch, tmp_path):
    # Values far below 8.5 m/s^1.75: the axis still reaches the caution line.
    seen = {}
    real_save = figures._save

    def spy(fig, out_dir, figure):
        seen["ylim"] = fig.axes[0].get_ylim()
        return real_save(fig, out_dir, figure)

    monkeypatch.setattr(figures, "_save", spy)
    s = study()
    for r in s["circular_vs_half_sine"]["3.5"]["circular"]["per_speed"]:
        r["iso_vdv_z"] = 0.5
    s["optimisation"] = {}
    del s["circular_vs_half_sine"]["3.5"]["half_sine"]
    figures.fig_vdv(s, figures.Model(), tmp_path)
    assert seen["ylim"][0] == 0 and seen["ylim"][1] > iso2631.VDV_HEALTH_CAUTION_MPS175
