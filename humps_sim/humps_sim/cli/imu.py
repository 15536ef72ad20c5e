"""``humps`` subcommands for real vehicle IMU data.

    humps imu-import DATA.csv --out LOG.mcap [--columns ...] [--units ...] [--frame-id ...]
    humps imu-play DATA.csv|LOG.mcap [--rate R] [--topic /imu/data] [--fix-topic T]
    humps imu-analyze DATA.csv|LOG.mcap [--json] [--axis-map ...] [--window S --hop S]

``imu-import`` turns a CSV of time and accelerations (gravity included, as
an IMU reports them) and optional angular rates into an MCAP log of
``sensor_msgs/Imu`` (rosbag2 layout); ``imu-play`` publishes a CSV or log in
real time (or scaled) for the comfort node and ends with the end-of-stream
marker; ``imu-analyze`` prints the ISO 2631-1 table offline with the stream
options of the comfort node (``humps analyze LOG.mcap`` shows the same
summary with the default options, under ``imu_summary``).  Bad input is one
line naming the file, line or option, never a traceback.
"""

from __future__ import annotations

import json
import math
import sys
import time

from humps_sim.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    CommandError,
    non_negative_number,
    one_line_errors,
    output_path,
    positive_number,
)

EXIT_NO_SUBSCRIBER = 3


_guard = one_line_errors("the input")


def _csv_options(args) -> dict:
    return {"columns": args.columns, "units": args.units, "sample_rate_hz": args.sample_rate,
            "header": not args.no_header, "start_time_s": args.start_time,
            "frame_id": args.frame_id, "format": args.format}


def cmd_import(args) -> int:
    from pathlib import Path

    from humps_sim.io.imu_csv import iter_imu_csv
    from humps_sim.io.imu_mcap import write_imu_mcap_stream

    source = Path(args.csv)
    out = Path(args.out)
    if out.resolve() == source.resolve():
        raise CommandError(f"--out {out} is the input file itself", EXIT_USAGE)
    warning = []

    def check_gravity(result):
        # Before the log is committed: a refusal leaves no output.
        warning.append(gravity_verdict(source, result.mean_acceleration_mps2, args,
                                       "nothing written", "imports"))

    read_from = {}

    def chunks():
        for chunk in iter_imu_csv(source, **_csv_options(args)):
            read_from.setdefault("source", chunk.source)
            yield chunk

    result = write_imu_mcap_stream(out, chunks(), args.topic, before_commit=check_gravity)
    _warn("imu-import", warning[0] if warning else None, "imported")
    _retimed_note("imu-import", source, read_from.get("source", {}))
    count = result.count
    duration = (result.last_ns - result.first_ns) / 1e9 if count > 1 else 0.0
    rate = (count - 1) / duration if duration > 0 else float("nan")
    extras = ["angular rates"] if result.angular_rates else []
    print(f"wrote {count} sensor_msgs/Imu messages on {args.topic} (frame "
          f"{result.frame_id!r}; {duration:.3f} s, {rate:.4g} Hz mean; axes "
          f"{result.axes_present}" + (", " + ", ".join(extras) if extras else "")
          + f"; mean acceleration {result.mean_acceleration_mps2:.3f} m/s^2) to {out}")
    return EXIT_OK


def gravity_verdict(source, magnitude_mps2: float, args, refused: str, verb: str) -> str | None:
    """The at-rest gravity check of every command that reads a CSV in the units given.

    At rest (and on average over a drive) an IMU with gravity in its readings
    measures about 9.81 m/s^2; far from it, the units given are wrong (the
    README's phone example once gave 10x too much with --units g) or gravity
    was removed. Without --force that is a refusal (CommandError, exit 1):
    ``refused`` says what did not happen, ``verb`` what --force does; with
    --force it is the warning line to print (see :func:`_warn`), else None.
    """
    from humps_sim.io.imu_csv import gravity_problem

    problem = gravity_problem(source, magnitude_mps2, args.units)
    if problem and not args.force:
        raise CommandError(f"{problem}; {refused} (--force {verb} anyway)", EXIT_FAILED)
    return problem


