#!/usr/bin/env bash
# ros_ws/launch.sh: start the humps pipeline, one process per node.
#
#   ros_ws/launch.sh [--config DIR] [--namespace NS] [--log-dir DIR]
#                    [--record FILE | --no-record] [--record-series]
#                    [--record-exclude TOPIC ...]
#                    [--with NODE ...] [--without NODE ...] [--cluster ADDR]
#                    [--vehicle NAME|FILE]
#                    [--foxglove [--foxglove-port 8765] [--foxglove-address 127.0.0.1]]
#                    [--scene | --no-scene]
#
# Starts every node of NODES below with the parameter files of --config
# (vehicle.yaml, driver.yaml, run.yaml; the comfort node also imu.yaml when
# present), under the namespace NS (default
# /humps), each writing its log to LOG_DIR/<node>.log (default
# results/<timestamp>/logs).  The recorder writes every topic of the
# namespace to FILE (default: LOG_DIR/session.mcap with --log-dir, else
# results/<timestamp>/session.mcap): every run's request and metrics and
# whatever else is published in the namespace, but not the run-sized series
# (road_excitation, vehicle_response, vehicle_series, driver_response: about
# 2 MB a run) unless --record-series; --no-record leaves the recorder out, and
# --record-exclude TOPIC (relative to NS) leaves out one more topic. The
# recorder stops writing (the file stays valid) when the disk has less than
# 500 MB free.  Waits until
# every node (the recorder too) has matched its topics, then prints one line:
#   humps pipeline ready: namespace /humps, vehicle paper, 6 nodes (...), ..., logs in ...
# Stops them all on Ctrl-C or SIGTERM (exit 0), the recorder last so that
# it gets their last messages.  If any node dies, stops the others and
# exits 1 naming the node that died.  No process is left.
# --cluster ADDR: the optimiser sends its runs to a Dask cluster instead of
# the pipeline (tcp://HOST:8786, tls://HOST:8786, or "local" for a
# LocalCluster started by the optimiser; humps_optimiser/doc/cluster.md).
# --foxglove: also start the Foxglove bridge (node "foxglove"), serving the
# namespace's topics and /imu/data to the Foxglove app on
# ws://ADDRESS:PORT (default ws://127.0.0.1:8765; the ready line gives it). A
# port already in use: one line, exit 1. It also starts the scene node
# unless --no-scene.
# --scene: start the scene node (node "scene"): while something subscribes to
# NS/scene or NS/scene_head_accelerations it reads road_excitation and
# publishes each run's crossing as a 3D scene (visualization_msgs/MarkerArray);
# while nobody does, it subscribes to nothing (humps_sim/doc/foxglove.md). The
# recorder leaves both topics out (it would otherwise watch the scene).
# --vehicle NAME|FILE: the nodes hold this vehicle (`humps vehicles`) or the
# parameters of FILE instead of --config's vehicle.yaml: its parameter file
# is generated into LOG_DIR/vehicle_params.yaml and given to every node
# after vehicle.yaml; runs report its name, requests naming another fail.
set -u

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

# Started with SIGINT ignored (as a background job of another script: bash ignores SIGINT
# and SIGQUIT in its asynchronous commands), a shell cannot trap it, and a SIGINT would not
# stop the pipeline; so start again with it at its default (once: the variable says so).
if [ -z "${HUMPS_LAUNCH_SIGINT_RESET:-}" ] && [ -r /proc/$$/status ] \
    && (( 0x$(sed -n 's/^SigIgn:[[:space:]]*//p' /proc/$$/status) & 2 )) \
    && env --default-signal=INT true 2>/dev/null; then
  export HUMPS_LAUNCH_SIGINT_RESET=1
  exec env --default-signal=INT "$here/$(basename "${BASH_SOURCE[0]}")" "$@"
fi
unset HUMPS_LAUNCH_SIGINT_RESET

# name:executable (executables are in ros_ws/install/<pkg>/lib/<pkg>).
NODES=(
  "road:road_node"
  "halfcar:halfcar_node"
  "driver:driver_node"
  "comfort:comfort_node"
  "optimiser:optimiser_node"
  "recorder:recorder_node"
)
# The topics each node publishes (relative to the namespace): the recorder
# reports ready only once it has matched the publishers of the started nodes.
declare -A PUBLISHES=(
  [road]=road_excitation [halfcar]="vehicle_response vehicle_series" [driver]=driver_response
  [comfort]=comfort_metrics [optimiser]=run_requests
)
# Started only with --with NAME (name:executable).
OPTIONAL_NODES=("foxglove:foxglove_bridge" "scene:scene_node")

