"""The report page: tables from the study, the figures, the settings and the notes.

``tables(study, level)`` turns a study (``sources.Source.study``) into the
report's tables; they are the same code for a results folder and a log, so
two sources with the same numbers give the same tables, character for
character.  ``build(...)`` lays out the page as blocks (headings,
paragraphs, lists, tables, figures) and ``render_markdown`` /
``render_html`` write them.  Each Markdown table is preceded by an HTML
comment ``<!-- table:KEY -->`` so that a program (the tests) can find it.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass, field

from humps_sim.apps.report.formatting import height_value, length_text, length_value
from humps_sim.apps.study_results import (
    limit_goal_misses,
    limit_study_vehicle,
    simulated_speeds_text,
    verdict_speeds_of,
)
from humps_sim.core.iso2631_limits import COMFORT_REACTIONS, comfort_reaction
from humps_sim.core.speed_range import speed_ranges

DASH = "–"


@dataclass
class Table:
    key: str
    title: str
    columns: list
    rows: list = field(default_factory=list)
    note: str = ""


@dataclass(frozen=True)
class ComfortLevel:
    """A comfort reaction of ISO 2631-1 Annex C that a hump should not exceed."""

    name: str
    label: str
    threshold_mps2: float   # a_wz at most this: the start of the next, worse reaction
    meaning: str

    @property
    def legend(self) -> str:
        # Short: it shares a two-column legend with the designs.
        if self.name == "custom":
            return f"chosen level: a_wz <= {self.threshold_mps2:g} m/s²"
        return f"at most '{self.label}' (< {self.threshold_mps2:g})"


def comfort_levels() -> dict:
    """Annex C's reactions as levels: 'at most X' = below the start of the next reaction."""
    reactions = COMFORT_REACTIONS
    out = {}
    for (_, _, label), (low_next, _, label_next) in zip(reactions[:-1], reactions[1:]):
        name = label.replace(" ", "_")
        out[name] = ComfortLevel(name, label, low_next,
                                 f"at most '{label}': a_wz below {low_next:g} m/s², where "
                                 f"'{label_next}' starts")
    return out


def custom_level(threshold: float) -> ComfortLevel:
    return ComfortLevel("custom", f"a_wz <= {threshold:g} m/s²", threshold,
                        f"a_wz at most {threshold:g} m/s² (given with --comfort-threshold)")


# -- formatting -----------------------------------------------------------------------------

