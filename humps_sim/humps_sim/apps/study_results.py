"""The study's results, in one place: their layout on disk and in the log, and their analysis.

``humps study`` writes a results folder (``study.json`` and CSV files, see
:func:`write_results`) and publishes its ``study.json`` once into its own
log as one ``std_msgs/String`` on ``<namespace>/study_results`` (the
*record*, sent by ``humps_sim.ros.study_record``). ``humps report`` reads
either. Both import this module, so the file names, the record's format and
the figures derived from per-speed rows (relative maxima, differences,
passing-speed ranges) are defined once. ROS-free.

The record: the recorder records every topic of the namespace, so the log
then holds, besides every run's messages, the study's settings and
structure: which designs the GA evaluated and which the sweep did, the
search bounds, the speeds. The report rebuilt from the log takes its numbers
from the run messages and only these labels and settings from the record.
Why a topic and not an MCAP attachment: the recorder owns the file while it
runs and finishes it on shutdown; a topic needs no second writer and no
rewrite of a finished file, and the record replays and shows in
``humps info`` like every other message.
"""

from __future__ import annotations

import csv
import json
import statistics
from pathlib import Path

from humps_sim.core.results import measure_json_key

STUDY_RECORD_TOPIC = "study_results"
STUDY_RECORD_TYPE = "std_msgs/msg/String"
RECORD_FORMAT = "humps-study-record/1"

STUDY_JSON = "study.json"
OPTIMISED_SHAPES = ("sinusoidal", "half_sine", "trapezoidal")
"""Shapes whose length the paper's study optimises (the circular hump is the comparison)."""
PAPER_HEIGHT_M = 0.1
BASELINE_LENGTH_M = 3.5
"""The length every optimised design is compared against (the paper's 3.5 m)."""
COMPARISON_LENGTHS_M = (3.5, 4.5)
"""Lengths of the circular versus half-sine comparison (Fig. 11)."""




def record_text(study: dict) -> str:
    """The message text: the study JSON with a format tag (readers check it)."""
    return json.dumps({"format": RECORD_FORMAT, "study": study})


def parse_record(text: str) -> dict | None:
    """The study dict of a record's text, or None if it is not a study record."""
    try:
        value = json.loads(text)
    except ValueError:
        return None
    if not isinstance(value, dict) or value.get("format") != RECORD_FORMAT:
        return None
    study = value.get("study")
    return study if isinstance(study, dict) else None


# -- figures derived from per-speed rows ----------------------------------------------------

def local_maxima(per_speed, key="rms_az_head"):
    """Interior local maxima of ``key`` over speed: [(speed_kmh, value)], largest first."""
    values = [row[key] for row in per_speed]
    peaks = [(per_speed[i]["speed_kmh"], values[i]) for i in range(1, len(values) - 1)
             if values[i] >= values[i - 1] and values[i] > values[i + 1]]
    return sorted(peaks, key=lambda p: -p[1])


def relative_maximum(per_speed, key="rms_az_head"):
    """Speed (km/h) of the largest interior local maximum of ``key``, else None."""
    peaks = local_maxima(per_speed, key)
    return peaks[0][0] if peaks else None


def differences(a_rows, b_rows, key):
    rel = [abs(a[key] - b[key]) / max(abs(b[key]), 1e-12) for a, b in zip(a_rows, b_rows)]
    return {"max_relative": max(rel), "median_relative": statistics.median(rel),
            "max_at_kmh": a_rows[rel.index(max(rel))]["speed_kmh"]}


LIMIT_SHAPES = ("circular", "trapezoidal")


