"""Offline analysis of IMU recordings (MCAP logs of sensor_msgs/Imu, or CSV files).

``summarise_imu_log`` runs a whole recording through the same stream
processor as the comfort node (so the numbers agree with what the node
publishes for a replay of the file) and returns the summary: ISO 2631-1
figures of the seat axes, the driver's head estimated from the vehicle
motion, the bad-sample counts and what the data cannot support.
``humps analyze`` (its ``imu_summary``) and ``humps imu-analyze`` print it.
"""

from __future__ import annotations

import math
from pathlib import Path

from humps_sim.core.imu_stream import ImuStreamProcessor, StreamConfig
from humps_sim.io.imu_mcap import ImuData, read_imu_mcap

CHUNK_SAMPLES = 60_000
"""Samples per feed: bounded memory for long recordings (the numbers do not depend on it)."""

SUMMARY_KEYS = ("awx_wd", "awy_wd", "awz_wk", "av", "vdv_z", "crest_factor_z", "mtvv_z",
                "duration_s", "samples", "bad_nan", "bad_stamp", "bad_backwards", "bad_gap")
"""The keys ``humps analyze --json`` promises in ``imu_summary`` (units m/s^2, VDV m/s^1.75, s)."""


def summarise_imu(data: ImuData, config: StreamConfig | None = None, vehicle=None,
                  driver=None) -> dict:
    """The stream summary of ``data`` (windows off unless ``config`` asks for them)."""
    if config is None:
        config = StreamConfig(window_s=0.0, axes_present=data.axes_present or "xyz")
    proc = ImuStreamProcessor(config, vehicle, driver)
    results = []
    n = len(data)
    for start in range(0, n, CHUNK_SAMPLES):
        end = min(start + CHUNK_SAMPLES, n)
        results += proc.feed(data.stamps_ns[start:end], data.acceleration[start:end],
                             None if data.angular_velocity is None
                             else data.angular_velocity[start:end],
                             None if data.orientation is None else data.orientation[start:end])
    results += proc.finish()
    summaries = [r for r in results if r["kind"] == "summary"]
    summary = summaries[-1]
    if len(summaries) > 1:
        summary["earlier_streams"] = summaries[:-1]
    summary["windows"] = [r for r in results if r["kind"] == "window"]
    summary["frame_id"] = data.frame_id
    summary["source"] = dict(data.source)
    summary["gyro"] = data.angular_velocity is not None
    return summary


def is_csv(path) -> bool:
    """Whether ``load_imu`` reads ``path`` as a CSV (by its suffix), not as an MCAP log."""
    return Path(path).suffix.lower() in (".csv", ".txt")


def load_imu(path, topic: str | None = None, csv_options: dict | None = None) -> ImuData:
    """An MCAP log (by content) or a CSV file (by suffix .csv / .txt)."""
    path = Path(path)
    if is_csv(path):
        from humps_sim.io.imu_csv import read_imu_csv

        return read_imu_csv(path, **(csv_options or {}))
    return read_imu_mcap(path, topic)


def summarise_imu_log(path, topic: str | None = None, config: StreamConfig | None = None,
                      csv_options: dict | None = None, vehicle=None, driver=None) -> dict:
    """The ``imu_summary`` of one recording (see the module docstring)."""
    data = load_imu(path, topic, csv_options)
    if config is not None and config.axes_present == "xyz" and data.axes_present != "xyz":
        from dataclasses import replace

        config = replace(config, axes_present=data.axes_present)
    summary = summarise_imu(data, config, vehicle, driver)
    summary["path"] = str(path)
    return summary


def _fmt(value, spec: str = ".3f") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return format(value, spec)