def num(x, digits: int = 4) -> str:
    """Significant digits; a dash for a missing or undefined value."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return DASH
    return f"{x:.{digits}g}"


def fixed(x, decimals: int) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return DASH
    return f"{x:.{decimals}f}"


def pct(x, decimals: int = 1) -> str:
    if x is None:
        return DASH
    return f"{x * 100:+.{decimals}f}"


def kmh(x) -> str:
    return fixed(x, 1)


def kmh_list(values) -> str:
    return ", ".join(f"{v:.1f}" for v in values) if values else "none"


def ranges_text(ranges) -> str:
    return ", ".join(f"{a:.1f}-{b:.1f}" for a, b in ranges) if ranges else "none"


def shape_name(shape: str) -> str:
    return {"half_sine": "half-sine"}.get(shape, shape)


# -- the tables -----------------------------------------------------------------------------

def settings_table(study: dict, source) -> Table:
    s = study.get("settings") or {}
    t = Table("settings", "Settings of the study", ["setting", "value"])

    def add(name, value):
        t.rows.append([name, value])

    if s.get("inferred_from_runs"):
        t.note = "Inferred from the log's runs (the log holds no study record)."
    if "shapes" in s:
        add("shapes optimised", ", ".join(shape_name(x) for x in s["shapes"]) or "none")
    if "speeds_kmh" in s:
        add("speeds of the objective [km/h]", ", ".join(f"{v:g}" for v in s["speeds_kmh"]))
    if "length_bounds_m" in s:
        add("length bounds [m]", f"{length_value(s['length_bounds_m'][0])} to "
            f"{length_value(s['length_bounds_m'][1])}")
    if "height_m" in s:
        add("height H [mm]", height_value(s["height_m"]))
    if "ramp_ratio" in s:
        add("trapezoid ramp ratio", f"{s['ramp_ratio']:g}")
    if "baseline_length_m" in s:
        add("baseline length [m]", length_value(s["baseline_length_m"]))
    if "objective" in s:
        add("objective", s["objective"])
    for key, name in (("population", "GA population"), ("generations", "GA generations"),
                      ("sweep_points", "sweep points"), ("seed", "seed")):
        if key in s:
            add(name, str(s[key]))
    if "relative_maximum_scan_kmh" in s:
        scan = s["relative_maximum_scan_kmh"]
        add("relative-maximum scan [km/h]", f"{scan[0]:g} to {scan[-1]:g} ({len(scan)} speeds)"
            if scan else "none")
    ls = (study.get("speed_limit_study") or {}).get("settings")
    if ls:
        add("speed-limit study", f"limit {ls['speed_limit_kmh']:g} km/h, band "
            f"{ls['tolerance_band_kmh']:g} km/h, metric {ls['metric']} ({ls['metric_unit']}), "
            f"comfortable <= {ls['comfort_threshold']:g}, uncomfortable >= "
            f"{ls['discomfort_threshold']:g}, GA {ls['population']} x {ls['generations']}")
    if s.get("vehicle_name"):
        add("vehicle of the pipeline's runs", s["vehicle_name"])
    add("road", f"ISO 8608 class {s['road_class']}" if s.get("road_class")
        else "smooth (no ISO 8608 road class)")
    fs = (study.get("fleet_study") or {}).get("settings")
    if fs:
        add("fleet speed-limit study", ", ".join(
            f"{f['vehicle']} ({f['role']}, comfortable <= {f['comfort_threshold']:.3g})"
            for f in fs["fleet"]) + f"; GA {fs['population']} x {fs['generations']}, "
            f"shapes {', '.join(fs['shapes'])}")
    return t


def comparison_tables(study: dict) -> list:
    comparison = study.get("circular_vs_half_sine") or {}
    if not comparison:
        return []
    summary = Table("comparison_summary",
                    "Circular versus half-sine (Fig. 11): relative difference of half-sine "
                    "from circular",
                    ["L [m]", "max a_z [%]", "at [km/h]", "median a_z [%]", "max a_x [%]",
                     "at [km/h]", "median a_x [%]"])
    per_speed = Table("comparison_per_speed", "Head RMS of circular and half-sine (Fig. 11)",
                      ["L [m]", "speed [km/h]", "circular a_z [m/s²]", "half-sine a_z [m/s²]",
                       "circular a_x [m/s²]", "half-sine a_x [m/s²]", "lift-off (c / h)"])
    for length, part in comparison.items():
        dz, dx = part.get("rms_az_difference"), part.get("rms_ax_difference")
        if dz and dx:
            summary.rows.append([length_value(float(length)), fixed(dz["max_relative"] * 100, 2),
                                 f"{dz['max_at_kmh']:g}", fixed(dz["median_relative"] * 100, 2),
                                 fixed(dx["max_relative"] * 100, 2), f"{dx['max_at_kmh']:g}",
                                 fixed(dx["median_relative"] * 100, 2)])
        circ = {round(r["speed_kmh"], 6): r for r in (part.get("circular") or {}).get(
            "per_speed") or []}
        half = {round(r["speed_kmh"], 6): r for r in (part.get("half_sine") or {}).get(
            "per_speed") or []}
        for v in sorted(set(circ) | set(half)):
            c, h = circ.get(v, {}), half.get(v, {})
            per_speed.rows.append([
                length_value(float(length)), f"{v:g}", num(c.get("rms_az_head")),
                num(h.get("rms_az_head")),
                num(c.get("rms_ax_head")), num(h.get("rms_ax_head")),
                f"{_yes(c.get('lift_off'))} / {_yes(h.get('lift_off'))}"])
    return [t for t in (summary, per_speed) if t.rows]


def _yes(flag) -> str:
    return DASH if flag is None else ("yes" if flag else "no")


def optimisation_tables(study: dict) -> list:
    optimisation = study.get("optimisation") or {}
    if not optimisation:
        return []
    base_l = (study.get("settings") or {}).get("baseline_length_m", 3.5)
    main = Table("optimisation",
                 f"Optimisation of the hump length (Eq. 45): before (L = {length_text(base_l)}) "
                 "and "
                 "after",
                 ["shape", "L opt GA [m]", f"y({length_text(base_l)}) [m/s²]", "y(opt) [m/s²]",
                  "change y [%]", "change mean a_z [%]", "change mean a_x [%]",
                  "L opt sweep [m]", "y sweep [m/s²]", "GA - sweep L [m]", "optimum",
                  "GA designs", "sweep designs"])
    rows = Table("before_after", "Head RMS before and after optimisation (Fig. 12)",
                 ["shape", "speed [km/h]", "a_z before [m/s²]", "a_z after [m/s²]",
                  "a_x before [m/s²]", "a_x after [m/s²]"])
    for shape, e in optimisation.items():
        ga, sweep = e.get("ga") or {}, e.get("sweep") or {}
        unlabelled = e.get("evaluated_unlabelled")
        if unlabelled is not None:
            main.note = ("From the log alone: the GA's and the sweep's designs cannot be told "
                         "apart, so 'L opt GA' is the best design evaluated and the sweep "
                         "columns are empty.")
        bound = e.get("on_bound")
        main.rows.append([
            shape_name(shape), length_value(e.get("optimum_length_m")),
            num(e.get("objective_before")),
            num(e.get("objective_after")), pct(e.get("objective_change_relative")),
            pct(e.get("mean_rms_az_change_relative")), pct(e.get("mean_rms_ax_change_relative")),
            length_value(e.get("sweep_optimum_length_m")) if sweep else DASH,
            num(e.get("sweep_optimum_objective")) if sweep else DASH,
            length_value(e.get("ga_vs_sweep_length_m")) if sweep and ga else DASH,
            DASH if bound is None else ("on bound" if bound else "interior"),
            str(len(ga.get("evaluated") or [])) if ga else
            (f"{len(unlabelled)} (GA + sweep)" if unlabelled is not None else DASH),
            str(len(sweep.get("evaluated") or [])) if sweep else DASH])
        before = ga.get("baseline_per_speed") or e.get("baseline_per_speed") or []
        after = ga.get("best_per_speed") or e.get("best_per_speed") or []
        after_by = {round(r["speed_kmh"], 6): r for r in after}
        for b in before:
            a = after_by.get(round(b["speed_kmh"], 6), {})
            rows.rows.append([shape_name(shape), f"{b['speed_kmh']:g}", num(b["rms_az_head"]),
                              num(a.get("rms_az_head")), num(b["rms_ax_head"]),
                              num(a.get("rms_ax_head"))])
    out = [main] + ([rows] if rows.rows else [])
    pareto = Table("pareto", "Pareto front (two-objective search)",
                   ["shape", "L [m]", "H [mm]", "mean a_z [m/s²]", "mean a_x [m/s²]"])
    for shape, e in optimisation.items():
        for p in (e.get("ga") or {}).get("pareto") or []:
            pareto.rows.append([shape_name(shape), length_value(p["length_m"]),
                                height_value(p["height_m"]), num(p["mean_rms_az"]),
                                num(p["mean_rms_ax"])])
    if pareto.rows:
        out.append(pareto)
    return out


def maxima_table(study: dict) -> list:
    maxima = study.get("relative_maximum") or {}
    if not maxima:
        return []
    t = Table("relative_maximum",
              "Speed of the relative maximum of head RMS a_z (paper: about 22 km/h)",
              ["shape", "at the baseline [km/h]", "other local maxima [km/h]",
               "a_x maximum [km/h]", "optimum L [m]", "at the optimum [km/h]"])
    for shape, row in maxima.items():
        others = [f"{v:g}" for v, _ in (row.get("az_local_maxima") or [])[1:]]
        t.rows.append([
            shape_name(shape), _speed_or_none(row.get("az_relative_maximum_kmh")),
            ", ".join(others) or DASH, _speed_or_none(row.get("ax_relative_maximum_kmh")),
            length_value(row.get("optimum_length_m")),
            _speed_or_none(row.get("az_relative_maximum_optimum_kmh"))
            if "optimum_length_m" in row else DASH])
    if any(r.get("scan_is_every_speed_of_the_design") for r in maxima.values()):
        t.note = ("From the log alone: the scan is every speed the log holds for the design "
                  "(the scan and the objective's speeds cannot be told apart).")
    return [t]


def _speed_or_none(v) -> str:
    return "none" if v is None else f"{v:g}"


def iso_tables(study: dict, level: ComfortLevel) -> list:
    from humps_sim.apps.report.figures import iso_designs

    designs = iso_designs(study)
    if not designs:
        return []
    iso = Table("iso2631", "ISO 2631-1 figures per design and speed (head, vertical)",
                ["design", "speed [km/h]", "a_wz [m/s²]", "VDV [m/s^1.75]",
                 "comfort reaction (Annex C)"])
    iso.note = ("a_wz: Wk-weighted RMS of the head vertical acceleration over the run window; "
                "VDV: its vibration dose value; the comfort reaction is Annex C's for a_wz "
                "(the vertical axis alone: the results hold no fore-aft weighted value; the "
                "ranges overlap, so a value may read two reactions).")
    ranges = Table("passing_speed", f"Passing-speed ranges within the chosen comfort level: "
                                    f"{level.meaning}",
                   ["design", "comfortable [km/h]", "crossings [km/h]",
                    "above the level from [km/h]"])
    ranges.note = ("Linear interpolation between the speeds evaluated (the response is not "
                   "monotonic in speed); 'none' under crossings: the design stays on one side "
                   "over the whole range.")
    for label, _, rows in designs:
        for r in rows:
            value = r.get("iso_awz_wk")
            iso.rows.append([label, f"{r['speed_kmh']:g}", num(value), num(r.get("iso_vdv_z")),
                             comfort_reaction(value) if value is not None else DASH])
        if len(rows) >= 2 and all(r.get("iso_awz_wk") is not None for r in rows):
            found = speed_ranges([r["speed_kmh"] for r in rows],
                                 [r["iso_awz_wk"] for r in rows], level.threshold_mps2)
            frm = found.uncomfortable_from  # km/h: the speeds given were
            ranges.rows.append([label, ranges_text(found.comfortable),
                                kmh_list(found.crossings),
                                "never" if frm is None else kmh(frm)])
    return [t for t in (iso, ranges) if t.rows]


def limit_tables(study: dict) -> list:
    ls = study.get("speed_limit_study")
    designs = (ls or {}).get("designs") or []
    if not designs:
        presets = study.get("presets_in_log") or []
        if not presets:
            return []
        t = Table("presets_in_log", "Presets found in the log (speed-limit settings unknown)",
                  ["design", "shape", "L [m]", "H [mm]", "speeds [km/h]"])
        for d in presets:
            t.rows.append([d["name"], d["shape"], length_value(d["length_m"]),
                           height_value(d["height_m"]),
                           ", ".join(f"{r['speed_kmh']:g}" for r in d["per_speed"])])
        return [t]
    st = ls["settings"]
    unit = st.get("metric_unit", "")
    t = Table("speed_limit",
              f"Speed-limit study: {st['speed_limit_kmh']:g} km/h limit, vehicle "
              f"{limit_study_vehicle(study)}, {st['metric']} ({st['metric_meaning']}, {unit})",
              ["design", "kind", "shape", "L [m]", "H [mm]", "ramp ratio",
               f"worst <= limit [{unit}]", "comfortable [km/h]", "comfort crossings [km/h]",
               "uncomfortable from [km/h]", "discomfort crossings [km/h]", "above / below",
               "goal"])
    harsh_from = st["speed_limit_kmh"] + (st.get("tolerance_band_kmh") or 0.0)
    t.note = (f"Vehicle: {limit_study_vehicle(study)}. Speeds simulated: "
              f"{simulated_speeds_text(verdict_speeds_of(st, designs))}. "
              f"Comfortable: {st['metric']} <= {st['comfort_threshold']:g} {unit}; "
              f"uncomfortable: >= {st['discomfort_threshold']:g} {unit}. 'Uncomfortable from' "
              "is the speed from which the design stays uncomfortable up to the last speed; "
              "every crossing of each threshold is listed (linear interpolation between the "
              "speeds evaluated). 'above / below': mean metric above the limit over the mean "
              f"at or below it. 'goal': the study's goal, comfortable at or below "
              f"{st['speed_limit_kmh']:g} km/h and uncomfortable from {harsh_from:g} km/h, "
              "judged on the curve of the row (the limit and limit + band are simulated); "
              "'goal missed' says which half is missed.")
    missed = [d["name"] for d in designs if limit_goal_misses(d, st)]
    if missed:
        t.note += f" Goal missed by {', '.join(missed)}."
    for d in designs:
        frm = d.get("uncomfortable_from_kmh")
        t.rows.append([
            d["name"], d.get("kind", DASH), d["shape"], length_value(d["length_m"]),
            height_value(d["height_m"]),
            fixed(d.get("ramp_ratio"), 3) if d["shape"] == "trapezoidal" else DASH,
            num(d.get("worst_at_or_below_limit")), ranges_text(d.get("comfortable_kmh")),
            kmh_list(d.get("comfort_crossings_kmh")), "never" if frm is None else kmh(frm),
            kmh_list(d.get("discomfort_crossings_kmh")), num(d.get("ratio_above_below"), 3),
            goal_cell(limit_goal_misses(d, st))])
    return [t]


def goal_cell(misses) -> str:
    """The speed-limit table's verdict: 'met', 'goal missed: ...' or a dash (no runs)."""
    if misses is None:
        return DASH
    return "goal missed: " + "; ".join(misses) if misses else "met"


