# ros_ws/env.sh: the humps workspace environment. Source it (bash), from
# any directory, after ros_ws/setup.sh has run:
#
#     source ros_ws/env.sh
#
# It activates the venv ros_ws/.venv, puts the venv prefix on
# CMAKE_PREFIX_PATH and AMENT_PREFIX_PATH (without it ament_index cannot
# find std_msgs and the other wheel packages), sources
# ros_ws/install/setup.bash, and puts the packages' executables
# (ros_ws/install/<pkg>/lib/<pkg>, where the console scripts such as
# `humps` go) on PATH.
#
# Defaults, set only where the variable is unset (export your own first to
# override):
#   ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   DDS discovery stays on loopback
#   OPENBLAS_NUM_THREADS=1                    small matrices, many processes
#   MALLOC_MMAP_THRESHOLD_=2097152            message-sized blocks from the heap,
#   MALLOC_TRIM_THRESHOLD_=33554432           not a fresh mapping each (glibc)
#   RMW_IMPLEMENTATION=rmw_fastrtps_cpp
#   FASTRTPS_DEFAULT_PROFILES_FILE=ros_ws/config/fastdds_fast_discovery.xml
#   ROS_LOG_DIR=ros_ws/log/ros                node logs stay in the workspace
#                                             (only when ROS_HOME is unset too)
#   DASK_CONFIG=ros_ws/config/dask            Dask settings for cluster workers
#                                             started from this environment
# ROS_DOMAIN_ID is left as you set it.

if [ -z "${BASH_VERSION:-}" ]; then
  echo "ros_ws/env.sh: source it from bash" >&2
  return 1 2>/dev/null || exit 1
fi

_humps_ws="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

if [ ! -x "$_humps_ws/.venv/bin/python" ] || [ ! -f "$_humps_ws/install/setup.bash" ]; then
  echo "ros_ws/env.sh: the workspace is not set up; run $_humps_ws/setup.sh first" >&2
  unset _humps_ws
  return 1 2>/dev/null || exit 1
fi

# Prepend $2 to the colon-separated variable named $1 unless already there.
_humps_prepend() {
  local cur="${!1:-}"
  case ":$cur:" in
    *":$2:"*) ;;
    *) export "$1=$2${cur:+:$cur}" ;;
  esac
}

# shellcheck disable=SC1091
source "$_humps_ws/.venv/bin/activate"
_humps_prepend CMAKE_PREFIX_PATH "$_humps_ws/.venv"
_humps_prepend AMENT_PREFIX_PATH "$_humps_ws/.venv"

# shellcheck disable=SC1091
source "$_humps_ws/install/setup.bash"
# colcon's hooks leave a trailing ':' (an empty entry, i.e. the current
# directory) when the variable was unset before.
[ -n "${LD_LIBRARY_PATH:-}" ] && export LD_LIBRARY_PATH="${LD_LIBRARY_PATH%:}"

for _humps_pkg in humps_sim humps_optimiser; do
  if [ -d "$_humps_ws/install/$_humps_pkg/lib/$_humps_pkg" ]; then
    _humps_prepend PATH "$_humps_ws/install/$_humps_pkg/lib/$_humps_pkg"
  fi
done

: "${ROS_AUTOMATIC_DISCOVERY_RANGE:=LOCALHOST}"
: "${RMW_IMPLEMENTATION:=rmw_fastrtps_cpp}"
: "${FASTRTPS_DEFAULT_PROFILES_FILE:=$_humps_ws/config/fastdds_fast_discovery.xml}"
# One BLAS thread per process: the pipeline runs one process per node on
# few cores, its matrices are small (20 x 20), and OpenBLAS's spinning
# worker threads then steal the other nodes' CPU (measured: the driver node
# took 23 ms of CPU per run with the default, 8.8 ms with one thread).
: "${OPENBLAS_NUM_THREADS:=1}"
# glibc's malloc: blocks up to 2 MB from the heap (not a fresh mmap each),
# and up to 32 MB of freed heap kept for the next message. The pipeline's
# run-sized messages (0.6-1 MB, in 128-256 kB arrays) were each a fresh
# mapping whose page faults cost more than the work: filling a
# RoadExcitation took 0.75 ms and serialising it 2.1 ms with glibc's
# defaults, 0.12 and 0.18 ms with these; the core's own speed is unchanged.
: "${MALLOC_MMAP_THRESHOLD_:=2097152}"
: "${MALLOC_TRIM_THRESHOLD_:=33554432}"
export ROS_AUTOMATIC_DISCOVERY_RANGE RMW_IMPLEMENTATION FASTRTPS_DEFAULT_PROFILES_FILE
export OPENBLAS_NUM_THREADS MALLOC_MMAP_THRESHOLD_ MALLOC_TRIM_THRESHOLD_
# Dask workers started from this environment (`dask worker`, the optimiser's
# LocalCluster) read ros_ws/config/dask/humps.yaml: it keeps Dask's nanny from
# setting MALLOC_TRIM_THRESHOLD_, which made the core 1.5x slower in a worker.
: "${DASK_CONFIG:=$_humps_ws/config/dask}"
export DASK_CONFIG
if [ -z "${ROS_LOG_DIR:-}" ] && [ -z "${ROS_HOME:-}" ]; then
  export ROS_LOG_DIR="$_humps_ws/log/ros"
fi
# HUMPS_WS: the workspace directory, for scripts and tests.
export HUMPS_WS="$_humps_ws"

unset _humps_ws _humps_pkg
unset -f _humps_prepend