def format_summary(summary: dict) -> str:
    """The ISO table of one recording, as ``humps analyze`` prints it."""
    lines = []
    src = summary.get("source", {})
    where = summary.get("path", src.get("path", ""))
    topic = src.get("topic")
    lines.append(f"IMU {where}" + (f" ({topic}, frame {summary.get('frame_id')})" if topic else ""))
    if not summary.get("success"):
        lines.append(f"  no metrics: {summary.get('message')}")
        return "\n".join(lines)
    lines.append(f"  {summary['samples']} samples, {summary['duration_s']:.2f} s at "
                 f"{summary['sample_rate_hz']:g} Hz in {summary['segments']} segment(s); "
                 f"ISO band covered up to {summary['iso_band_high_hz']:g} Hz")
    lines.append(f"  {'axis':<6}{'weighting':<11}{'aw m/s^2':>10}{'VDV m/s^1.75':>14}"
                 f"{'MTVV m/s^2':>12}{'crest':>8}")
    for axis, w, aw, vdv, mtvv, cf in (
            ("x", "Wd", "awx_wd", "vdv_x", "mtvv_x", "crest_factor_x"),
            ("y", "Wd", "awy_wd", "vdv_y", "mtvv_y", "crest_factor_y"),
            ("z", "Wk", "awz_wk", "vdv_z", "mtvv_z", "crest_factor_z")):
        lines.append(f"  {axis:<6}{w:<11}{_fmt(summary.get(aw)):>10}{_fmt(summary.get(vdv)):>14}"
                     f"{_fmt(summary.get(mtvv)):>12}{_fmt(summary.get(cf), '.2f'):>8}")
    lines.append(f"  vibration total value av (k = 1): {_fmt(summary.get('av'))} m/s^2 -> "
                 f"{summary.get('comfort_reaction') or '-'} (ISO 2631-1 Annex C)")
    lines.append(f"  motion sickness (Wf): awz {_fmt(summary.get('awz_wf'), '.4f')} m/s^2, "
                 f"MSDV {_fmt(summary.get('msdv_z'), '.4f')} m/s^1.5; unweighted RMS z "
                 f"{_fmt(summary.get('rms_z'))} m/s^2 (about its mean)")
    head = summary.get("head") or {}
    if head:
        lines.append(f"  head (10-DOF driver from the vehicle motion): RMS az "
                     f"{_fmt(head.get('rms_az_head'))} m/s^2, RMS ax "
                     f"{_fmt(head.get('rms_ax_head'), '.5f')} m/s^2, peak az "
                     f"{_fmt(head.get('peak_az_head'))} m/s^2")
    bad = summary.get("bad", {})
    lines.append("  bad samples: " + ", ".join(f"{k} {v}" for k, v in bad.items()))
    for note in summary.get("warnings", []) + summary.get("notes", []):
        lines.append(f"  warning: {note}")
    return "\n".join(lines)


def json_ready(value):
    """NaN and infinity -> None, recursively (strict JSON has no NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    return value


def collect_imu_summary(logs):
    """``humps analyze``'s imu_summary: the summary of the logs' sensor_msgs/Imu topic.

    ``logs``: the recording reader's opened logs (several files of one
    recording are joined per topic, in order).  With several Imu topics the
    first is ``imu_summary`` itself and ``all_topics`` holds every one.
    None when the logs hold no Imu topic.
    """
    import numpy as np

    from humps_sim.io.imu_mcap import IMU_TYPE, ImuData, ImuLogError
    from humps_sim.io.mcap_reader import LogError

    topics = []
    for log in logs:
        for topic in log.topics_of_type(IMU_TYPE):
            if topic.name not in topics:
                topics.append(topic.name)
    if not topics:
        return None
    summaries = {}
    for name in topics:
        parts = []
        try:
            for log in logs:
                if name in log.topics:
                    parts.append(read_imu_mcap(log.path, name))
        except ImuLogError as exc:
            raise LogError(str(exc)) from None
        first = parts[0]
        gyro = [p.angular_velocity for p in parts]
        data = ImuData(np.concatenate([p.stamps_ns for p in parts]),
                       np.vstack([p.acceleration for p in parts]),
                       None if all(g is None for g in gyro) else np.vstack(
                           [g if g is not None else np.zeros((len(p), 3))
                            for g, p in zip(gyro, parts)]),
                       None, first.frame_id, first.axes_present,
                       {**first.source, "files": [str(log.path) for log in logs
                                                  if name in log.topics]})
        summary = summarise_imu(data)
        summary.pop("windows", None)
        summary["topic"] = name
        summaries[name] = json_ready(summary)
    result = dict(summaries[topics[0]])
    if len(topics) > 1:
        result["all_topics"] = summaries
    return result


def show_imu_summary(value: dict, stream=None) -> None:
    import sys

    stream = stream or sys.stdout
    for summary in (value.get("all_topics") or {value.get("topic"): value}).values():
        print(format_summary(summary), file=stream)


__all__ = ["summarise_imu", "summarise_imu_log", "load_imu", "format_summary", "SUMMARY_KEYS",
           "collect_imu_summary", "show_imu_summary", "json_ready"]
