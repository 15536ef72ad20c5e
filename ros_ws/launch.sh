#!/usr/bin/env bash
# ros_ws/launch.sh: start the humps pipeline, one process per node.
#
#   ros_ws/launch.sh [--config DIR] [--namespace NS] [--log-dir DIR] [--no-record]
#                    [--record-dir DIR] [--with NODE ...] [--without NODE ...]
#                    [--cluster ADDR]
#
# Starts every node of NODES below with the parameter files of --config
# (vehicle.yaml, driver.yaml, run.yaml), under the namespace NS (default
# /humps), each writing its log to LOG_DIR/<node>.log.  Waits until every
# node reports that its pipeline links have matched, then prints one line:
#   humps pipeline ready: namespace /humps, 4 nodes, logs in ...
# Stops them all on Ctrl-C or SIGTERM (exit 0).  If any node dies, stops
# the others and exits 1 naming the node that died.  No process is left.
# --cluster ADDR: the optimiser sends its runs to a Dask cluster instead of
# the pipeline (tcp://HOST:8786, tls://HOST:8786, or "local" for a
# LocalCluster started by the optimiser; humps_optimiser/doc/cluster.md).
set -u

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

# name:executable (executables are in ros_ws/install/<pkg>/lib/<pkg>).
NODES=(
  "road:road_node"
  "halfcar:halfcar_node"
  "driver:driver_node"
  "comfort:comfort_node"
  "optimiser:optimiser_node"
)
OPTIONAL_NODES=()   # started only with --with NAME (name:executable)

config_dir="$here/config"
namespace="/humps"
log_dir=""
ready_timeout=60
extra=()
without=()
cluster=""

usage() { sed -n '2,17p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }

while [ $# -gt 0 ]; do
  case "$1" in
    --config) config_dir="$2"; shift 2 ;;
    --namespace) namespace="$2"; shift 2 ;;
    --log-dir) log_dir="$2"; shift 2 ;;
    --ready-timeout) ready_timeout="$2"; shift 2 ;;
    --with) extra+=("$2"); shift 2 ;;
    --without) without+=("$2"); shift 2 ;;
    --cluster) cluster="$2"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "launch.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done

case "$namespace" in /*) ;; *) namespace="/$namespace" ;; esac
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
[ -n "$log_dir" ] || log_dir="$here/log/launch/$(date +%Y%m%d-%H%M%S)-$$"
mkdir -p "$log_dir"
log_dir="$(cd "$log_dir" && pwd)"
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

declare -A pid_of=()
declare -A name_of=()
stopping=0

stop_all() {
  # SIGINT first (rclpy shuts down cleanly and the recorder finishes its
  # file), then SIGKILL whatever is still there after the grace period.
  local pids=("${!name_of[@]}")
  [ ${#pids[@]} -gt 0 ] || return 0
  kill -INT "${pids[@]}" 2>/dev/null
  local deadline=$((SECONDS + 10))
  while [ $SECONDS -lt $deadline ]; do
    local alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ $alive = 0 ] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do
    if kill -0 "$p" 2>/dev/null; then
      echo "launch.sh: ${name_of[$p]} did not stop within 10 s; killing it" >&2
      kill -KILL "$p" 2>/dev/null
    fi
  done
  wait 2>/dev/null
  rm -rf "$ready_dir"
}

on_signal() {
  stopping=1
  echo "humps pipeline stopping (signal)" >&2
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
  node_args=()
  if [ "$name" = optimiser ] && [ -n "$cluster" ]; then
    node_args+=(-p "cluster:=$cluster")
  fi
  "$exe" --ros-args -r "__ns:=$namespace" -r "__node:=$name" \
    --params-file "$config_dir/vehicle.yaml" --params-file "$config_dir/driver.yaml" \
    --params-file "$config_dir/run.yaml" "${node_args[@]}" >"$log_dir/$name.log" 2>&1 &
  pid_of[$name]=$!
  name_of[$!]=$name
done

# Wait for every node's ready file, watching for deaths meanwhile.
deadline=$((SECONDS + ready_timeout))
while :; do
  for p in "${!name_of[@]}"; do
    if ! kill -0 "$p" 2>/dev/null; then
      wait "$p"; rc=$?
      dead="${name_of[$p]}"; unset "name_of[$p]"
      echo "launch.sh: node '$dead' died during start-up (exit $rc); see $log_dir/$dead.log" >&2
      tail -n 5 "$log_dir/$dead.log" >&2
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
    echo "launch.sh: not ready after ${ready_timeout} s: ${missing[*]} (logs in $log_dir)" >&2
    stop_all; exit 1
  fi
  sleep 0.1
done

echo "humps pipeline ready: namespace $namespace, ${#selected[@]} nodes ($(for e in "${selected[@]}"; do printf '%s ' "${e%%:*}"; done| sed 's/ $//')), ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}, logs in $log_dir${cluster:+, optimiser runs on the Dask cluster $cluster}"

# Supervise: the first node to exit ends the pipeline.
while :; do
  wait -n -p exited_pid
  rc=$?
  [ "$stopping" = 1 ] && exit 0
  if [ -n "${exited_pid:-}" ] && [ -n "${name_of[$exited_pid]:-}" ]; then
    dead="${name_of[$exited_pid]}"
    unset "name_of[$exited_pid]"
    echo "launch.sh: node '$dead' exited (status $rc); stopping the pipeline. See $log_dir/$dead.log" >&2
    stop_all
    exit 1
  fi
done