def design_ranges(per_speed, metric, comfort, discomfort, limit_kmh, band_kmh,
                  slowed=True) -> dict:
    """Passing-speed figures and the speed-limit verdict of one design on ``metric``, all
    from the same curve (core.speed_range.limit_verdict)."""
    from humps_sim.core.speed_range import limit_verdict, speed_ranges

    key = measure_json_key(metric)
    speeds = [r["speed_kmh"] for r in per_speed]
    values = [r[key] for r in per_speed]
    verdict = limit_verdict(speeds, values, limit_kmh, band_kmh or 0.0, comfort, discomfort,
                            slowed)
    ratio = (speed_ranges(speeds, values, comfort, limit_kmh).ratio_above_below
             if len(speeds) >= 2 else None)
    return {
        "values": values,
        "speeds_simulated_kmh": speeds,
        "comfortable_kmh": [list(r) for r in verdict.comfortable],
        "comfort_crossings_kmh": list(verdict.comfort_crossings),
        "uncomfortable_from_kmh": verdict.uncomfortable_from,
        "discomfort_crossings_kmh": list(verdict.discomfort_crossings),
        "worst_at_or_below_limit": verdict.worst_at_or_below_limit,
        "value_at_limit": verdict.value_at_limit,
        "value_at_limit_plus_band": verdict.value_at_limit_plus_band,
        "ratio_above_below": ratio,
        "goal_met": verdict.met,
        "goal_misses": list(verdict.misses),
    }


def limit_goal_misses(design: dict, settings: dict) -> list[str] | None:
    """What a design of the speed-limit study misses of the study's goal; [] if it meets it.

    The goal is the one the study optimises for (the optimiser's 'goal'
    objective with one vehicle): comfortable (metric <= comfort threshold) at
    or below the limit, and uncomfortable (metric >= discomfort threshold) from
    limit + band.  It is judged on the curve the design's row shows
    (core.speed_range.limit_verdict): the speeds simulated, which the study
    makes include the limit and limit + band, and the interpolation between
    them, so that a design whose own row is comfortable only to a speed below
    the limit is never "met".  It is computed here from the stored per-speed
    rows, so that results written before this rule are judged by it too.  None:
    the design holds no per-speed rows.
    """
    from humps_sim.core.speed_range import limit_verdict

    rows = design.get("per_speed") or []
    if not rows:
        return None
    key = measure_json_key(settings["metric"])
    verdict = limit_verdict([r["speed_kmh"] for r in rows], [r[key] for r in rows],
                            settings["speed_limit_kmh"], settings.get("tolerance_band_kmh") or 0.0,
                            settings["comfort_threshold"], settings["discomfort_threshold"])
    return list(verdict.misses)


def limit_study_vehicle(study: dict) -> str:
    """The vehicle of the speed-limit study's runs (results before it was stored there: the
    study's)."""
    ls = (study.get("speed_limit_study") or {}).get("settings") or {}
    return (ls.get("vehicle_name") or (study.get("settings") or {}).get("vehicle_name")
            or "paper")


def verdict_speeds_of(settings: dict, designs=()) -> list:
    """The speeds a study's verdicts were decided on: those its designs' rows hold (the
    settings' for results that hold no rows)."""
    speeds = sorted({round(r["speed_kmh"], 6) for d in designs
                     for rows in ([d.get("per_speed") or []]
                                  + [v.get("per_speed") or [] for v in d.get("vehicles", [])])
                     for r in rows})
    return speeds or list(settings.get("speeds_kmh") or [])


def simulated_speeds_text(speeds_kmh) -> str:
    """'10, 20, 30, 40, 60 km/h': the speeds a verdict's table or figure was decided on."""
    return ", ".join(f"{s:g}" for s in speeds_kmh) + " km/h"


# -- the results folder ---------------------------------------------------------------------