config_dir="$here/config"
namespace="/humps"
log_dir=""
record=""
no_record=0
record_series=0
record_exclude=()
ready_timeout=60
extra=()
without=()
cluster=""
foxglove_port=8765
foxglove_address=127.0.0.1
no_scene=0

vehicle=""

# The whole comment block at the top, however long it grows.
usage() { awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "${BASH_SOURCE[0]}"; }

while [ $# -gt 0 ]; do
  case "$1" in
    --config) config_dir="$2"; shift 2 ;;
    --namespace) namespace="$2"; shift 2 ;;
    --log-dir) log_dir="$2"; shift 2 ;;
    --record) record="$2"; shift 2 ;;
    --no-record) no_record=1; shift ;;
    --record-exclude) record_exclude+=("$2"); shift 2 ;;
    --record-series) record_series=1; shift ;;
    --ready-timeout) ready_timeout="$2"; shift 2 ;;
    --with) extra+=("$2"); shift 2 ;;
    --without) without+=("$2"); shift 2 ;;
    --cluster) cluster="$2"; shift 2 ;;
    --foxglove) extra+=("foxglove" "scene"); shift ;;
    --scene) extra+=("scene"); shift ;;
    --no-scene) no_scene=1; shift ;;
    --foxglove-port) foxglove_port="$2"; shift 2 ;;
    --foxglove-address) foxglove_address="$2"; shift 2 ;;
    --vehicle) vehicle="$2"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "launch.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done

# The ROS name rules, checked here with the reason (rcl's own check would come
# from every node at once, as a traceback): absolute, tokens of letters,
# digits and '_' not starting with a digit, no empty token, no trailing '/'.
if ! [[ "$namespace" =~ ^(/[A-Za-z_][A-Za-z0-9_]*)+$ ]]; then
  echo "launch.sh: --namespace '$namespace' is not a valid ROS namespace (absolute, e.g. /humps; tokens of letters, digits and '_', not starting with a digit)" >&2
  exit 2
fi
case "$foxglove_port" in
  ''|*[!0-9]*) echo "launch.sh: --foxglove-port must be a port number 1..65535, got '$foxglove_port'" >&2; exit 2 ;;
esac
if [ "$foxglove_port" -lt 1 ] || [ "$foxglove_port" -gt 65535 ]; then
  echo "launch.sh: --foxglove-port must be a port number 1..65535, got $foxglove_port" >&2; exit 2
fi
for f in vehicle.yaml driver.yaml run.yaml; do
  if [ ! -f "$config_dir/$f" ]; then
    echo "launch.sh: --config $config_dir has no $f" >&2; exit 2
  fi
done
config_dir="$(cd "$config_dir" && pwd)"

# colcon's setup scripts read unset variables: source them without -u.
set +u
# shellcheck disable=SC1091
source "$here/env.sh" || exit 2
set -u
if [ -z "$log_dir" ]; then
  results_dir="$(cd "$here/.." && pwd)/results/$(date +%Y%m%d-%H%M%S)"
  log_dir="$results_dir/logs"
  [ -n "$record" ] || record="$results_dir/session.mcap"
fi
mkdir -p "$log_dir"
log_dir="$(cd "$log_dir" && pwd)"
[ -n "$record" ] || record="$log_dir/session.mcap"
[ "$no_record" = 1 ] && without+=("recorder")
[ "$no_scene" = 1 ] && without+=("scene")
# A recorder subscribed to the scene would keep the scene node busy for ever.
record_exclude+=(scene scene_head_accelerations)
if [ "$record_series" = 0 ]; then
  # The series are about 1.2 MB a run: minutes of use would fill gigabytes.
  # Left out, vehicle_series has no subscriber and the half-car does not build it.
  record_exclude+=(road_excitation vehicle_response vehicle_series driver_response)
fi
vehicle_params=()
vehicle_name="$(sed -n 's/^ *vehicle_name: *\([^ #]*\).*/\1/p' "$config_dir/vehicle.yaml" | head -n 1)"
if [ -n "$vehicle" ]; then
  vehicle_file="$log_dir/vehicle_params.yaml"
  if ! humps vehicles --params "$vehicle" >"$vehicle_file" 2>"$log_dir/vehicle_params.err"; then
    echo "launch.sh: --vehicle $vehicle: $(tail -n 1 "$log_dir/vehicle_params.err")" >&2
    exit 2
  fi
  # A note about the file (a calibration that did not identify its parameters) is shown.
  cat "$log_dir/vehicle_params.err" >&2
  rm -f "$log_dir/vehicle_params.err"
  vehicle_params=(--params-file "$vehicle_file")
  vehicle_name="$(sed -n 's/^ *vehicle_name: *\([^ #]*\).*/\1/p' "$vehicle_file" | head -n 1)"
