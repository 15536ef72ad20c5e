#!/usr/bin/env bash
# ros_ws/test.sh: run the humps test suite.
#
# Bootstraps first (ros_ws/setup.sh: a no-op when up to date), sources
# ros_ws/env.sh, isolates the run on its own ROS_DOMAIN_ID with discovery on
# localhost, cleans stale Fast DDS shared memory, then runs pytest over
# tests/ and the packages' own test/ directories. Extra arguments go to
# pytest; if one of them names an existing file or directory (optionally
# with ::test), only what is named is collected.
#
#   ros_ws/test.sh                      # everything
#   ros_ws/test.sh -m "not slow" -x     # pytest options
#   ros_ws/test.sh tests/foundation     # one directory
#
# Environment: HUMPS_TEST_DOMAIN_ID fixes the ROS_DOMAIN_ID (default: a
# random one in 1..100); HUMPS_TEST_WORKERS sets the number of pytest-xdist
# workers (default 2, one per core of the machines this runs on; 0: none,
# everything in one process). Each worker has a domain of its own and runs
# whole test files (tests/conftest.py). Passing -n yourself overrides it.
# Exits non-zero when a test fails and when no test was collected.
set -euo pipefail

WS="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(dirname "$WS")"

# Checked before the bootstrap, so that a typo does not wait for it.
workers="${HUMPS_TEST_WORKERS:-2}"
case "$workers" in
  ''|*[!0-9]*) echo "test.sh: HUMPS_TEST_WORKERS must be a whole number (0: no workers), got '$workers'" >&2; exit 2 ;;
esac

"$WS/setup.sh"

set +u
# shellcheck disable=SC1091
source "$WS/env.sh"
set -u

if [ -n "${HUMPS_TEST_DOMAIN_ID:-}" ]; then
  ROS_DOMAIN_ID="$HUMPS_TEST_DOMAIN_ID"
else
  # Random, so that parallel runs on one machine are unlikely to collide.
  ROS_DOMAIN_ID=$(( ( (RANDOM << 15 | RANDOM) ^ $$ ) % 100 + 1 ))
fi
export ROS_DOMAIN_ID
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
unset ROS_LOCALHOST_ONLY ROS_STATIC_PEERS
export PYTHONDONTWRITEBYTECODE=1

fastdds shm clean >/dev/null 2>&1 || true
python "$WS/tools/clean_stale_shm.py" || true

# Arguments naming an existing path (relative to the caller's directory,
# optionally with ::test) are made absolute, since pytest runs from the repo.
args=()
explicit=0
for a in "$@"; do
  p="${a%%::*}"
  if [ "${a#-}" = "$a" ] && [ -e "$p" ]; then
    explicit=1
    a="$(realpath "$p")${a#"$p"}"
  fi
  args+=("$a")
done
targets=()
if [ "$explicit" = 0 ]; then
  targets+=("$REPO/tests")
  for t in "$REPO"/*/test; do
    [ -d "$t" ] && targets+=("$t")
  done
fi

for a in "$@"; do
  case "$a" in -n|-n[0-9]*|--numprocesses|--numprocesses=*|no:xdist) workers=0 ;; esac
done
if [ "$workers" -gt 0 ]; then
  args=(-n "$workers" --dist loadfile --no-loadscope-reorder "${args[@]}")
fi

echo "test: ROS_DOMAIN_ID=$ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE, $([ "$workers" -gt 0 ] && echo "$workers pytest-xdist workers (domains from $ROS_DOMAIN_ID)" || echo "one pytest process")"
cd "$REPO"
set +e
# A temp folder per session: pytest empties --basetemp when it starts, so a
# shared one would wipe a concurrent session's files.
basetemp="$WS/log/pytest-tmp-$$"
python -m pytest --basetemp="$basetemp" "${targets[@]}" "${args[@]}"
rc=$?
set -e
# Kept when something failed, for its logs; removed otherwise (recordings
# make it large).
[ "$rc" -eq 0 ] && rm -rf "$basetemp"
if [ "$rc" -eq 5 ]; then
  echo "test.sh: pytest collected no test; treating that as a failure" >&2
  exit 1
fi
exit "$rc"