def _retimed_note(command: str, path, source: dict) -> None:
    """The reader's one line where it re-timed batched stamps (io.imu_csv)."""
    if source.get("retimed"):
        print(f"humps {command}: note: {path}: {source['retimed']}", file=sys.stderr)


def _warn(command: str, problem: str | None, done: str) -> None:
    if problem:
        print(f"humps {command}: warning: {problem} ({done} anyway: --force)", file=sys.stderr)


def _load(args, command: str, verb: str, done: str):
    """The input of imu-play / imu-analyze; a CSV passes the gravity check first.

    A log holds sensor_msgs/Imu, in m/s^2 by definition, so only a CSV read in
    the units given is checked; imu-analyze --gravity none says the readings
    have no gravity, so there is nothing to check against.
    """
    from humps_sim.apps.imu_offline import is_csv, load_imu
    from humps_sim.io.imu_csv import mean_acceleration_mps2

    data = load_imu(args.input, getattr(args, "topic_in", None), _csv_options(args))
    _retimed_note(command, args.input, data.source)
    if is_csv(args.input) and len(data) and getattr(args, "gravity", "static") != "none":
        _warn(command, gravity_verdict(args.input, mean_acceleration_mps2([data]), args,
                                       f"nothing {done}", verb), done)
    return data


def _check_distinct_topics(args) -> None:
    """Each type on a topic of its own: DDS gives a topic one type, so a NavSatFix publisher
    on the Imu's topic is refused deep in rcl."""
    seen = {}
    for option in ("--topic", "--fix-topic", "--speed-topic"):
        topic = getattr(args, option[2:].replace("-", "_"))
        if not topic:
            continue
        name = "/" + topic.strip("/")       # imu-play's node has no namespace
        if name in seen:
            raise CommandError(f"{option} {topic}: the same topic as {seen[name]}; each needs "
                               "a topic of its own (a topic carries one message type)",
                               EXIT_USAGE)
        seen[name] = option


