"""``humps report`` on a survey (``humps survey --json`` saved to a file): a Markdown page.

The route drawn from its GNSS track with the crossings on it, coloured by their comfort
class (ISO 2631-1 Annex C, from the MTVV); the table of crossings; and, where the survey
was given the vehicle, each identified crossing's measured vertical acceleration beside the
model's for the fitted hump.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from humps_sim.core.errors import HumpsError
from humps_sim.core.iso2631_limits import COMFORT_REACTIONS
from humps_sim.core.params import unrounded_kmh

_COLOURS = ("#1a9850", "#91cf60", "#fee08b", "#fc8d59", "#d73027", "#7f0000")


class SurveyReportError(HumpsError, ValueError):
    """A file that is not a survey: one line saying why."""


def is_survey_file(path) -> bool:
    path = Path(path)
    if path.suffix.lower() != ".json" or not path.is_file():
        return False
    try:
        with open(path) as handle:
            head = handle.read(200)
    except OSError:
        return False
    return '"kind": "humps survey"' in head


def load_survey(path) -> dict:
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise SurveyReportError(f"{path}: not readable as a survey ({exc})") from None
    if not isinstance(data, dict) or data.get("kind") != "humps survey" or "drives" not in data:
        raise SurveyReportError(f"{path}: not a survey (save `humps survey --json` to a file)")
    return data


def _class_index(c: dict) -> int | None:
    mtvv = c.get("mtvv_z_mps2")
    if mtvv is None:
        return None
    # Annex C's reactions in order (low, high, label); an overlap counts as the worse one.
    index = 0
    for i, (low, _high, _label) in enumerate(COMFORT_REACTIONS):
        if mtvv >= low:
            index = i
    return min(index, len(_COLOURS) - 1)


def _fmt(value, digits=3):
    return "-" if value is None or (isinstance(value, float) and not math.isfinite(value)) \
        else f"{value:.{digits}f}"


def build_survey_report(path, out_dir=None) -> tuple[Path, list]:
    """Write the page and its figures; (page path, figure paths)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = load_survey(path)
    out = Path(out_dir) if out_dir else Path(path).with_name(Path(path).stem + "_report")
    out.mkdir(parents=True, exist_ok=True)
    figures = []
    lines = [f"# Survey of {', '.join(d['path'] for d in data['drives'])}", ""]
    if data.get("vehicle"):
        lines += [f"Vehicle: {data['vehicle']} (the humps identified with it).", ""]
    for n, drive in enumerate(data["drives"], 1):
        crossings = drive["crossings"]
        lines += [f"## {drive['path']}", "",
                  f"{drive['duration_s']:.1f} s at {drive['sample_rate_hz']:g} Hz; GNSS: "
                  f"{drive.get('gnss') or 'none'}; Wk band carried "
                  f"{drive['band']['wk_covered_hz'][0]:g}-{drive['band']['wk_covered_hz'][1]:g}"
                  " Hz.", ""]
        for note in drive.get("notes", []):
            lines += [f"- {note}"]
        lines += [""]
        track = drive.get("track")
        located = [c for c in crossings if c.get("latitude_deg") is not None]
        if track or located:
            fig, ax = plt.subplots(figsize=(7, 6))
            if track:
                ax.plot(track["longitude_deg"], track["latitude_deg"], "-", color="0.7",
                        lw=1, label="GNSS track")
            for c in located:
                k = _class_index(c)
                colour = "0.3" if k is None else _COLOURS[k]
                marker = {"raised_crossing": "^", "pothole": "v"}.get(c["kind"], "o")
                ax.scatter([c["longitude_deg"]], [c["latitude_deg"]], c=[colour], marker=marker,
                           s=80, edgecolors="k", zorder=3)
                ax.annotate(str(c["index"]), (c["longitude_deg"], c["latitude_deg"]),
                            textcoords="offset points", xytext=(6, 4), fontsize=8)
            for i, (_low, _high, label) in enumerate(COMFORT_REACTIONS[:len(_COLOURS)]):
                ax.scatter([], [], c=[_COLOURS[i]], marker="s", label=label)
            ax.set_xlabel("longitude [deg]")
            ax.set_ylabel("latitude [deg]")
            ax.set_title("crossings by comfort class (MTVV, ISO 2631-1 Annex C); "
                         "^ raised, v pothole, o other", fontsize=9)
            ax.legend(fontsize=7, loc="best")
            ax.set_aspect(1.0 / max(math.cos(math.radians(located[0]["latitude_deg"]
                                                          if located else 0.0)), 1e-3))
            name = out / f"route_{n}.png"
            fig.tight_layout()
            fig.savefig(name, dpi=90)
            plt.close(fig)
            figures.append(name)
            lines += [f"![route]({name.name})", ""]
        lines += ["| # | kind | start s | km/h | speed from | awz Wk m/s^2 | VDV m/s^1.75 | "
                  "MTVV m/s^2 | peak m/s^2 | comfort | conf | hump |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for c in crossings:
            ident = c.get("identification") or {}
            hump = "-"
            if "length_m" in ident:
                hump = (f"{ident['family'] or 'family not identifiable'}, "
                        f"{ident['length_m']:.2f} +- {ident['length_standard_error_m']:.2f} m x "
                        f"{ident['height_m']:.3f} +- {ident['height_standard_error_m']:.3f} m"
                        + ("" if ident.get("identified") else " (not identifiable)"))
            speed = None if c.get("speed_mps") is None else unrounded_kmh(c["speed_mps"])
            lines.append(f"| {c['index']} | {c['kind']} | {c['start_s']:.2f} | {_fmt(speed, 1)} | "
                         f"{c.get('speed_source') or '-'} | {_fmt(c.get('awz_wk_mps2'))} | "
                         f"{_fmt(c.get('vdv_z_mps175'))} | {_fmt(c.get('mtvv_z_mps2'))} | "
                         f"{_fmt(c.get('peak_mps2'))} | {c.get('comfort_class') or '-'} | "
                         f"{c['confidence']:.2f} | {hump} |")
        lines += [""]
        for c in crossings:
            series = (c.get("identification") or {}).get("series")
            if not series:
                continue
            fig, ax = plt.subplots(figsize=(7, 3))
            ax.plot(series["time_s"], series["measured_mps2"], lw=0.8, label="measured")
            ax.plot(series["time_s"], series["model_mps2"], lw=1.2, label="model, fitted hump")
            ax.axvline(0.0, color="k", lw=0.5)
            ax.set_xlabel("time from the front axle's impact [s]")
            ax.set_ylabel("vertical acceleration [m/s^2]")
            ax.set_title(f"crossing {c['index']} at {c['start_s']:.2f} s", fontsize=9)
            ax.legend(fontsize=7)
            name = out / f"crossing_{n}_{c['index']}.png"
            fig.tight_layout()
            fig.savefig(name, dpi=90)
            plt.close(fig)
            figures.append(name)
            lines += [f"![crossing {c['index']}]({name.name})", ""]
    page = out / "report.md"
    page.write_text("\n".join(lines) + "\n")
    return page, figures


__all__ = ["build_survey_report", "is_survey_file", "load_survey", "SurveyReportError"]
