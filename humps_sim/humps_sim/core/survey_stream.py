"""The survey on a live IMU stream: each crossing reported once, soon after it ended.

Pure Python and numpy, no ROS (the comfort node's IMU input feeds it, see
``nodes/imu_input.py``).  The stream's last ``BUFFER_S`` of samples are kept;
every ``EVERY_S`` of new data the buffer is surveyed whole
(``core.survey.survey``: mounting, detection, classification, figures, the
speed from the axle delay with the vehicle's wheelbase: between the two
axles' channels where the samples carry the gyro's angular velocity, from the
impacts' timing where they do not), and a crossing
is reported once its last activity lies ``survey.MERGE_S`` before the
buffer's end (nothing later can still join it) and it has not been reported
before (the same front-axle impact to within ``SAME_S``, or a stretch overlapping a
reported one's).  GNSS fixes fed
beside the samples (:meth:`CrossingStream.add_fixes`, a NavSatFix topic's)
give each crossing its position at its front axle's impact, as the offline
survey gives it, and the receiver's speeds fed beside them
(:meth:`CrossingStream.add_speeds`, a TwistStamped topic's) its speed from
GNSS rather than from the axles.  The latency is
therefore the merge gap plus at most ``EVERY_S``, counted from the crossing's
last activity; from the end of its figures' window (``survey.POST_S`` later)
it is 1 s plus ``EVERY_S``.
"""

from __future__ import annotations

import numpy as np

from . import survey

BUFFER_S = 60.0
"""Samples kept [s]: three background stretches, and room for the longest crossing."""
EVERY_S = 0.5
"""The buffer is surveyed after this much new data [s]."""
EDGE_S = 5.0
"""A crossing starting this close to a full buffer's start was reported before [s]."""
FIX_MARGIN_S = 5.0
"""GNSS fixes are kept this much longer than the samples [s]."""
SAME_S = 0.5
"""Two reports whose front-axle impacts are closer than this are the same crossing [s]."""