def cmd_play(args) -> int:
    _check_distinct_topics(args)
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import Imu

    from humps_sim.core.imu_stream import END_OF_STREAM_FRAME_ID
    from humps_sim.io.imu_mcap import ImuData, encode_imu
    from humps_sim.ros import qos
    from humps_sim.ros.session import RosSession

    data = _load(args, "imu-play", "plays", "published")
    if len(data) == 0:
        raise CommandError(f"{args.input}: no samples", EXIT_FAILED)
    from humps_sim.io.gnss import NAVSATFIX_TYPE, TWIST_STAMPED_TYPE

    fixes = _gnss_to_play(args, "--fix-topic", args.fix_topic, NAVSATFIX_TYPE)
    speeds = _gnss_to_play(args, "--speed-topic", args.speed_topic, TWIST_STAMPED_TYPE)
    messages = encode_imu(data)
    stamps = data.stamps_ns
    session = RosSession("humps_imu_play")
    node = session.node
    published = 0
    try:
        # Best effort like an IMU driver (so any subscriber a driver reaches matches), but
        # 1000 deep rather than a driver's 5: on a loaded machine the reader's thread may
        # run late, and a 5-deep history would be overwritten before it takes the samples.
        pub = node.create_publisher(Imu, args.topic, qos.IMU_INPUT)
        fix_pub = None
        if fixes:
            from sensor_msgs.msg import NavSatFix

            fix_pub = node.create_publisher(NavSatFix, args.fix_topic, qos.IMU_INPUT)
        speed_pub = None
        if speeds:
            from geometry_msgs.msg import TwistStamped

            speed_pub = node.create_publisher(TwistStamped, args.speed_topic, qos.IMU_INPUT)
        deadline = time.monotonic() + args.wait
        while args.wait > 0 and pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise CommandError(f"no subscriber on {args.topic} within {args.wait:g} s (is "
                                   "the comfort node running with the same ROS_DOMAIN_ID? "
                                   "--wait 0 plays anyway)", EXIT_NO_SUBSCRIBER)
            time.sleep(0.02)
        if args.wait > 0:
            # The writer has matched; give the reader's side of the match time too, or
            # the first samples go to a reader that does not listen yet (best effort).
            time.sleep(1.0)
        start = time.monotonic()
        t0 = int(stamps[0])
        scale = 1.0 / (1e9 * args.rate)
        i, n = 0, len(messages)
        j = k = 0
        while i < n:
            now = time.monotonic() - start
            # Publish everything due; sleep until the next one.
            while j < len(fixes) and (fixes[j][0] - t0) * scale <= now:
                fix_pub.publish(fixes[j][1])
                j += 1
            while k < len(speeds) and (speeds[k][0] - t0) * scale <= now:
                speed_pub.publish(speeds[k][1])
                k += 1
            while i < n and (int(stamps[i]) - t0) * scale <= now:
                pub.publish(messages[i])
                i += 1
                published += 1
            if i < n:
                wait = (int(stamps[i]) - t0) * scale - (time.monotonic() - start)
                if wait > 0:
                    time.sleep(min(wait, 0.05))
        elapsed = time.monotonic() - start
        if not args.no_end_marker:
            marker = ImuData(stamps[-1:] + 1, data.acceleration[-1:] * 0.0, None, None,
                             END_OF_STREAM_FRAME_ID)
            end = encode_imu(marker)[0]
            # Best effort may drop one; three, 20 ms apart, and the node's timeout after them.
            for _ in range(3):
                time.sleep(0.02)
                pub.publish(end)
            time.sleep(0.1)
        print(f"published {published} sensor_msgs/Imu messages on {args.topic} in "
              f"{elapsed:.2f} s (rate {args.rate:g})"
              + (f", {j} sensor_msgs/NavSatFix on {args.fix_topic}" if fixes else "")
              + (f", {k} geometry_msgs/TwistStamped on {args.speed_topic}" if speeds else "")
              + ("" if args.no_end_marker else ", then the end-of-stream marker"))
    except (KeyboardInterrupt, ExternalShutdownException) as exc:
        code = getattr(exc, "exit_code", 130)
        what = "terminated (SIGTERM)" if code == 143 else "interrupted"
        print(f"humps imu-play: {what} after {published} messages", file=sys.stderr)
        return code
    finally:
        session.close()
    return EXIT_OK


def _gnss_to_play(args, option: str, topic, type_name: str) -> list:
    """The log's messages of ``type_name`` for ``option`` (--fix-topic: NavSatFix,
    --speed-topic: TwistStamped): (stamp [ns], CDR), or [] without the option."""
    if not topic:
        return []
    from humps_sim.io.gnss import GnssError, gnss_messages

    what = type_name.replace("/msg/", "/")
    if not str(args.input).lower().endswith(".mcap"):
        raise CommandError(f"{option}: played from an MCAP log's {what}; {args.input} is not "
                           "a log", EXIT_USAGE)
    try:
        messages = gnss_messages(args.input, type_name)
    except GnssError as exc:
        raise CommandError(str(exc), EXIT_FAILED) from None
    if not messages:
        raise CommandError(f"{args.input}: no {what} to play on {option}", EXIT_FAILED)
    return messages


def _stream_config(args):
    from humps_sim.core.imu_stream import StreamConfig

    return StreamConfig(sample_rate_hz=args.rate_hz, window_s=args.window, hop_s=args.hop,
                        max_gap_s=args.max_gap, gravity=args.gravity, axis_map=args.axis_map,
                        rotation_rpy_deg=tuple(args.rotation), head_estimate=not args.no_head,
                        imu_behind_cg_m=args.position, highpass_hz=args.highpass)