fi
vehicle_name="${vehicle_name:-paper}"
ready_dir="$(mktemp -d "${TMPDIR:-/tmp}/humps-ready.XXXXXX")"
export HUMPS_READY_DIR="$ready_dir"

selected=()
for entry in "${NODES[@]}" "${OPTIONAL_NODES[@]}"; do
  name="${entry%%:*}"
  skip=0
  for w in "${without[@]}"; do [ "$w" = "$name" ] && skip=1; done
  if printf '%s\n' "${OPTIONAL_NODES[@]}" | grep -qx "$entry"; then
    skip=1
    for w in "${extra[@]}"; do [ "$w" = "$name" ] && skip=0; done
  fi
  [ "$skip" = 1 ] || selected+=("$entry")
done

recording=0
expected=()
for entry in "${selected[@]}"; do
  name="${entry%%:*}"
  [ "$name" = recorder ] && recording=1
  for topic in ${PUBLISHES[$name]:-}; do
    # An excluded topic is not waited for: the recorder never subscribes to it.
    printf '%s\n' "${record_exclude[@]}" | grep -qx "$topic" || expected+=("$topic")
  done
done
if [ "$recording" = 1 ]; then
  mkdir -p "$(dirname "$record")"
  record="$(cd "$(dirname "$record")" && pwd)/$(basename "$record")"
  # Every node's ReadyReporter then also waits for the recorder's
  # subscription on each of its publishers: the log holds the first message.
  export HUMPS_RECORDER=1
  # ... except on the topics it is told to leave out.
  HUMPS_RECORDER_EXCLUDE="$(for t in "${record_exclude[@]}"; do printf '%s/%s,' "${namespace%/}" "$t"; done)"
  export HUMPS_RECORDER_EXCLUDE
else
  unset HUMPS_RECORDER HUMPS_RECORDER_EXCLUDE
fi

declare -A pid_of=()
declare -A name_of=()
stopping=0
# fd 3: the launcher's own messages once nodes run (see the start-up watch below).
exec 3>&2

# stop_group GRACE PID...: SIGTERM, wait up to GRACE s, then SIGKILL what is left.
# SIGTERM, not SIGINT: bash starts background commands with SIGINT ignored,
# and Python then installs no handler for it, so a node still importing
# (before rclpy.init installs rclpy's) never heard a SIGINT and started up
# regardless (measured: killed after the grace period).  Every node handles
# SIGTERM as it does SIGINT; before start-up it simply ends the process.
stop_group() {
  local grace=$1; shift
  [ $# -gt 0 ] || return 0
  kill -TERM "$@" 2>/dev/null
  local deadline=$((SECONDS + grace))
  while [ $SECONDS -lt $deadline ]; do
    local alive=0
    for p in "$@"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ $alive = 0 ] && break
    sleep 0.1
  done
  for p in "$@"; do
    if kill -0 "$p" 2>/dev/null; then
      echo "launch.sh: ${name_of[$p]:-$p} did not stop within $grace s; killing it" >&3
      kill -KILL "$p" 2>/dev/null
    fi
  done
}

stop_all() {
  # SIGTERM first (rclpy shuts down cleanly), then SIGKILL whatever is still
  # there after the grace period.  The recorder goes last, once the others
  # are gone, so that it has their last messages; it takes what DDS has
  # delivered, then finishes the file (a large log needs a few seconds).
  local others=() recorder=()
  for p in "${!name_of[@]}"; do
    if [ "${name_of[$p]}" = recorder ]; then recorder+=("$p"); else others+=("$p"); fi
  done
  stop_group 10 "${others[@]}"
  stop_group 60 "${recorder[@]}"
  wait 2>/dev/null
  rm -rf "$ready_dir"
}

on_signal() {
  # A second signal while stopping (Ctrl-C reaches a caller too, which then sends SIGTERM)
  # lets the first stop finish.
  [ "$stopping" = 1 ] && return
  stopping=1
  echo "humps pipeline stopping (signal)" >&3
  stop_all
  exit 0
}
trap on_signal INT TERM

