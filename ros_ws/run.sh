#!/usr/bin/env bash
# ros_ws/run.sh: the main job. Bootstraps the workspace if needed, starts the
# pipeline and the optimiser (ros_ws/launch.sh), runs the paper's study
# through them, writes the results and stops everything.
#
#   ros_ws/run.sh [--out DIR] [--shape SHAPE ...] [--speeds-kmh LIST]
#                 [--config DIR] [--population N] [--generations N]
#                 [--sweep-points N] [--seed N] [--quick] [--no-record]
#                 [--record-series] [--cluster ADDR] [--vehicle NAME|FILE]
#                 [--fleet SPEC|none] [--help]
#
#   --out DIR          results folder (default results/<timestamp>)
#   --shape SHAPE      optimise this shape (repeat; default sinusoidal,
#                      half_sine, trapezoidal)
#   --speeds-kmh LIST  speeds of the objective, '10,20' or '10:60:5' (default)
#   --config DIR       vehicle.yaml, driver.yaml, run.yaml (default ros_ws/config)
#   --population N, --generations N, --sweep-points N, --seed N: the GA and the
#                      reference sweep (defaults 12, 8, 16, 1)
#   --cluster ADDR     run the optimiser's runs on a Dask cluster: a scheduler
#                      address tcp://HOST:8786 (or tls://), or "local" for a
#                      LocalCluster on this machine (humps_optimiser/doc/cluster.md)
#   --quick            a reduced study (one shape, four speeds, small GA)
#   --no-record        do not record the topics (default: every run's request
#                      and metrics and the study's results to study.mcap)
#   --record-series    record the run-sized time series too (excitation,
#                      vehicle and driver responses: about 2.2 MB per run,
#                      12 GB for the default study; --quick always does)
#   --limit-kmh V, --band-kmh V, --limit-metric M: the speed-limit study
#                      (defaults 30, 10, iso_awz; --limit-kmh 0 skips it)
#   --vehicle NAME|FILE  the pipeline holds this vehicle (humps vehicles) instead
#                      of config's vehicle.yaml (default: the paper's car)
#   --fleet SPEC       the fleet speed-limit study's fleet, NAME:ROLE,... (default
#                      bmw_e90:car,jeep_cherokee:car,city_bus:bus,uaz_ambulance:emergency;
#                      none skips it); --fleet-population N, --fleet-generations N,
#                      --fleet-speeds-kmh LIST (defaults 10, 5, 10:60:10)
#
# The report (humps report) is written to the results folder's report/.
# Prints progress while it works and a table at the end; writes study.json,
# per_speed.csv, optimisation.csv and evaluations.csv to the results folder,
# the log of every run (rosbag2-compatible MCAP: humps info / analyze /
# replay) to study.mcap, and the nodes' logs to its logs/ subfolder.
set -u
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/.." && pwd)"

out=""
config="$here/config"
study_args=()
cluster_args=()
vehicle_args=()
record=1
record_series=0
while [ $# -gt 0 ]; do
  case "$1" in
    --out|--config|--cluster|--shape|--speeds-kmh|--population|--generations|--sweep-points|\
    --seed|--scan-kmh|--limit-kmh|--band-kmh|--limit-metric|--limit-population|\
    --limit-generations|--vehicle|--fleet|--fleet-population|--fleet-generations|\
    --fleet-speeds-kmh)
      if [ $# -lt 2 ]; then echo "run.sh: $1 needs a value (see --help)" >&2; exit 2; fi ;;
  esac
  case "$1" in
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' \
                 "${BASH_SOURCE[0]}"; exit 0 ;;
    --out) out="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --no-record) record=0; shift ;;
    --record-series) record_series=1; shift ;;
    --cluster) cluster_args=(--cluster "$2"); shift 2 ;;
    --vehicle) vehicle_args=(--vehicle "$2"); shift 2 ;;
    --quick) record_series=1
      study_args+=(--shape half_sine --speeds-kmh 10,20,40,60 --population 6
                          --generations 3 --sweep-points 6 --scan-kmh 14:30:2
                          --limit-population 4 --limit-generations 2
                          --fleet-population 4 --fleet-generations 2
                          --fleet-speeds-kmh 10,20,40,60); shift ;;
    --shape|--speeds-kmh|--population|--generations|--sweep-points|--seed|--scan-kmh|\
    --limit-kmh|--band-kmh|--limit-metric|--limit-population|--limit-generations|\
    --fleet|--fleet-population|--fleet-generations|--fleet-speeds-kmh)
      study_args+=("$1" "$2"); shift 2 ;;
    *) echo "run.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done