def _json_ready(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    return value


def cmd_analyze(args) -> int:
    from dataclasses import replace

    from humps_sim.apps.imu_offline import format_summary, summarise_imu

    config = _stream_config(args)
    started = time.perf_counter()
    data = _load(args, "imu-analyze", "analyzes", "analyzed")
    if config.axes_present == "xyz" and data.axes_present != "xyz":
        config = replace(config, axes_present=data.axes_present)
    summary = summarise_imu(data, config)
    summary["path"] = str(args.input)
    elapsed = time.perf_counter() - started
    if args.json:
        print(json.dumps(_json_ready({"imu_summary": summary, "analyze_time_s": elapsed}),
                         indent=2))
    else:
        print(format_summary(summary))
        if summary["windows"]:
            windows = summary["windows"]
            awz = [w['awz_wk'] or 0 for w in windows]
            worst = windows[awz.index(max(awz))]
            print(f"  {len(windows)} windows of {args.window:g} s every "
                  f"{args.hop:g} s: awz (Wk) from {min(awz):.3f} to {max(awz):.3f} m/s^2; "
                  f"the worst at {worst['window_start_s']:.2f}-{worst['window_end_s']:.2f} s "
                  "from the first sample")
        print(f"analyzed in {elapsed:.2f} s")
    return EXIT_OK if summary.get("success") else EXIT_FAILED




def _add_force_argument(p, verb: str) -> None:
    p.add_argument("--force", action="store_true",
                   help=f"{verb} a CSV even when its mean acceleration is not about 9.81 m/s^2 "
                        "in the units given (wrong --units, or gravity removed)")


def _add_csv_arguments(p, input_help: str) -> None:
    g = p.add_argument_group("CSV input")
    g.add_argument("--columns", metavar="LIST", default=None,
                   help="NAME=COLUMN,... mapping the expected names (time_s, ax_mps2, ay_mps2, "
                        "az_mps2, gx_radps, gy_radps, gz_radps) to the CSV's header names or "
                        "0-based positions, e.g. 'az_mps2=acc_z' or 'time_s=0,az_mps2=3'")
    g.add_argument("--units", metavar="LIST", default=None,
                   help="units of the CSV when not SI: g (accelerations in standard g), ms "
                        "(times in milliseconds; also us, ns), degps (rates in deg/s), e.g. "
                        "'g,ms'")
    g.add_argument("--sample-rate", type=positive_number, default=None, metavar="HZ",
                   help="uniform sample rate [Hz] for a CSV without a time column")
    g.add_argument("--no-header", action="store_true",
                   help="the CSV has no header row (give the positions with --columns)")
    g.add_argument("--start-time", type=positive_number, default=None, metavar="S",
                   help="stamp of the first sample [s since the epoch] (default: the CSV's "
                        "times if absolute, else 1e9 s + the relative time)")
    g.add_argument("--frame-id", default="imu_link", metavar="FRAME",
                   help="header.frame_id of the messages (default imu_link)")
    g.add_argument("--format", choices=("sensor-logger", "phyphox", "physics-toolbox"),
                   default=None,
                   help="a phone app's export: sensor-logger (Sensor Logger's "
                        "TotalAcceleration.csv: time in epoch ns, seconds_elapsed, z, y, x in "
                        "m/s^2), phyphox ('Time (s)', 'Acceleration x (m/s^2)', ...; comma, "
                        "tab or semicolon separated, decimal point or comma) or "
                        "physics-toolbox (Physics Toolbox Sensor Suite's g-force log: time as "
                        "HH:MM:SS:mmm or s, gFx, gFy, gFz in g, the GNSS in the same rows); "
                        "--columns and --units still override it")


def add_imu_import_command(sub) -> None:
    p = sub.add_parser("imu-import", help="CSV of IMU samples -> MCAP log of sensor_msgs/Imu",
                       description="Convert a CSV of time, accelerations (gravity included, as "
                                   "an IMU reports them) and optional angular rates into a "
                                   "rosbag2-compatible MCAP of sensor_msgs/Imu. Default header: "
                                   "time_s,ax_mps2,ay_mps2,az_mps2[,gx_radps,gy_radps,gz_radps].")
    p.add_argument("csv", metavar="DATA.csv")
    p.add_argument("--out", required=True, type=output_path, metavar="LOG.mcap",
                   help="the log to write (its folder must exist)")
    p.add_argument("--topic", default="/imu/data", help="topic name (default /imu/data)")
    _add_force_argument(p, "import")
    _add_csv_arguments(p, "DATA.csv")
    p.set_defaults(func=_guard(cmd_import))


def add_imu_play_command(sub) -> None:
    p = sub.add_parser("imu-play", help="publish a CSV or log of IMU samples for the comfort node",
                       description="Publish sensor_msgs/Imu from a CSV or MCAP log with the "
                                   "recorded timing (scaled by --rate), best effort as IMU "
                                   "drivers do, then the end-of-stream marker (an Imu whose "
                                   "frame_id is humps/end_of_stream).")
    p.add_argument("input", metavar="DATA.csv|LOG.mcap")
    p.add_argument("--topic", default="/imu/data", help="topic to publish on (default /imu/data)")
    p.add_argument("--topic-in", default=None, metavar="T",
                   help="the log's Imu topic to play (default: its only one)")
    p.add_argument("--rate", type=positive_number, default=1.0, metavar="R",
                   help="speed factor: 2 plays twice as fast (default 1, real time)")
    p.add_argument("--wait", type=non_negative_number, default=10.0, metavar="S",
                   help="wait up to S s for a subscriber, else fail (0: play anyway; default 10)")
    p.add_argument("--no-end-marker", action="store_true",
                   help="do not send the end-of-stream marker (the node ends on its timeout)")
    p.add_argument("--fix-topic", default=None, metavar="T",
                   help="also publish the log's sensor_msgs/NavSatFix on T, in time with the "
                        "samples (MCAP logs; the comfort node's imu.navsatfix_topic)")
    p.add_argument("--speed-topic", default=None, metavar="T",
                   help="also publish the log's geometry_msgs/TwistStamped (the receiver's "
                        "speed) on T, in time with the samples (MCAP logs; the comfort "
                        "node's imu.gnss_speed_topic)")
    _add_force_argument(p, "play")
    _add_csv_arguments(p, "DATA.csv")
    p.set_defaults(func=_guard(cmd_play))


def add_imu_analyze_command(sub) -> None:
    p = sub.add_parser("imu-analyze", help="ISO 2631-1 table of a CSV or log of IMU samples",
                       description="Analyze an IMU recording offline with the comfort node's "
                                   "stream processing: ISO 2631-1 weighted values per axis, "
                                   "VDV, MTVV, crest factor, vibration total value, the "
                                   "driver's head estimated from the vehicle, bad samples.")
    p.add_argument("input", metavar="DATA.csv|LOG.mcap")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object holding imu_summary")
    p.add_argument("--topic-in", default=None, metavar="T",
                   help="the log's Imu topic (default: its only one)")
    g = p.add_argument_group("stream (as the comfort node's imu.* parameters)")
    g.add_argument("--rate-hz", type=non_negative_number, default=0.0, metavar="HZ",
                   help="grid rate [Hz]; 0: from the data (default)")
    g.add_argument("--window", type=non_negative_number, default=0.0, metavar="S",
                   help="also sliding windows of S s (default 0: the summary only)")
    g.add_argument("--hop", type=positive_number, default=1.0, metavar="S",
                   help="between window ends [s] (default 1)")
    g.add_argument("--max-gap", type=positive_number, default=0.05, metavar="S",
                   help="a longer jump between samples splits the stream [s] (default 0.05)")
    g.add_argument("--gravity", choices=("static", "orientation", "none"), default="static",
                   help="gravity in the readings (default static: +g along the seat's z)")
    g.add_argument("--axis-map", default="x,y,z", metavar="MAP",
                   help="seat axes from sensor axes, e.g. '-y,x,z' (default x,y,z)")
    g.add_argument("--rotation", type=float, nargs=3, default=(0.0, 0.0, 0.0),
                   metavar=("ROLL", "PITCH", "YAW"), help="then rotated by these [deg]")
    g.add_argument("--position", type=float, default=0.0, metavar="M",
                   help="IMU position behind the car's CG [m] (default 0)")
    g.add_argument("--highpass", type=positive_number, default=0.05, metavar="HZ",
                   help="drift high-pass of the head estimate [Hz] (default 0.05)")
    g.add_argument("--no-head", action="store_true", help="skip the head estimate")
    _add_force_argument(p, "analyze")
    _add_csv_arguments(p, "DATA.csv")
    p.set_defaults(func=_guard(cmd_analyze))