for entry in "${selected[@]}"; do
  name="${entry%%:*}"
  exe="${entry#*:}"
  if ! command -v "$exe" >/dev/null 2>&1; then
    echo "launch.sh: executable '$exe' of node '$name' not found; run ros_ws/setup.sh" >&2
    stop_all; exit 2
  fi
  if [ "$name" = foxglove ]; then
    args=(-p "port:=$foxglove_port" -p "address:=$foxglove_address")
  elif [ "$name" = recorder ]; then
    args=(-p "output:=$record")
    if [ ${#expected[@]} -gt 0 ]; then
      args+=(-p "expected_topics:=[$(IFS=,; echo "${expected[*]}")]")
    fi
    if [ ${#record_exclude[@]} -gt 0 ]; then
      args+=(-p "exclude_topics:=[$(IFS=,; echo "${record_exclude[*]}")]")
    fi
  else
    args=(--params-file "$config_dir/vehicle.yaml" --params-file "$config_dir/driver.yaml"
          --params-file "$config_dir/run.yaml" "${vehicle_params[@]}")
    if [ "$name" = comfort ] && [ -f "$config_dir/imu.yaml" ]; then
      args+=(--params-file "$config_dir/imu.yaml")
    fi
    if [ "$name" = optimiser ] && [ -n "$cluster" ]; then
      args+=(-p "cluster:=$cluster")
    fi
  fi
  "$exe" --ros-args -r "__ns:=$namespace" -r "__node:=$name" "${args[@]}" \
    >"$log_dir/$name.log" 2>&1 3>&- &
  pid_of[$name]=$!
  name_of[$!]=$name
done

# How a node's exit status reads: a signal by name (bash's own notice of it goes to the log).
status_of() {
  if [ "$1" -gt 128 ]; then echo "killed by SIG$(kill -l $(($1 - 128)))"; else echo "exit $1"; fi
}

# Wait for every node's ready file, watching for deaths meanwhile.  The
# launcher's own lines go to fd 3 (its stderr); bash's notice of a job killed
# by a signal ("line N: PID Segmentation fault ...") goes to launcher.log, so
# that the first line a user reads is always the launcher's or the node's.
deadline=$((SECONDS + ready_timeout))
{
while :; do
  for p in "${!name_of[@]}"; do
    if ! kill -0 "$p" 2>/dev/null; then
      wait "$p"; rc=$?
      dead="${name_of[$p]}"; unset "name_of[$p]"
      if grep -qE '^[a-z_ ]+: error: ' "$log_dir/$dead.log"; then
        # A node's own one line (a bad parameter value, the port taken) says it all.
        echo "launch.sh: $(grep -m1 -E '^[a-z_ ]+: error: ' "$log_dir/$dead.log")" >&3
      else
        echo "launch.sh: node '$dead' died during start-up ($(status_of "$rc")); see $log_dir/$dead.log" >&3
        tail -n 5 "$log_dir/$dead.log" >&3
      fi
      stop_all; exit 1
    fi
  done
  missing=()
  for entry in "${selected[@]}"; do
    name="${entry%%:*}"
    [ -f "$ready_dir/$name" ] || missing+=("$name")
  done
  [ ${#missing[@]} -eq 0 ] && break
  if [ $SECONDS -ge $deadline ]; then
    echo "launch.sh: not ready after ${ready_timeout} s: ${missing[*]} (logs in $log_dir)" >&3
    stop_all; exit 1
  fi
  sleep 0.1
done
} 2>>"$log_dir/launcher.log"

echo "humps pipeline ready: namespace $namespace, vehicle $vehicle_name, ${#selected[@]} nodes ($(for e in "${selected[@]}"; do printf '%s ' "${e%%:*}"; done| sed 's/ $//')), ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}, logs in $log_dir$([ "$recording" = 1 ] && printf ', recording to %s' "$record")${cluster:+, optimiser runs on the Dask cluster $cluster}$(for e in "${selected[@]}"; do [ "${e%%:*}" = foxglove ] && printf ', Foxglove bridge on ws://%s:%s' "$foxglove_address" "$foxglove_port"; done)"

# Supervise: the first node to exit ends the pipeline.
{
while :; do
  wait -n -p exited_pid
  rc=$?
  [ "$stopping" = 1 ] && exit 0
  if [ -n "${exited_pid:-}" ] && [ -n "${name_of[$exited_pid]:-}" ]; then
    dead="${name_of[$exited_pid]}"
    unset "name_of[$exited_pid]"
    echo "launch.sh: node '$dead' exited ($(status_of "$rc")); stopping the pipeline. See $log_dir/$dead.log" >&3
    stop_all
    exit 1
  fi
done
} 2>>"$log_dir/launcher.log"
