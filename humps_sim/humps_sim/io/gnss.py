"""GNSS beside an IMU recording: sensor_msgs/NavSatFix and the speed, in MCAP logs and CSV files.

MCAP: ``sensor_msgs/msg/NavSatFix`` on ``/gnss/fix`` (positions) and
``geometry_msgs/msg/TwistStamped`` on ``/gnss/vel`` (the receiver's speed over
ground along ``twist.linear.x``, as nmea_navsat_driver publishes it), CDR
built and parsed here with ``struct`` (a GNSS track is a few thousand
messages).  CSV: the location files phones export beside their
accelerometer files (Sensor Logger's ``Location.csv``: ``time`` [ns],
``latitude``, ``longitude``, ``altitude``, ``speed``; phyphox's
``Location.csv``: ``"Time (s)"``, ``"Latitude (°)"``, ``"Longitude (°)"``,
``"Height (m)"``, ``"Velocity (m/s)"``), Physics Toolbox Sensor Suite's log,
whose rows carry the last fix beside each sample (``time`` as the clock's
``HH:MM:SS:mmm`` or seconds, ``Latitude``, ``Longitude``, ``Speed (m/s)``,
zeros before the first fix, decimal commas), and this package's own layout
(``time_s,latitude_deg,longitude_deg,altitude_m,speed_mps``), recognised by
their header.
"""

from __future__ import annotations

import csv
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from humps_sim.core.errors import HumpsError

NAVSATFIX_TYPE = "sensor_msgs/msg/NavSatFix"
TWIST_STAMPED_TYPE = "geometry_msgs/msg/TwistStamped"
FIX_TOPIC = "/gnss/fix"
VEL_TOPIC = "/gnss/vel"
CSV_HEADER = ("time_s", "latitude_deg", "longitude_deg", "altitude_m", "speed_mps")


class GnssError(HumpsError, ValueError):
    """A GNSS file or log that cannot be read: the message names it and the problem."""


@dataclass
class GnssTrack:
    """Fixes: ``stamps_ns`` (the IMU's time base), degrees, metres, m/s (NaN: not given)."""

    stamps_ns: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    altitude_m: np.ndarray
    speed_mps: np.ndarray

    def __len__(self) -> int:
        return int(self.stamps_ns.size)


# --- CDR ------------------------------------------------------------------------------------

def _align(buf: bytearray, n: int) -> None:
    # CDR aligns to the primitive's size, counted from the payload (after the 4-byte header).
    while (len(buf) - 4) % n:
        buf.append(0)


def _header(stamp_ns: int, frame_id: str) -> bytearray:
    frame = frame_id.encode("utf-8") + b"\x00"
    buf = bytearray(b"\x00\x01\x00\x00")
    buf += struct.pack("<iII", stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000, len(frame))
    buf += frame
    return buf


def encode_navsatfix(stamp_ns: int, lat: float, lon: float, alt: float, sigma_m: float,
                     frame_id: str = "gnss") -> bytes:
    buf = _header(int(stamp_ns), frame_id)
    buf += struct.pack("<b", 0)           # status.status = STATUS_FIX
    _align(buf, 2)
    buf += struct.pack("<H", 1)           # service = SERVICE_GPS
    _align(buf, 8)
    variance = float(sigma_m) ** 2
    cov = (variance, 0, 0, 0, variance, 0, 0, 0, 4.0 * variance)
    buf += struct.pack("<3d9d", lat, lon, alt, *cov)
    buf += struct.pack("<B", 2)           # COVARIANCE_TYPE_DIAGONAL_KNOWN
    return bytes(buf)


def encode_twist_stamped(stamp_ns: int, speed_mps: float, frame_id: str = "gnss") -> bytes:
    buf = _header(int(stamp_ns), frame_id)
    _align(buf, 8)
    buf += struct.pack("<6d", speed_mps, 0.0, 0.0, 0.0, 0.0, 0.0)
    return bytes(buf)


def _parse_header(data: bytes) -> tuple[int, int]:
    if data[1] != 1:
        raise GnssError("big-endian CDR is not supported")
    sec, nsec, length = struct.unpack_from("<iII", data, 4)
    return sec * 1_000_000_000 + nsec, 16 + length