def fleet_tables(study: dict) -> list:
    """The fleet speed-limit study: per design and vehicle, and whether any goal was met."""
    fs = study.get("fleet_study")
    if not fs or not fs.get("designs"):
        return []
    st = fs["settings"]
    unit = st.get("metric_unit", "")
    t = Table("fleet_speed_limit",
              f"Fleet speed-limit study: {st['speed_limit_kmh']:g} km/h limit, {st['metric']} "
              f"({st['metric_meaning']}, {unit}), per vehicle",
              ["design", "L [m]", "H [mm]", "vehicle", "role", f"comfortable at most [{unit}]",
               f"worst <= limit [{unit}]", "comfortable [km/h]", "uncomfortable from [km/h]",
               "design meets every goal", "binding constraint"])
    fleet = ", ".join(f"{f['vehicle']} ({f['role']}, run by the {f['evaluated_by']})"
                      for f in st.get("fleet", []))
    t.note = (f"Fleet: {fleet}. Metric: {st['metric']} ({unit}). Speeds simulated: "
              f"{simulated_speeds_text(verdict_speeds_of(st, fs['designs']))}. "
              f"Cars and vans must be comfortable at or below the limit and "
              f"uncomfortable (>= {st['discomfort_threshold']:g} {unit}) from limit + band "
              f"({st['speed_limit_kmh'] + st['tolerance_band_kmh']:g} km/h); buses and "
              "emergency vehicles only comfortable at or below the limit, at their own "
              "threshold. Each verdict is judged on the curve of its vehicle's row. 'Binding "
              "constraint': the requirement with the least margin, or the one missed by "
              "most." + ("" if fs.get("any_design_meets_every_goal") else
                         " No design, preset or optimised, meets every goal of this fleet."))
    for d in fs["designs"]:
        for i, v in enumerate(d["vehicles"]):
            frm = v.get("uncomfortable_from_kmh")
            t.rows.append([
                d["name"] if i == 0 else "", length_value(d["length_m"]) if i == 0 else "",
                height_value(d["height_m"]) if i == 0 else "", v["vehicle"], v["role"],
                num(v["comfort_threshold"], 3), num(v.get("worst_at_or_below_limit")),
                ranges_text(v.get("comfortable_kmh")), "never" if frm is None else kmh(frm),
                ("yes" if d["goals_met"] else "NO") if i == 0 else "",
                d["binding_constraint"] if i == 0 else ""])
    return [t]


