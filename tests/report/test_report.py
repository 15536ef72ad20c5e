"""humps report: the study's figures and tables, from a results folder and from its log alone.

One small study per module (``ros_ws/run.sh --quick``, which records
study.mcap and writes the report itself); every test reads its outputs.
"""

import json
import math
import re
import shutil
import struct
import subprocess
from pathlib import Path

import pytest

from humps_sim.apps.report.formatting import length_text
from humps_sim.core import iso2631
from humps_sim.core.speed_range import speed_ranges

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
MIN_WIDTH, MIN_HEIGHT = 600, 400


# -- helpers ----------------------------------------------------------------------------------

def humps(ros_env, *args, timeout=300):
    return subprocess.run(["humps", *map(str, args)], env=ros_env, capture_output=True,
                          text=True, timeout=timeout)


def png_size(path: Path):
    """(width, height) from the PNG header (IHDR), or None if it is not a PNG."""
    data = path.read_bytes()[:33]
    if len(data) < 24 or not data.startswith(PNG_MAGIC) or data[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", data[16:24])


def markdown_tables(text: str) -> dict:
    """{key: [row dicts]} of every table announced by <!-- table:KEY -->."""
    tables = {}
    lines = text.splitlines()
    for i, line in enumerate(lines):
        m = re.fullmatch(r"<!-- table:(\w+) -->", line.strip())
        if not m:
            continue
        j = i + 1
        while not lines[j].startswith("|"):
            j += 1
        header = _cells(lines[j])
        rows = []
        for row in lines[j + 2:]:
            if not row.startswith("|"):
                break
            rows.append(dict(zip(header, _cells(row))))
        tables[m.group(1)] = rows
    return tables


def _cells(line: str):
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def close(cell: str, value, digits=4):
    """A table cell shown with ``digits`` significant digits equals ``value``."""
    if value is None:
        return cell == "–"
    shown = float(cell)
    return math.isclose(shown, value, rel_tol=0.51 * 10 ** (1 - digits), abs_tol=1e-12)


def close_abs(cell: str, value, decimals):
    if value is None:
        return cell == "–"
    return abs(float(cell) - value) <= 0.51 * 10 ** (-decimals) + 1e-12


def rows_by(rows, *keys):
    return {tuple(r[k] for k in keys): r for r in rows}


# -- the study ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def study_run(quick_study_run):
    return quick_study_run


@pytest.fixture(scope="module")
def study(study_run):
    return json.loads((study_run[0] / "study.json").read_text())


@pytest.fixture(scope="module")
def live_page(study_run):
    return (study_run[0] / "report" / "report.md").read_text()


@pytest.fixture(scope="module")
def log_report(study_run, ros_env, tmp_path_factory):
    out = tmp_path_factory.mktemp("from_log")
    proc = humps(ros_env, "report", study_run[0] / "study.mcap", "--out", out)
    assert proc.returncode == 0, proc.stderr
    return out, proc


# -- run.sh and the figures ---------------------------------------------------------------------

@pytest.mark.slow
def test_run_sh_writes_the_report_and_prints_its_path(study_run):
    out, proc = study_run
    page = out / "report" / "report.md"
    assert f"run.sh: report: {page}" in proc.stdout
    assert page.is_file()
    assert (out / "study.mcap").is_file(), "the recorder is in place: the study is logged"


@pytest.mark.slow
def test_every_figure_exists_is_a_sensible_png_and_is_linked(study_run, live_page):
    figures = study_run[0] / "report" / "figures"
    linked = re.findall(r"!\[[^\]]*\]\((figures/[^)]+)\)", live_page)
    assert linked, "the page shows figures"
    pngs = sorted(p.name for p in figures.glob("*.png"))
    gifs = sorted(p.name for p in figures.glob("*.gif"))
    assert gifs == ["crossing_half_sine.gif"], gifs
    assert sorted(Path(p).name for p in linked) == sorted(pngs + gifs), \
        "every figure is linked, once"
    # The quick study optimises half-sine only: these must all be there.
    expected = {"fig09_profiles.png", "fig10_circular_half_sine_inputs.png",
                "fig11_rms_circular_half_sine.png", "fig12_rms_before_after_half_sine.png",
                "fig13_head_acceleration_half_sine.png", "fig14_psd_half_sine.png",
                "objective_vs_length_half_sine.png", "iso2631_awz_vs_speed.png",
                "iso2631_vdv_vs_speed.png", "speed_limit_study.png",
                "crossing_peak_half_sine.png"}
    assert expected <= set(pngs)
    for name in pngs:
        size = png_size(figures / name)
        assert size is not None, f"{name} is not a PNG"
        width, height = size
        assert width >= MIN_WIDTH and height >= MIN_HEIGHT, f"{name}: {width} x {height}"
        assert width <= 2000 and height <= 2000, f"{name}: {width} x {height} is too large"
        # 6.5 in at 150 dpi, give or take the tight bounding box.
        assert 850 <= width <= 1050, f"{name}: {width} px wide"


@pytest.mark.slow
def test_html_page_links_every_figure(study_run, ros_env, tmp_path):
    proc = humps(ros_env, "report", study_run[0], "--out", tmp_path, "--format", "html",
                 "--no-log-check")
    assert proc.returncode == 0, proc.stderr
    page = tmp_path / "report.html"
    assert proc.stdout.strip() == str(page)
    text = page.read_text()
    linked = set(re.findall(r'<img src="figures/([^"]+)"', text))
    assert linked == {p.name for p in (tmp_path / "figures").iterdir()
                      if p.suffix in (".png", ".gif")}
    assert '<table id="table-optimisation">' in text


# -- the tables equal the results JSON ------------------------------------------------------------

@pytest.mark.slow
def test_comparison_tables_equal_study_json(study, live_page):
    tables = markdown_tables(live_page)
    per_speed = rows_by(tables["comparison_per_speed"], "L [m]", "speed [km/h]")
    n = 0
    for length, part in study["circular_vs_half_sine"].items():
        for c, h in zip(part["circular"]["per_speed"], part["half_sine"]["per_speed"]):
            row = per_speed[(length, f"{c['speed_kmh']:g}")]
            assert close(row["circular a_z [m/s²]"], c["rms_az_head"])
            assert close(row["half-sine a_z [m/s²]"], h["rms_az_head"])
            assert close(row["circular a_x [m/s²]"], c["rms_ax_head"])
            assert close(row["half-sine a_x [m/s²]"], h["rms_ax_head"])
            n += 1
        summary = rows_by(tables["comparison_summary"], "L [m]")[(length,)]
        assert close_abs(summary["max a_z [%]"], part["rms_az_difference"]["max_relative"] * 100,
                         2)
        assert close_abs(summary["median a_x [%]"],
                         part["rms_ax_difference"]["median_relative"] * 100, 2)
    assert n == len(per_speed)


@pytest.mark.slow
def test_optimisation_tables_equal_study_json(study, live_page):
    tables = markdown_tables(live_page)
    rows = rows_by(tables["optimisation"], "shape")
    for shape, e in study["optimisation"].items():
        row = rows[(shape.replace("half_sine", "half-sine"),)]
        assert close_abs(row["L opt GA [m]"], e["optimum_length_m"], 3)
        assert close(row["y(3.5 m) [m/s²]"], e["objective_before"])
        assert close(row["y(opt) [m/s²]"], e["objective_after"])
        assert close_abs(row["change y [%]"], e["objective_change_relative"] * 100, 1)
        assert close_abs(row["change mean a_z [%]"], e["mean_rms_az_change_relative"] * 100, 1)
        assert close_abs(row["change mean a_x [%]"], e["mean_rms_ax_change_relative"] * 100, 1)
        assert close_abs(row["L opt sweep [m]"], e["sweep_optimum_length_m"], 3)
        assert close(row["y sweep [m/s²]"], e["sweep_optimum_objective"])
        assert row["optimum"] == ("on bound" if e["on_bound"] else "interior")
        assert int(row["GA designs"]) == len(e["ga"]["evaluated"])
        assert int(row["sweep designs"]) == len(e["sweep"]["evaluated"])
        before_after = rows_by(tables["before_after"], "shape", "speed [km/h]")
        for b, a in zip(e["ga"]["baseline_per_speed"], e["ga"]["best_per_speed"]):
            r = before_after[(row["shape"], f"{b['speed_kmh']:g}")]
            assert close(r["a_z before [m/s²]"], b["rms_az_head"])
            assert close(r["a_z after [m/s²]"], a["rms_az_head"])
            assert close(r["a_x before [m/s²]"], b["rms_ax_head"])
            assert close(r["a_x after [m/s²]"], a["rms_ax_head"])
    maxima = rows_by(tables["relative_maximum"], "shape")
    for shape, m in study["relative_maximum"].items():
        row = maxima[(shape.replace("half_sine", "half-sine"),)]
        speed = m["az_relative_maximum_kmh"]
        assert row["at the baseline [km/h]"] == ("none" if speed is None else f"{speed:g}")


@pytest.mark.slow
def test_iso_and_passing_speed_tables_equal_study_json(study, live_page):
    tables = markdown_tables(live_page)
    iso = rows_by(tables["iso2631"], "design", "speed [km/h]")
    e = study["optimisation"]["half_sine"]
    checked = 0
    for label, rows in (("half-sine L = 3.5 m", e["ga"]["baseline_per_speed"]),
                        (f"half-sine L = {length_text(e['optimum_length_m'])} (optimum)",
                         e["ga"]["best_per_speed"]),
                        ("circular L = 3.5 m",
                         study["circular_vs_half_sine"]["3.5"]["circular"]["per_speed"])):
        for r in rows:
            row = iso[(label, f"{r['speed_kmh']:g}")]
            assert close(row["a_wz [m/s²]"], r["iso_awz_wk"])
            assert close(row["VDV [m/s^1.75]"], r["iso_vdv_z"])
            assert row["comfort reaction (Annex C)"] == iso2631.comfort_reaction(r["iso_awz_wk"])
            checked += 1
        # The default level: at most "fairly uncomfortable", a_wz < 0.8 m/s^2.
        found = speed_ranges([r["speed_kmh"] for r in rows], [r["iso_awz_wk"] for r in rows],
                             0.8)
        row = rows_by(tables["passing_speed"], "design")[(label,)]
        assert row["comfortable [km/h]"] == (", ".join(
            f"{a:.1f}-{b:.1f}" for a, b in found.comfortable) or "none")
        assert row["crossings [km/h]"] == (", ".join(
            f"{v:.1f}" for v in found.crossings) or "none")
    assert checked >= 3 * len(study["settings"]["speeds_kmh"])


@pytest.mark.slow
def test_speed_limit_table_equals_study_json(study, live_page):
    rows = rows_by(markdown_tables(live_page)["speed_limit"], "design")
    designs = study["speed_limit_study"]["designs"]
    assert len(rows) == len(designs)
    for d in designs:
        row = rows[(d["name"],)]
        assert row["kind"] == d["kind"] and row["shape"] == d["shape"]
        assert close_abs(row["L [m]"], d["length_m"], 3)
        assert close_abs(row["H [mm]"], d["height_m"] * 1000, 1)
        assert close(row["worst <= limit [m/s^2]"], d["worst_at_or_below_limit"])
        assert row["comfortable [km/h]"] == (", ".join(
            f"{a:.1f}-{b:.1f}" for a, b in d["comfortable_kmh"]) or "none")
        assert row["comfort crossings [km/h]"] == (", ".join(
            f"{v:.1f}" for v in d["comfort_crossings_kmh"]) or "none")
        assert row["discomfort crossings [km/h]"] == (", ".join(
            f"{v:.1f}" for v in d["discomfort_crossings_kmh"]) or "none")
        frm = d["uncomfortable_from_kmh"]
        assert row["uncomfortable from [km/h]"] == ("never" if frm is None else f"{frm:.1f}")


@pytest.mark.slow
def test_fleet_table_equals_study_json_and_says_whether_goals_are_met(study_run, study,
                                                                       live_page):
    fs = study["fleet_study"]
    assert [f["vehicle"] for f in fs["settings"]["fleet"]] == [
        "bmw_e90", "jeep_cherokee", "city_bus", "uaz_ambulance"]
    rows = markdown_tables(live_page)["fleet_speed_limit"]
    assert len(rows) == sum(len(d["vehicles"]) for d in fs["designs"])
    assert {d["kind"] for d in fs["designs"]} == {"preset", "optimised"}
    i = 0
    for d in fs["designs"]:
        assert rows[i]["design"] == d["name"]
        assert rows[i]["design meets every goal"] == ("yes" if d["goals_met"] else "NO")
        assert rows[i]["binding constraint"] == d["binding_constraint"]
        for v in d["vehicles"]:
            row = rows[i]
            assert (row["vehicle"], row["role"]) == (v["vehicle"], v["role"])
            assert close(row["worst <= limit [m/s^2]"], v["worst_at_or_below_limit"])
            assert row["comfortable [km/h]"] == (", ".join(
                f"{a:.1f}-{b:.1f}" for a, b in v["comfortable_kmh"]) or "none")
            frm = v["uncomfortable_from_kmh"]
            assert row["uncomfortable from [km/h]"] == ("never" if frm is None else f"{frm:.1f}")
            i += 1
    if not fs["any_design_meets_every_goal"]:
        assert "No design, preset or optimised, meets every goal" in live_page
    assert (study_run[0] / "report" / "figures" / "fleet_speed_limit_study.png").is_file()
    assert (study_run[0] / "fleet_study.csv").is_file()
    assert "vehicle of the pipeline's runs | paper" in live_page
    # The optimiser's verdict on its own design and the study's agree.
    optimised = [d for d in fs["designs"] if d["kind"] == "optimised"]
    assert all(d["goals_met"] == d["result_goals_met"] for d in optimised)


@pytest.mark.slow
def test_page_holds_settings_and_notes(study, live_page):
    assert "## Settings" in live_page and "## Notes" in live_page
    assert study["notes"]["lift_off"] in live_page
    assert study["notes"]["window"] in live_page
    bound = "on a bound" if study["optimisation"]["half_sine"]["on_bound"] else "interior"
    assert f"half-sine: the optimum is {bound}" in live_page
    # The computed time series agree with the study's runs.
    assert "(equal)" in live_page and "DIFFERENT" not in live_page
    # run.sh's report compared itself with the tables rebuilt from the log.
    assert "Tables rebuilt from study.mcap alone (its run messages, with the study record's " \
           "labels): identical to these" in live_page


# -- from the log alone ---------------------------------------------------------------------------

@pytest.mark.slow
def test_report_from_the_log_has_the_same_tables(live_page, log_report):
    out, proc = log_report
    page = (out / "report.md").read_text()
    assert proc.stdout.strip() == str(out / "report.md")
    assert "MCAP log" in page and "recomputed from the log's own run messages" in page
    live, rebuilt = markdown_tables(live_page), markdown_tables(page)
    assert set(live) == set(rebuilt)
    for key in live:
        assert rebuilt[key] == live[key], f"table {key} differs"
    # Every number of the study record that the runs give, the runs give exactly.
    m = re.search(r"of the study record's (\d+) numbers that the runs reproduce, (\d+) are "
                  r"equal to the recomputed ones\.", page)
    assert m and m.group(1) == m.group(2) and int(m.group(1)) > 500
    assert {p.name for p in (out / "figures").glob("*.png")} == set(
        Path(p).name for p in re.findall(r"\((figures/[^)]+\.png)\)", page))


@pytest.mark.slow
def test_report_from_the_runs_alone_says_what_it_cannot_tell(study_run, study, ros_env,
                                                             tmp_path):
    proc = humps(ros_env, "report", study_run[0] / "study.mcap", "--out", tmp_path,
                 "--runs-only")
    assert proc.returncode == 0, proc.stderr
    page = (tmp_path / "report.md").read_text()
    assert "Which evaluations were the GA's and which the sweep's: the log's runs do not say" \
        in page
    tables = markdown_tables(page)
    # What the runs can tell is what the study said: the Fig. 11 comparison ...
    assert tables["comparison_per_speed"] == markdown_tables(
        (study_run[0] / "report" / "report.md").read_text())["comparison_per_speed"]
    # ... and the baseline of the optimised shape, with GA and sweep shown together.
    row = rows_by(tables["optimisation"], "shape")[("half-sine",)]
    assert close(row["y(3.5 m) [m/s²]"], study["optimisation"]["half_sine"]["objective_before"])
    ga, sweep = (study["optimisation"]["half_sine"][k]["evaluated"] for k in ("ga", "sweep"))
    distinct = {e["length_m"] for e in ga + sweep}
    assert row["GA designs"] == f"{len(distinct)} (GA + sweep)"
    best = min(e["objective"] for e in ga + sweep)
    assert close(row["y(opt) [m/s²]"], best)


# -- what is missing, and bad paths ---------------------------------------------------------------

@pytest.mark.slow
def test_incomplete_results_give_a_report_of_what_is_there(study_run, ros_env, tmp_path):
    study = json.loads((study_run[0] / "study.json").read_text())
    del study["optimisation"]                              # no optimisation
    del study["relative_maximum"]["trapezoidal"]           # a shape missing
    del study["circular_vs_half_sine"]["4.5"]["circular"]  # half a comparison
    folder = tmp_path / "incomplete"
    folder.mkdir()
    (folder / "study.json").write_text(json.dumps(study))
    proc = humps(ros_env, "report", folder)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    page = (folder / "report" / "report.md").read_text()
    lacking = page.split("## What this report lacks", 1)[1].split("\n## ", 1)[0]
    assert "the optimisation (Figs. 12-14, the objective against length): absent" in lacking
    assert "the relative-maximum scan of trapezoidal: absent" in lacking
    assert "the comparison at L = 4.5 m has no circular runs" in lacking
    assert "missing: the optimisation" in proc.stderr
    # What is there is still reported.
    tables = markdown_tables(page)
    assert "comparison_per_speed" in tables and "speed_limit" in tables
    assert "optimisation" not in tables
    for link in re.findall(r"\((figures/[^)]+\.png)\)", page):
        assert png_size(folder / "report" / link) is not None
    assert "fig11_rms_circular_half_sine.png" in page
    assert "fig12_" not in page


@pytest.mark.slow
def test_a_shape_missing_from_the_optimisation_is_named(study_run, ros_env, tmp_path):
    study = json.loads((study_run[0] / "study.json").read_text())
    study["settings"]["shapes"] = ["sinusoidal", "half_sine"]   # sinusoidal never ran
    del study["optimisation"]["half_sine"]["sweep"]
    (tmp_path / "study.json").write_text(json.dumps(study))
    proc = humps(ros_env, "report", tmp_path, "--out", tmp_path / "r")
    assert proc.returncode == 0, proc.stderr
    page = (tmp_path / "r" / "report.md").read_text()
    assert "the optimisation of sinusoidal: absent (the settings list it)" in page
    assert "the optimisation of half_sine: no reference sweep" in page
    row = rows_by(markdown_tables(page)["optimisation"], "shape")[("half-sine",)]
    assert row["L opt sweep [m]"] == "–"


def _one_line_error(proc):
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode != 0
    assert len(lines) == 1 and lines[0].startswith("humps report: error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


def test_bad_paths_give_one_line_and_a_non_zero_exit(ros_env, tmp_path):
    assert "no such file" in _one_line_error(humps(ros_env, "report", tmp_path / "nothing"))
    assert "without study.json or study.mcap" in _one_line_error(
        humps(ros_env, "report", tmp_path))
    (tmp_path / "notes.txt").write_text("hello")
    assert "neither a results folder" in _one_line_error(
        humps(ros_env, "report", tmp_path / "notes.txt"))
    bad_json = tmp_path / "bad"
    bad_json.mkdir()
    (bad_json / "study.json").write_text("{not json")
    assert "not valid JSON" in _one_line_error(humps(ros_env, "report", bad_json))
    (tmp_path / "other.json").write_text("[1, 2]")
    assert "not the results of a humps study" in _one_line_error(
        humps(ros_env, "report", tmp_path / "other.json"))


@pytest.mark.slow
def test_a_truncated_log_gives_one_line(study_run, ros_env, tmp_path):
    broken = tmp_path / "broken.mcap"
    with (study_run[0] / "study.mcap").open("rb") as handle:
        broken.write_bytes(handle.read(3_000_000))
    assert "truncated or not finished" in _one_line_error(humps(ros_env, "report", broken))
    empty = tmp_path / "empty.mcap"
    shutil.copy(broken, empty)
    empty.write_bytes(b"\x89MCAP0\r\n")
    _one_line_error(humps(ros_env, "report", empty))


@pytest.mark.slow
def test_quick_study_verdicts_agree_with_their_rows_and_name_what_they_used(study, live_page):
    """run.sh --quick's own study (optimised designs included): the limit and limit + band
    simulated, each 'met' only where its row shows it, and the tables say on what."""
    from humps_sim.apps.study_results import limit_goal_misses

    ls, fs = study["speed_limit_study"], study["fleet_study"]
    limit = ls["settings"]["speed_limit_kmh"]
    harsh = limit + ls["settings"]["tolerance_band_kmh"]
    for part, rows in (("limit", [(d, True) for d in ls["designs"]]),
                       ("fleet", [(v, v["role"] in ("car", "van"))
                                  for d in fs["designs"] for v in d["vehicles"]])):
        for row, slowed in rows:
            speeds = [r["speed_kmh"] for r in row["per_speed"]]
            assert limit in speeds and harsh in speeds, (part, speeds)
            calm = any(a <= min(speeds) and b >= limit for a, b in row["comfortable_kmh"])
            frm = row["uncomfortable_from_kmh"]
            shown = calm and (not slowed or (frm is not None and frm <= harsh))
            assert row["goal_met"] == shown, (part, row.get("name", row.get("vehicle")))
    for d in ls["designs"]:
        assert (limit_goal_misses(d, ls["settings"]) == []) == d["goal_met"]
    table = rows_by(markdown_tables(live_page)["speed_limit"], "design")
    for d in ls["designs"]:
        assert (table[(d["name"],)]["goal"] == "met") == d["goal_met"]
    speeds_text = ", ".join(f"{s:g}" for s in ls["settings"]["speeds_kmh"]) + " km/h"
    assert f"vehicle paper, {ls['settings']['metric']}" in live_page
    assert f"Vehicle: paper. Speeds simulated: {speeds_text}." in live_page
    assert "Speeds simulated: " + ", ".join(
        f"{s:g}" for s in fs["settings"]["speeds_kmh"]) + " km/h" in live_page