def write_results(study: dict, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = [out / STUDY_JSON, out / "per_speed.csv", out / "optimisation.csv",
             out / "evaluations.csv"]
    files[0].write_text(json.dumps(study, indent=2))
    with files[1].open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["case", "shape", "length_m", "speed_kmh", "rms_az_head_mps2",
                         "rms_ax_head_mps2", "peak_az_head_mps2", "rms_az_body_mps2",
                         "min_tyre_force_n", "lift_off"])
        for length, part in study["circular_vs_half_sine"].items():
            for shape in ("circular", "half_sine"):
                for r in part[shape]["per_speed"]:
                    writer.writerow(["fig11", shape, length, r["speed_kmh"], r["rms_az_head"],
                                     r["rms_ax_head"], r["peak_az_head"], r["rms_az_body"],
                                     r["min_tyre_force_n"], r["lift_off"]])
        for shape, entry in study["optimisation"].items():
            for case, rows, length in (("before", entry["ga"]["baseline_per_speed"],
                                        BASELINE_LENGTH_M),
                                       ("after", entry["ga"]["best_per_speed"],
                                        entry["optimum_length_m"])):
                for r in rows:
                    writer.writerow([case, shape, length, r["speed_kmh"], r["rms_az_head"],
                                     r["rms_ax_head"], r["peak_az_head"], r["rms_az_body"],
                                     r["min_tyre_force_n"], r["lift_off"]])
    with files[2].open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["shape", "optimum_length_m", "objective_before_mps2",
                         "objective_after_mps2", "objective_change", "mean_rms_az_change",
                         "mean_rms_ax_change", "on_bound", "sweep_optimum_length_m",
                         "sweep_optimum_objective_mps2", "ga_evaluations"])
        for shape, e in study["optimisation"].items():
            writer.writerow([shape, e["optimum_length_m"], e["objective_before"],
                             e["objective_after"], e["objective_change_relative"],
                             e["mean_rms_az_change_relative"], e["mean_rms_ax_change_relative"],
                             e["on_bound"], e["sweep_optimum_length_m"],
                             e["sweep_optimum_objective"], e["ga"]["evaluations"]])
    with files[3].open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["shape", "algorithm", "order", "length_m", "objective_mps2",
                         "mean_rms_az_mps2", "mean_rms_ax_mps2"])
        for shape, e in study["optimisation"].items():
            for algorithm in ("ga", "sweep"):
                for i, row in enumerate(e[algorithm]["evaluated"]):
                    writer.writerow([shape, algorithm, i, row["length_m"], row["objective"],
                                     row["mean_rms_az"], row["mean_rms_ax"]])
    if "speed_limit_study" in study:
        path = out / "limit_study.csv"
        files.append(path)
        with path.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["name", "kind", "shape", "length_m", "height_m", "ramp_ratio",
                             "worst_at_or_below_limit", "uncomfortable_from_kmh",
                             "comfortable_kmh", "ratio_above_below", "goal_met", "goal_missed",
                             "vehicle", "metric", "comfort_threshold", "discomfort_threshold",
                             "speeds_simulated_kmh"])
            settings = study["speed_limit_study"]["settings"]
            vehicle = limit_study_vehicle(study)
            for d in study["speed_limit_study"]["designs"]:
                misses = limit_goal_misses(d, settings)
                writer.writerow([d["name"], d["kind"], d["shape"], d["length_m"], d["height_m"],
                                 d["ramp_ratio"], d["worst_at_or_below_limit"],
                                 d["uncomfortable_from_kmh"],
                                 ";".join(f"{a:.1f}-{b:.1f}" for a, b in d["comfortable_kmh"]),
                                 d["ratio_above_below"], "" if misses is None else not misses,
                                 "; ".join(misses or ()), vehicle, settings["metric"],
                                 settings["comfort_threshold"], settings["discomfort_threshold"],
                                 ";".join(f"{r['speed_kmh']:g}" for r in d.get("per_speed", []))])
    if "fleet_study" in study:
        path = out / "fleet_study.csv"
        files.append(path)
        with path.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["design", "kind", "shape", "length_m", "height_m", "ramp_ratio",
                             "vehicle", "role", "comfort_threshold", "worst_at_or_below_limit",
                             "uncomfortable_from_kmh", "comfortable_kmh", "design_goals_met",
                             "binding_constraint", "metric", "discomfort_threshold",
                             "vehicle_goal_met", "speeds_simulated_kmh"])
            fleet_settings = study["fleet_study"]["settings"]
            for d in study["fleet_study"]["designs"]:
                for v in d["vehicles"]:
                    writer.writerow([d["name"], d["kind"], d["shape"], d["length_m"],
                                     d["height_m"], d["ramp_ratio"], v["vehicle"], v["role"],
                                     v["comfort_threshold"], v["worst_at_or_below_limit"],
                                     v["uncomfortable_from_kmh"],
                                     ";".join(f"{a:.1f}-{b:.1f}" for a, b in v["comfortable_kmh"]),
                                     d["goals_met"], d["binding_constraint"],
                                     fleet_settings["metric"],
                                     fleet_settings["discomfort_threshold"], v.get("goal_met", ""),
                                     ";".join(f"{r['speed_kmh']:g}"
                                              for r in v.get("per_speed", []))])
    return files