class CrossingStream:
    """Feed samples (stamps [ns], acceleration (n, 3) [m/s^2], gravity included); get the
    crossings that have ended, each once, as ``core.survey`` dicts with ``start_ns`` and
    ``end_ns`` (the stream's stamps) added."""

    def __init__(self, vehicle=None):
        self.vehicle = vehicle
        self._stamps = np.zeros(0, dtype=np.int64)
        self._acc = np.zeros((0, 3))
        self._gyro = np.zeros((0, 3))      # NaN where a sample came without angular velocity
        self._since = 0
        self._reported: list[tuple[int, int]] = []     # (start, end) [ns] of each report
        self.count = 0
        self._fix_ns = np.zeros(0, dtype=np.int64)
        self._fix_deg = np.zeros((0, 2))
        self._speed_ns = np.zeros(0, dtype=np.int64)
        self._speed_mps = np.zeros(0)

    def add_fixes(self, stamps_ns, latitude_deg, longitude_deg) -> None:
        """GNSS fixes on the samples' time base; a fix without a finite position is left out.
        Fixes older than the kept samples (and a stretch the interpolation needs) are
        dropped."""
        deg = np.column_stack([np.asarray(latitude_deg, dtype=float).reshape(-1),
                               np.asarray(longitude_deg, dtype=float).reshape(-1)])
        self._fix_ns, self._fix_deg = self._merged(
            self._fix_ns, self._fix_deg, stamps_ns, deg, np.all(np.isfinite(deg), axis=1))

    def add_speeds(self, stamps_ns, speed_mps) -> None:
        """The receiver's speeds over ground [m/s] on the samples' time base (a TwistStamped
        topic's); a speed that is not finite or is negative is left out.  They are read at
        the fixes' stamps, so without fixes they give nothing."""
        speed = np.asarray(speed_mps, dtype=float).reshape(-1)
        self._speed_ns, self._speed_mps = self._merged(
            self._speed_ns, self._speed_mps, stamps_ns, speed,
            np.isfinite(speed) & (speed >= 0.0))

    def _merged(self, kept_ns, kept, stamps_ns, values, ok):
        """``kept`` with the ``ok`` rows of ``values`` added, in stamp order, and what is
        older than the kept samples (and the interpolation's margin) dropped."""
        stamps = np.asarray(stamps_ns, dtype=np.int64).reshape(-1)
        all_ns = np.concatenate([kept_ns, stamps[ok]])
        rows = np.concatenate([kept, values[ok]])
        order = np.argsort(all_ns, kind="stable")
        all_ns, rows = all_ns[order], rows[order]
        if all_ns.size:
            newest = all_ns[-1] if self._stamps.size == 0 else self._stamps[-1]
            keep = all_ns >= newest - int((BUFFER_S + FIX_MARGIN_S) * 1e9)
            all_ns, rows = all_ns[keep], rows[keep]
        return all_ns, rows

    def feed(self, stamps_ns, acceleration, angular_velocity=None) -> list[dict]:
        """Samples in order: stamps [ns], acceleration (n, 3) [m/s^2], and the gyro's angular
        velocity (n, 3) [rad/s] in the same axes, or None (or NaN rows) where there is none."""
        stamps = np.asarray(stamps_ns, dtype=np.int64)
        if stamps.size == 0:
            return []
        gyro = (np.full((stamps.size, 3), np.nan) if angular_velocity is None
                else np.asarray(angular_velocity, dtype=float).reshape(-1, 3))
        self._stamps = np.concatenate([self._stamps, stamps])
        self._acc = np.vstack([self._acc, np.asarray(acceleration, dtype=float).reshape(-1, 3)])
        self._gyro = np.vstack([self._gyro, gyro])
        keep = self._stamps >= self._stamps[-1] - int(BUFFER_S * 1e9)
        self._stamps, self._acc, self._gyro = (self._stamps[keep], self._acc[keep],
                                               self._gyro[keep])
        self._since += stamps.size
        span = (self._stamps[-1] - self._stamps[0]) / 1e9
        rate = (self._stamps.size - 1) / span if span > 0 else 0.0
        if span < 2.0 * survey.MERGE_S or self._since < EVERY_S * rate:
            return []
        self._since = 0
        return self._survey(final=False)

    def finish(self) -> list[dict]:
        """The crossings not reported yet when the stream ends (all of them have ended)."""
        if self._stamps.size < 10:
            return []
        return self._survey(final=True)

    def _survey(self, final: bool) -> list[dict]:
        t0 = int(self._stamps[0])
        fixes = {}
        if self._fix_ns.size >= 2:
            fixes = {"gnss_time_s": (self._fix_ns - t0) / 1e9,
                     "latitude_deg": self._fix_deg[:, 0], "longitude_deg": self._fix_deg[:, 1]}
            if self._speed_ns.size >= 2:
                # A NavSatFix carries no speed: the receiver's, where given, at each fix (as
                # io.gnss reads a log's); without it the speed stays the axles'.
                fixes["speed_mps"] = np.interp(self._fix_ns.astype(float),
                                               self._speed_ns.astype(float), self._speed_mps,
                                               left=np.nan, right=np.nan)
        # The gyro only where every kept sample has it: the axles' channels need it whole.
        gyro = self._gyro if np.all(np.isfinite(self._gyro)) else None
        rec = survey.Recording((self._stamps - t0) / 1e9, self._acc, gyro, **fixes)
        try:
            result = survey.survey(rec, self.vehicle)
        except survey.SurveyError:
            return []
        end_s = (int(self._stamps[-1]) - t0) / 1e9
        full = end_s >= BUFFER_S - 1.0
        out = []
        for c in result.crossings:
            if not final and c["end_s"] > end_s - survey.MERGE_S:
                continue        # may still grow
            if full and c["start_s"] < EDGE_S:
                continue        # cut by the buffer's start: reported when it was whole
            start_ns = t0 + int(round(c["start_s"] * 1e9))
            end_ns = t0 + int(round(c["end_s"] * 1e9))
            # The same crossing: its front-axle impact within SAME_S of a reported one's, or
            # its stretch overlapping one (the onset of a crossing can move by more as the
            # road's background around it is measured over more road).
            margin = int(SAME_S * 1e9)
            if any(start_ns < e + margin and end_ns > s - margin for s, e in self._reported):
                continue
            self._reported.append((start_ns, end_ns))
            self.count += 1
            c = dict(c, index=self.count, start_ns=start_ns,
                     end_ns=t0 + int(round(c["end_s"] * 1e9)),
                     window_s=[c["window_s"][0] - c["start_s"], c["window_s"][1] - c["start_s"]])
            out.append(c)
        oldest = int(self._stamps[0])
        self._reported = [r for r in self._reported if r[1] >= oldest - int(SAME_S * 1e9)]
        return out


__all__ = ["CrossingStream", "BUFFER_S", "EVERY_S"]