def tables(study: dict, source, level: ComfortLevel) -> dict:
    """Every table of the report by section, in page order."""
    return {
        "settings": [settings_table(study, source)],
        "comparison": comparison_tables(study),
        "optimisation": optimisation_tables(study),
        "maxima": maxima_table(study),
        "iso": iso_tables(study, level),
        "limit": limit_tables(study),
        "fleet": fleet_tables(study),
    }


# -- notes ----------------------------------------------------------------------------------

def study_notes(study: dict, source) -> list:
    out = []
    for shape, e in (study.get("optimisation") or {}).items():
        bound = e.get("on_bound")
        if bound is None:
            continue
        if bound:
            out.append(f"{shape_name(shape)}: the optimum is on a bound of the search range: "
                       f"{e.get('bound_note') or 'see the optimisation table'}.")
        else:
            out.append(f"{shape_name(shape)}: the optimum is interior "
                       f"(L = {length_text(e['optimum_length_m'])}).")
    ls = study.get("speed_limit_study") or {}
    verdicts = [(d, limit_goal_misses(d, ls["settings"])) for d in ls.get("designs") or []]
    for d, misses in verdicts:
        # The summary says it too: a design the table shows as "uncomfortable from never"
        # reads as a result, not as the failure of the goal it was optimised for.
        if misses:
            out.append(f"Speed-limit study: {d['name']} ({d.get('kind', 'design')}) misses "
                       f"the goal: {'; '.join(misses)}.")
    if verdicts and all(misses == [] for _, misses in verdicts):
        out.append("Speed-limit study: every design meets the goal.")
    for d in (study.get("fleet_study") or {}).get("designs") or []:
        if not d.get("goals_met", True):
            out.append(f"Fleet speed-limit study: {d['name']} misses its goals (binding: "
                       f"{d.get('binding_constraint') or 'unknown'}).")
    notes = study.get("notes") or {}
    if notes.get("lift_off"):
        out.append(f"Lift-off: {notes['lift_off']}.")
    if notes.get("window"):
        out.append(f"Window: {notes['window']}.")
    w = getattr(source, "window", None)
    if w:
        out.append(f"Window in the log's run messages: {w['start_s']:g}-{w['end_s']:g} s, "
                   f"{w['samples']} samples, "
                   + ("in every run." if w["all_runs"] else
                      f"in {w['runs']} runs ({w['distinct']} different windows)."))
    return out