def _aligned(pos: int, n: int) -> int:
    return 4 + ((pos - 4 + n - 1) // n) * n


def decode_navsatfix(data: bytes) -> tuple:
    stamp, pos = _parse_header(data)
    (status,) = struct.unpack_from("<b", data, pos)
    pos = _aligned(pos + 1, 2) + 2
    pos = _aligned(pos, 8)
    lat, lon, alt = struct.unpack_from("<3d", data, pos)
    return stamp, status, lat, lon, alt


def decode_twist_stamped(data: bytes) -> tuple:
    stamp, pos = _parse_header(data)
    pos = _aligned(pos, 8)
    vx, vy, vz = struct.unpack_from("<3d", data, pos)
    return stamp, float(np.sqrt(vx * vx + vy * vy + vz * vz))


# --- MCAP -----------------------------------------------------------------------------------

def add_gnss_topics(writer, track: GnssTrack, sigma_m: float) -> int:
    """Write ``track`` into an open ``LogWriter``: NavSatFix, and the speed where known."""
    from humps_sim.io.mcap_writer import SENSOR_DATA_QOS, qos_yaml

    fix = writer.add_topic(FIX_TOPIC, NAVSATFIX_TYPE, qos_yaml([SENSOR_DATA_QOS]))
    vel = writer.add_topic(VEL_TOPIC, TWIST_STAMPED_TYPE, qos_yaml([SENSOR_DATA_QOS]))
    count = 0
    for i in range(len(track)):
        stamp = int(track.stamps_ns[i])
        writer.write(fix, encode_navsatfix(stamp, float(track.latitude_deg[i]),
                                           float(track.longitude_deg[i]),
                                           float(track.altitude_m[i]), sigma_m), stamp, stamp, i)
        if np.isfinite(track.speed_mps[i]):
            writer.write(vel, encode_twist_stamped(stamp, float(track.speed_mps[i])), stamp,
                         stamp, i)
        count += 1
    return count


def gnss_messages(path, type_name: str = NAVSATFIX_TYPE) -> list:
    """Every message of ``type_name`` (NavSatFix, or TWIST_STAMPED_TYPE for the speed) of a
    log as (header stamp [ns], CDR bytes), in stamp order: what ``humps imu-play
    --fix-topic`` and ``--speed-topic`` publish beside the samples."""
    from mcap.reader import make_reader

    out = []
    try:
        with open(path, "rb") as stream:
            for schema, _channel, message in make_reader(stream).iter_messages():
                if schema is not None and schema.name == type_name:
                    out.append((_parse_header(message.data)[0], bytes(message.data)))
    except Exception as exc:  # noqa: BLE001 - a broken log is one line, whatever the library raises
        raise GnssError(f"{path}: GNSS messages unreadable ({type(exc).__name__}: {exc})") \
            from None
    out.sort(key=lambda m: m[0])
    return out


def read_gnss_mcap(path) -> GnssTrack | None:
    """The NavSatFix (and TwistStamped speed) of a log; None when it has no NavSatFix."""
    from mcap.reader import make_reader

    fixes, speeds = [], []
    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream)
            for schema, _channel, message in reader.iter_messages():
                if schema is None:
                    continue
                if schema.name == NAVSATFIX_TYPE:
                    stamp, status, lat, lon, alt = decode_navsatfix(message.data)
                    if status >= 0 and np.isfinite(lat) and np.isfinite(lon):
                        fixes.append((stamp, lat, lon, alt))
                elif schema.name == TWIST_STAMPED_TYPE:
                    speeds.append(decode_twist_stamped(message.data))
    except GnssError:
        raise
    except Exception as exc:  # noqa: BLE001 - a broken log is one line, whatever the library raises
        raise GnssError(f"{path}: GNSS messages unreadable ({type(exc).__name__}: {exc})") \
            from None
    if not fixes:
        return None
    fixes.sort()
    f = np.array(fixes, dtype=float)
    stamps = np.array([x[0] for x in fixes], dtype=np.int64)
    speed = np.full(stamps.size, np.nan)
    if speeds:
        speeds.sort()
        s = np.array(speeds, dtype=float)
        speed = np.interp(stamps.astype(float), s[:, 0], s[:, 1], left=np.nan, right=np.nan)
    return GnssTrack(stamps, f[:, 1], f[:, 2], f[:, 3], speed)


# --- CSV ------------------------------------------------------------------------------------

_LAYOUTS = {
    # name: (time column, time unit to ns, latitude, longitude, altitude, speed)
    "humps": ("time_s", 1e9, "latitude_deg", "longitude_deg", "altitude_m", "speed_mps"),
    "sensor-logger": ("time", 1.0, "latitude", "longitude", "altitude", "speed"),
    "phyphox": ("Time (s)", 1e9, "Latitude (°)", "Longitude (°)", "Height (m)",
                "Velocity (m/s)"),
    "physics-toolbox": ("time", 1e9, "Latitude", "Longitude", "Altitude", "Speed (m/s)"),
}


