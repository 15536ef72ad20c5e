"""The speed-limit study flags a design that misses its goal: in the report's table, its notes,
the HTML page, `humps study`'s text summary and limit_study.csv.

Unit level: a small results dict, no pipeline (the whole study is in test_report.py).
"""

import csv
import io

from humps_optimiser.apps.study import print_summary
from humps_sim.apps.report import page
from humps_sim.apps.study_results import design_ranges, limit_goal_misses, write_results

SETTINGS = {"speed_limit_kmh": 30.0, "tolerance_band_kmh": 10.0, "metric": "iso_awz",
            "metric_unit": "m/s^2", "metric_meaning": "ISO 2631-1 Wk-weighted head RMS",
            "comfort_threshold": 0.8, "discomfort_threshold": 1.25,
            "speeds_kmh": [10, 20, 30, 40, 50, 60], "objective": "goal", "population": 4,
            "generations": 2, "seed": 1}


def design(name, kind, values):
    rows = [{"speed_kmh": v, "iso_awz_wk": a} for v, a in zip(SETTINGS["speeds_kmh"], values)]
    d = {"name": name, "kind": kind, "shape": "trapezoidal", "length_m": 6.08,
         "height_m": 0.026, "ramp_ratio": 0.15, "per_speed": rows}
    d.update(design_ranges(rows, "iso_awz", 0.8, 1.25, 30.0, 10.0))
    return d


def study():
    designs = [
        # Calm to the limit, harsh from limit + band: the goal met.
        design("good_hump", "preset", [0.3, 0.5, 0.7, 1.4, 1.6, 1.9]),
        # Calm enough, but never uncomfortable ("uncomfortable from never").
        design("optimised_trapezoidal", "optimised", [0.3, 0.5, 0.7, 0.9, 1.0, 1.1]),
        # Too harsh below the limit, harsh above it: the comfort half is missed.
        design("harsh_hump", "preset", [0.9, 1.3, 1.5, 1.6, 1.7, 1.8]),
    ]
    return {"speed_limit_study": {"settings": SETTINGS, "designs": designs},
            "settings": {"speeds_kmh": [10, 60]}, "circular_vs_half_sine": {},
            "optimisation": {}, "relative_maximum": {},
            "notes": {"window": "the whole run", "lift_off": "no lift-off"}}


def test_the_goal_is_judged_on_both_halves():
    good, trapezoid, harsh = study()["speed_limit_study"]["designs"]
    assert limit_goal_misses(good, SETTINGS) == []
    assert trapezoid["uncomfortable_from_kmh"] is None
    [miss] = limit_goal_misses(trapezoid, SETTINGS)
    assert miss.startswith("not uncomfortable from 40 km/h") and "0.9 < 1.25" in miss
    [miss] = limit_goal_misses(harsh, SETTINGS)
    assert miss.startswith("not comfortable at or below 30 km/h") and "1.5 > 0.8" in miss
    # No band: discomfort is wanted from the limit itself, where good_hump is still calm.
    no_band = dict(SETTINGS, tolerance_band_kmh=0.0)
    assert any("from 30 km/h" in m for m in limit_goal_misses(good, no_band))
    assert limit_goal_misses({"per_speed": []}, SETTINGS) is None


def test_table_cells_and_note_say_goal_missed():
    [t] = page.limit_tables(study())
    goal = t.columns.index("goal")
    cells = {row[0]: row[goal] for row in t.rows}
    assert cells["good_hump"] == "met"
    assert cells["optimised_trapezoidal"].startswith("goal missed: not uncomfortable from 40")
    assert cells["harsh_hump"].startswith("goal missed: not comfortable at or below 30")
    never = t.columns.index("uncomfortable from [km/h]")
    assert dict((row[0], row[never]) for row in t.rows)["optimised_trapezoidal"] == "never"
    assert t.note.endswith("Goal missed by optimised_trapezoidal, harsh_hump.")


def test_notes_and_html_page_say_goal_missed():
    s = study()
    notes = page.study_notes(s, None)
    assert any(n.startswith("Speed-limit study: optimised_trapezoidal (optimised) misses the "
                            "goal: not uncomfortable from 40 km/h") for n in notes), notes
    assert not any("good_hump" in n for n in notes)
    blocks = [("ul", notes)] + [("table", t) for t in page.limit_tables(s)]
    html = page.render_html(blocks, "figures")
    assert "<th>goal</th>" in html
    assert html.count("<td>goal missed: ") == 2
    assert "misses the goal" in html
    markdown = page.render_markdown(blocks, "figures")
    assert markdown.count("| goal missed: ") == 2


def test_every_design_meeting_the_goal_is_said_once():
    s = study()
    s["speed_limit_study"]["designs"] = s["speed_limit_study"]["designs"][:1]
    notes = page.study_notes(s, None)
    assert "Speed-limit study: every design meets the goal." in notes
    assert "Goal missed" not in page.limit_tables(s)[0].note


def test_study_text_and_csv_say_goal_missed(tmp_path):
    out = io.StringIO()
    print_summary(study(), out)
    lines = out.getvalue().splitlines()
    flagged = [lines[i - 1].split()[0] for i, line in enumerate(lines)
               if line.strip().startswith("GOAL MISSED: ")]
    assert flagged == ["optimised_trapezoidal", "harsh_hump"]
    write_results(study(), tmp_path)
    with (tmp_path / "limit_study.csv").open() as handle:
        rows = {r["name"]: r for r in csv.DictReader(handle)}
    assert rows["good_hump"]["goal_met"] == "True" and rows["good_hump"]["goal_missed"] == ""
    assert rows["optimised_trapezoidal"]["goal_met"] == "False"
    assert rows["optimised_trapezoidal"]["goal_missed"].startswith("not uncomfortable from 40")