"$here/setup.sh" || { echo "run.sh: setup failed" >&2; exit 1; }
set +u
# shellcheck disable=SC1091
source "$here/env.sh" || exit 1
set -u

# Every option is checked before anything starts or any folder is made.
if [ ! -f "$config/vehicle.yaml" ]; then
  echo "run.sh: --config $config: no vehicle.yaml there (a folder like ros_ws/config)" >&2
  exit 2
fi
humps study --out "${out:-/nonexistent}" "${study_args[@]}" --check-options || exit 2

[ -n "$out" ] || out="$repo/results/$(date +%Y%m%d-%H%M%S)"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
namespace="/humps_run_$$"
started=$SECONDS

if [ "$record" = 1 ]; then
  # Without the series (launch.sh's default; 8.4 GB for the default study):
  # the requests, metrics and results are what the report and analyze need.
  record_args=(--record "$out/study.mcap")
  [ "$record_series" = 1 ] && record_args+=(--record-series)
else
  record_args=(--no-record)
fi
"$here/launch.sh" --config "$config" --namespace "$namespace" --log-dir "$out/logs" \
  "${record_args[@]}" "${cluster_args[@]}" "${vehicle_args[@]}" > "$out/logs.launch.txt" 2>&1 &
launch_pid=$!

cleanup() {
  if kill -0 "$launch_pid" 2>/dev/null; then
    kill -TERM "$launch_pid" 2>/dev/null
    wait "$launch_pid" 2>/dev/null
  fi
}
trap 'cleanup; exit 130' INT TERM

echo "run.sh: starting the pipeline (namespace $namespace, logs in $out/logs)"
for _ in $(seq 1 600); do
  grep -q "humps pipeline ready" "$out/logs.launch.txt" 2>/dev/null && break
  if ! kill -0 "$launch_pid" 2>/dev/null; then
    cat "$out/logs.launch.txt" >&2
    echo "run.sh: the pipeline did not start" >&2
    exit 1
  fi
  sleep 0.1
done
grep -q "humps pipeline ready" "$out/logs.launch.txt" || { cleanup; echo "run.sh: pipeline not ready" >&2; exit 1; }
head -n 1 "$out/logs.launch.txt"

humps study --out "$out" --namespace "$namespace" "${study_args[@]}"
rc=$?
cleanup
mv "$out/logs.launch.txt" "$out/logs/launch.txt" 2>/dev/null
if [ $rc -ne 0 ]; then
  echo "run.sh: the study failed (exit $rc); node logs in $out/logs" >&2
  exit $rc
fi
echo "run.sh: done in $((SECONDS - started)) s; results in $out"
if [ "$record" = 1 ]; then
  if [ -f "$out/study.mcap" ]; then
    echo "run.sh: log of every run: $out/study.mcap ($(du -h "$out/study.mcap" | cut -f1); humps info / analyze / replay)"
  else
    echo "run.sh: the recording $out/study.mcap is missing; see $out/logs/recorder.log" >&2
  fi
fi
# The study report (the paper's figures and tables, humps report) into the results folder.
if page="$(humps report "$out" --out "$out/report")"; then
  echo "run.sh: report: $page"
else
  echo "run.sh: the report could not be built; the results are complete (retry: humps report $out)" >&2
  exit 1
fi