def write_gnss_csv(path, track: GnssTrack, start_ns: int) -> None:
    """This package's layout; times relative to ``start_ns`` (the IMU file's time zero)."""
    with open(path, "w", newline="") as handle:
        w = csv.writer(handle)
        w.writerow(CSV_HEADER)
        for i in range(len(track)):
            w.writerow([f"{(int(track.stamps_ns[i]) - start_ns) / 1e9:.6f}",
                        f"{track.latitude_deg[i]:.8f}", f"{track.longitude_deg[i]:.8f}",
                        f"{track.altitude_m[i]:.3f}", f"{track.speed_mps[i]:.4f}"])


def read_gnss_csv(path, start_ns: int = 0) -> GnssTrack:
    """A location CSV of one of the layouts above; relative times are put on ``start_ns``
    (Sensor Logger's epoch nanoseconds are kept as they are)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise GnssError(f"{path}: unreadable ({exc})") from None
    sample = text[:4096]
    delimiter = max((",", ";", "\t"), key=sample.count)
    rows = list(csv.reader(text.splitlines(), delimiter=delimiter))
    if not rows:
        raise GnssError(f"{path}: empty")
    header = [h.strip().strip('"') for h in rows[0]]
    found = [n for n, v in _LAYOUTS.items() if v[0] in header and v[2] in header
             and v[3] in header]
    if found:
        name = found[0]
        tcol, scale, lat, lon, alt, spd = _LAYOUTS[name]
    else:
        raise GnssError(f"{path}: not a location file: allowed the headers "
                        + "; ".join(",".join(v[:1] + v[2:4]) for v in _LAYOUTS.values()))
    index = {h: i for i, h in enumerate(header)}

    def number(text):
        try:
            return float(text)
        except ValueError:
            # A decimal comma: phyphox's semicolon export, Physics Toolbox's quoted fields.
            if text.count(",") == 1 and "." not in text:
                return float(text.replace(",", "."))
            raise

    def column(name, line_rows, parse=number):
        if name not in index:
            return np.full(len(line_rows), np.nan)
        out = []
        for number_, row in line_rows:
            try:
                out.append(parse(row[index[name]].strip()))
            except (ValueError, IndexError):
                raise GnssError(f"{path}, line {number_}: column {name!r}: not a number "
                                f"({row[index[name]] if index[name] < len(row) else ''!r})") \
                    from None
        return np.array(out)

    body = [(n + 2, r) for n, r in enumerate(rows[1:]) if r and any(x.strip() for x in r)]
    if name == "physics-toolbox":
        from humps_sim.io.imu_csv import ClockTime

        t = column(tcol, body, ClockTime())
    else:
        t = column(tcol, body)
    stamps = (t * scale).astype(np.int64)
    if name != "sensor-logger":
        stamps = stamps + int(start_ns)
    track = GnssTrack(stamps, column(lat, body), column(lon, body), column(alt, body),
                      column(spd, body))
    if name == "physics-toolbox":
        track = _first_of_each_fix(track)
    return track


def _first_of_each_fix(track: GnssTrack) -> GnssTrack:
    """A log that repeats the last fix beside every sample: each fix once, at the row where
    it first appears (the later rows are copies, not new fixes); 0, 0 (no fix yet) left
    out."""
    lat, lon, speed = track.latitude_deg, track.longitude_deg, track.speed_mps
    fixed = ~((lat == 0.0) & (lon == 0.0)) & np.isfinite(lat) & np.isfinite(lon)
    new = np.ones(lat.size, dtype=bool)
    new[1:] = (lat[1:] != lat[:-1]) | (lon[1:] != lon[:-1]) | (speed[1:] != speed[:-1])
    keep = fixed & new
    return GnssTrack(track.stamps_ns[keep], lat[keep], lon[keep], track.altitude_m[keep],
                     speed[keep])


def carries_fixes(imu_path) -> bool:
    """Whether an IMU CSV's own header has the fix columns (Physics Toolbox's log does when
    its GPS was on)."""
    try:
        with open(imu_path, encoding="utf-8-sig") as handle:
            first = handle.readline()
    except (OSError, UnicodeDecodeError):
        return False
    names = {n.strip().strip('"') for n in first.split(",")}
    return {"Latitude", "Longitude"} <= names


def find_location_file(imu_path) -> Path | None:
    """The location file beside an IMU CSV: ``<stem>_location.csv``, else ``Location.csv``
    (the phone apps' name) in the same folder."""
    imu_path = Path(imu_path)
    for candidate in (imu_path.with_name(imu_path.stem + "_location.csv"),
                      imu_path.with_name("Location.csv")):
        if candidate.is_file():
            return candidate
    return None


__all__ = ["GnssTrack", "GnssError", "read_gnss_mcap", "read_gnss_csv", "write_gnss_csv",
           "add_gnss_topics", "find_location_file", "carries_fixes", "gnss_messages",
           "encode_navsatfix", "decode_navsatfix",
           "FIX_TOPIC", "VEL_TOPIC", "NAVSATFIX_TYPE"]