# -- the page -------------------------------------------------------------------------------

def build(source, table_sets: dict, figures, skipped, checks, lacking, level, info) -> list:
    """The page as blocks.

    ("h", level, text), ("p", text), ("ul", [..]), ("table", T), ("fig", F).
    """
    by_name = {f.name.rsplit(".", 1)[0]: f for f in figures}
    blocks = [("h", 1, "humps study report")]
    blocks.append(("p", f"Source: {source.describe}. Built by `humps report` on "
                        f"{info['built']} in {info['seconds']:.1f} s."))
    blocks.append(("p", "Tables come from the study's numbers ("
                   + ("study.json" if source.kind == "results" else
                      "recomputed from the log's run messages") + "). The time series of "
                   "Figs. 9, 10, 13 and 14 (profiles, head acceleration against time and its "
                   "spectrum) are not stored by the study: they are computed with the same "
                   "model (the ROS-free core) for the designs and speeds the study names, with "
                   f"the model settings of {info['model']}; the check below compares each "
                   "computed run with the study's own figure."))
    if lacking:
        blocks.append(("h", 2, "What this report lacks"))
        blocks.append(("p", "The source does not hold everything a complete study has; the "
                            "report shows what is there. Missing:"))
        blocks.append(("ul", lacking))
    blocks.append(("h", 2, "Settings"))
    blocks.extend(("table", t) for t in table_sets["settings"])
    blocks.append(("h", 2, "Notes"))
    notes = study_notes(source.study, source)
    notes.append(f"Comfort level for the passing-speed ranges: {level.meaning}.")
    blocks.append(("ul", notes))
    prov = list(source.provenance) + list(source.cannot_tell)
    if source.check is not None:
        c = source.check
        text = (f"Cross-check: of the study record's {c['compared']} numbers that the runs "
                f"reproduce, {c['equal']} are equal to the recomputed ones")
        text += "." if not c["differ"] else (
            f"; {len(c['differ'])} differ, e.g. {c['differ'][0][0]}: recorded "
            f"{c['differ'][0][1]:.6g}, recomputed {c['differ'][0][2]:.6g}.")
        if c["missing_rows"] or c["missing_designs"]:
            text += (f" Runs missing from the log: {c['missing_rows']} per-speed rows, "
                     f"{len(c['missing_designs'])} evaluated designs (left out).")
        prov.append(text)
    if info.get("log_check"):
        prov.append(info["log_check"])
    if prov:
        blocks.append(("h", 3, "Where the numbers come from"))
        blocks.append(("ul", prov))
    if checks:
        blocks.append(("h", 3, "Time series computed with the core, against the study's runs"))
        blocks.append(("ul", [line for lines in checks.values() for line in lines]))

    def figs(*names):
        for name in names:
            if name in by_name:
                blocks.append(("fig", by_name[name]))

    shapes = list((source.study.get("optimisation") or {}).keys())
    blocks.append(("h", 2, "1. Hump profiles (Figs. 9 and 10)"))
    figs("fig09_profiles", "fig10_circular_half_sine_inputs")
    blocks.append(("h", 2, "2. Circular versus half-sine (Fig. 11)"))
    blocks.extend(("table", t) for t in table_sets["comparison"])
    figs("fig11_rms_circular_half_sine")
    blocks.append(("h", 2, "3. Optimisation of the length (Fig. 12, the search)"))
    blocks.extend(("table", t) for t in table_sets["optimisation"])
    figs(*[f"fig12_rms_before_after_{s}" for s in shapes])
    figs(*[n for s in shapes for n in (f"objective_vs_length_{s}", f"pareto_{s}")])
    blocks.append(("h", 2, "4. At the relative maximum (Figs. 13 and 14)"))
    blocks.extend(("table", t) for t in table_sets["maxima"])
    figs(*[f"fig13_head_acceleration_{s}" for s in shapes])
    figs(*[f"fig14_psd_{s}" for s in shapes])
    figs(*[n for s in shapes for n in (f"crossing_peak_{s}", f"crossing_{s}")])
    blocks.append(("h", 2, "5. ISO 2631-1 and the suitable passing speeds"))
    blocks.extend(("table", t) for t in table_sets["iso"])
    figs("iso2631_awz_vs_speed", "iso2631_vdv_vs_speed")
    blocks.append(("h", 2, "6. Speed-limit study"))
    if not table_sets["limit"]:
        blocks.append(("p", "The source holds no speed-limit study."))
    blocks.extend(("table", t) for t in table_sets["limit"])
    figs("speed_limit_study")
    if table_sets.get("fleet"):
        blocks.append(("h", 2, "7. Fleet speed-limit study (real vehicles)"))
        blocks.extend(("table", t) for t in table_sets["fleet"])
        figs("fleet_speed_limit_study")
    if skipped:
        blocks.append(("h", 2, "Figures not drawn"))
        blocks.append(("ul", skipped))
    return blocks


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks, figure_dir: str) -> str:
    out = []
    counter = {"table": 0, "fig": 0}
    for block in blocks:
        kind = block[0]
        if kind == "h":
            out.append("#" * block[1] + " " + block[2])
        elif kind == "p":
            out.append(block[1])
        elif kind == "ul":
            out.append("\n".join(f"- {item}" for item in block[1]))
        elif kind == "table":
            t = block[1]
            counter["table"] += 1
            lines = [f"<!-- table:{t.key} -->", f"**Table {counter['table']}: {t.title}**", "",
                     "| " + " | ".join(_md_cell(c) for c in t.columns) + " |",
                     "|" + "|".join(" --- " for _ in t.columns) + "|"]
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in t.rows]
            if t.note:
                lines += ["", f"*{t.note}*"]
            out.append("\n".join(lines))
        elif kind == "fig":
            f = block[1]
            counter["fig"] += 1
            out.append(f"![{f.title}]({figure_dir}/{f.name})\n\n"
                       f"*Figure {counter['fig']}: {f.title}. {f.caption}*")
    return "\n\n".join(out) + "\n"


HTML_STYLE = """
body { font-family: sans-serif; max-width: 60em; margin: 2em auto; padding: 0 1em;
       line-height: 1.4; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: right; }
th { background: #eee; }
td:first-child, th:first-child { text-align: left; }
figure { margin: 1em 0 2em; }
figure img { max-width: 100%; }
figcaption, .note { font-size: 0.9em; color: #333; }
"""


def render_html(blocks, figure_dir: str) -> str:
    e = html.escape
    out = ["<!DOCTYPE html>", "<html lang=\"en\"><head><meta charset=\"utf-8\">",
           "<title>humps study report</title>", f"<style>{HTML_STYLE}</style></head><body>"]
    counter = {"table": 0, "fig": 0}
    for block in blocks:
        kind = block[0]
        if kind == "h":
            out.append(f"<h{block[1]}>{e(block[2])}</h{block[1]}>")
        elif kind == "p":
            out.append(f"<p>{e(block[1])}</p>")
        elif kind == "ul":
            out.append("<ul>" + "".join(f"<li>{e(str(i))}</li>" for i in block[1]) + "</ul>")
        elif kind == "table":
            t = block[1]
            counter["table"] += 1
            rows = "".join("<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in row) + "</tr>"
                           for row in t.rows)
            out.append(f"<table id=\"table-{e(t.key)}\"><caption>Table {counter['table']}: "
                       f"{e(t.title)}</caption><tr>"
                       + "".join(f"<th>{e(c)}</th>" for c in t.columns) + f"</tr>{rows}</table>")
            if t.note:
                out.append(f"<p class=\"note\"><em>{e(t.note)}</em></p>")
        elif kind == "fig":
            f = block[1]
            counter["fig"] += 1
            out.append(f"<figure><img src=\"{e(figure_dir)}/{e(f.name)}\" alt=\"{e(f.title)}\">"
                       f"<figcaption>Figure {counter['fig']}: {e(f.title)}. {e(f.caption)}"
                       "</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def table_text(table_sets: dict) -> str:
    """Every table as plain text: what two sources with the same numbers share exactly."""
    lines = []
    for section in table_sets.values():
        for t in section:
            lines.append(f"[{t.key}] {t.title}")
            lines.append(" | ".join(t.columns))
            lines.extend(" | ".join(row) for row in t.rows)
    return "\n".join(lines)
