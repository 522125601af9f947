#!/usr/bin/env bash
# A real PX4 autopilot in the loop: PX4 v1.15.4 SITL (SIH quadrotor, no Gazebo) and the
# Micro-XRCE-DDS Agent v2.4.2, built offline from the sources in ../shared/px4 into a cache
# outside the source tree, and run with a command of yours inside a network namespace that has
# nothing but loopback (nothing leaves the machine).
#
#   scripts/px4-sitl.sh build            build both (once; ~13 CPU-minutes; again only when
#                                         a source archive changes)
#   scripts/px4-sitl.sh status           say whether the build is there (exit 0) or not (exit 1)
#   scripts/px4-sitl.sh run [opts] -- CMD ...
#                                         in a fresh loopback-only namespace: start the agent and
#                                         PX4 SIH, wait until PX4 can arm, run CMD, stop both;
#                                         exits with CMD's status
#     --domain N       DDS domain of PX4 and the agent (default 0)
#     --param NAME=V   set a PX4 parameter before CMD starts (repeatable)
#     --log DIR        keep PX4's and the agent's console output there (default: a temp dir,
#                      printed at the end)
#     --timeout S      give up if PX4 is not ready for takeoff after S seconds (default 60)
#     --px4-log        keep PX4's logger running (stopped by default: the runtime keeps its
#                      own log, and SIH's lockstep clock waits for the logger)
#   CMD sees PX4_SITL_BIN (PX4's bin dir: "$PX4_SITL_BIN/px4-commander mode auto:loiter" talks to
#   the running PX4), PX4_SITL_LOG (PX4's console output, growing) and PX4_SITL_DOMAIN.
#
# Environment: FLOAT_PX4_CACHE (default ~/.cache/float-px4), FLOAT_SHARED_DIR (default
# ../shared beside the checkout), PX4_SITL_JOBS (build jobs, default the core count).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
cache="${FLOAT_PX4_CACHE:-$HOME/.cache/float-px4}"
shared="${FLOAT_SHARED_DIR:-$here/../shared}"
src="$shared/px4"
jobs="${PX4_SITL_JOBS:-$(nproc)}"
px4_root="$cache/src/PX4-Autopilot"
px4_bin="$px4_root/build/px4_sitl_default/bin"
agent_bin="$cache/agent-build/MicroXRCEAgent"
# The Debian packages PX4's generators and the agent need (setup.sh installs what is missing).
px4_packages="python3-empy python3-kconfiglib python3-genmsg python3-jsonschema python3-future"
px4_packages+=" python3-jinja2 python3-yaml python3-lxml ninja-build cmake g++ git zstd"
px4_packages+=" libspdlog-dev libfmt-dev libfastrtps-dev libfastcdr-dev iproute2 util-linux"

die() { echo "px4-sitl: $*" >&2; exit 1; }
stamp_of() { sha256sum "$@" | sha256sum | cut -c1-16; }

# One commit in a folder that is not yet a repository (PX4's version header runs git describe;
# its submodule targets depend on each submodule's .git).
git_commit_here() {
  local dir="$1"
  [ -e "$dir/.git" ] && return 0
  git -C "$dir" init -q
  git -C "$dir" -c advice.addEmbeddedRepo=false add -A
  git -C "$dir" -c user.name=float -c user.email=float@localhost commit -q -m "source snapshot" \
    --no-verify
}

build() {
  [ -d "$src" ] || die "no PX4 sources: $src is absent (set FLOAT_SHARED_DIR)"
  FLOAT_EXTRA_PACKAGES="$px4_packages" "$here/scripts/setup.sh"
  mkdir -p "$cache"
  export PATH="/usr/bin:$PATH"  # PX4's generators need Debian's python3 and its modules
  local t0 t1 stamp
  t0=$(date +%s)
  # PX4
  stamp=$(stamp_of "$src/px4-v1.15.4-sitl-src.tar.zst" "$src/micro-cdr-v2.0.1-src.tar.zst")
  if [ "$(cat "$cache/src.stamp" 2>/dev/null)" != "$stamp" ]; then
    echo "px4-sitl: unpacking PX4 v1.15.4 into $cache/src"
    rm -rf "$cache/src" "$cache/src.stamp" "$cache/px4.stamp"
    mkdir -p "$cache/src"
    zstd -dc "$src/px4-v1.15.4-sitl-src.tar.zst" | tar -x -C "$cache/src"
    zstd -dc "$src/micro-cdr-v2.0.1-src.tar.zst" | tar -x -C "$cache/src"
    git_commit_here "$cache/src/microcdr"
    git -C "$cache/src/microcdr" tag v2.0.1
    # The CMSIS table gyro_fft needs is not in the snapshot; SITL does not need the module.
    sed -i 's/^CONFIG_MODULES_GYRO_FFT=y/CONFIG_MODULES_GYRO_FFT=n/' \
      "$px4_root/boards/px4/sitl/default.px4board"
    for sub in src/modules/mavlink/mavlink src/modules/mavlink/mavlink/pymavlink \
      src/modules/uxrce_dds_client/Micro-XRCE-DDS-Client src/drivers/gps/devices \
      src/lib/events/libevents src/lib/heatshrink/heatshrink; do
      [ -d "$px4_root/$sub" ] || die "PX4 snapshot lacks the submodule $sub"
    done
    # innermost first, so each parent records its submodules as committed gitlinks
    git_commit_here "$px4_root/src/modules/mavlink/mavlink/pymavlink"
    for sub in src/modules/mavlink/mavlink src/modules/uxrce_dds_client/Micro-XRCE-DDS-Client \
      src/drivers/gps/devices src/lib/events/libevents src/lib/heatshrink/heatshrink; do
      git_commit_here "$px4_root/$sub"
    done
    git_commit_here "$px4_root"
    git -C "$px4_root" tag v1.15.4
    echo "$stamp" >"$cache/src.stamp"
  fi
  if [ "$(cat "$cache/px4.stamp" 2>/dev/null)" != "$stamp" ] || [ ! -x "$px4_bin/px4" ]; then
    echo "px4-sitl: building PX4 SITL (make px4_sitl_default, $jobs jobs; with the agent ~13 CPU-minutes)"
    # The XRCE client's superbuild clones Micro-CDR from its upstream URL: use the local copy.
    (cd "$px4_root" &&
      GIT_SUBMODULES_ARE_EVIL=1 GIT_CONFIG_COUNT=1 \
      GIT_CONFIG_KEY_0="url.file://$cache/src/microcdr.insteadOf" \
      GIT_CONFIG_VALUE_0="https://github.com/eProsima/Micro-CDR.git" \
      nice -n 10 make px4_sitl_default -j"$jobs") >"$cache/px4-build.log" 2>&1 ||
      { tail -40 "$cache/px4-build.log" >&2; die "PX4 build failed (whole log: $cache/px4-build.log)"; }
    echo "$stamp" >"$cache/px4.stamp"
  fi
  t1=$(date +%s)
  echo "px4-sitl: PX4 ready in $((t1 - t0)) s: $px4_bin/px4"
  # Agent
  stamp=$(stamp_of "$src/micro-xrce-dds-agent-v2.4.2-src.tar.zst")
  if [ "$(cat "$cache/agent.stamp" 2>/dev/null)" != "$stamp" ] || [ ! -x "$agent_bin" ]; then
    echo "px4-sitl: building Micro-XRCE-DDS Agent v2.4.2"
    rm -rf "$cache/agent-src" "$cache/agent-build" "$cache/agent.stamp"
    mkdir -p "$cache/agent-src"
    zstd -dc "$src/micro-xrce-dds-agent-v2.4.2-src.tar.zst" | tar -x -C "$cache/agent-src"
    # Debian 12 has Fast-DDS 2.9 and fmt 9: the system ones, no superbuild, fmt's ostream shim.
    (nice -n 10 cmake -S "$cache/agent-src/agent" -B "$cache/agent-build" -G Ninja \
      -DCMAKE_BUILD_TYPE=Release -DUAGENT_SUPERBUILD=OFF -DUAGENT_USE_SYSTEM_FASTCDR=ON \
      -DUAGENT_USE_SYSTEM_FASTDDS=ON -DUAGENT_USE_SYSTEM_LOGGER=ON -DUAGENT_P2P_PROFILE=OFF \
      -DCMAKE_CXX_FLAGS=-DFMT_DEPRECATED_OSTREAM=1 &&
      nice -n 10 cmake --build "$cache/agent-build" -j"$jobs") >"$cache/agent-build.log" 2>&1 ||
      { tail -40 "$cache/agent-build.log" >&2; die "agent build failed (whole log: $cache/agent-build.log)"; }
    echo "$stamp" >"$cache/agent.stamp"
  fi
  echo "px4-sitl: agent ready in $(($(date +%s) - t1)) s: $agent_bin"
  echo "px4-sitl: build total $(($(date +%s) - t0)) s"
}

status() {
  if [ -x "$px4_bin/px4" ] && [ -x "$agent_bin" ]; then
    echo "px4-sitl: built: $px4_bin/px4, $agent_bin"
    return 0
  fi
  echo "px4-sitl: not built in $cache (run scripts/px4-sitl.sh build)"
  return 1
}

# Inside the namespace: loopback up, agent, PX4 SIH, wait for "Ready for takeoff", params, CMD.
sitl_pids=()
stop_sitl() {
  for p in "${sitl_pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${sitl_pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  sitl_pids=()
}
inner() {
  trap stop_sitl EXIT
  local domain="$1" logdir="$2" timeout="$3" keep_log="$4" nparams="$5"
  shift 5
  local params=("${@:1:$nparams}")
  shift "$nparams"
  ip link set lo up
  # Nothing but loopback may exist here: refuse to start otherwise.
  if ip -o link show | grep -v ': lo:' | grep -q .; then die "namespace has interfaces besides lo"; fi
  local work="$logdir/px4-work"  # PX4's working directory: a fresh parameter store per run
  rm -rf "$work"
  mkdir -p "$work"
  # Neither keeps the run lock (fd 9); both are stopped however this shell ends.
  # Real-time scheduling where permitted (root): PX4 SITL sets SCHED_FIFO on its work queues,
  # but its other threads stay SCHED_OTHER, and SIH's lockstep clock waits for them: on a busy
  # host PX4's time (and its odometry) stalled for 100 ms every few seconds. Under SCHED_FIFO 10
  # every PX4 thread that does not set its own policy inherits real time; the agent, which
  # relays every sample, gets SCHED_FIFO 20. Run the runtime with --realtime for the same reason.
  local rt_px4=() rt_agent=()
  if chrt -f 10 true 2>/dev/null; then rt_px4=(chrt -f 10); rt_agent=(chrt -f 20); fi
  "${rt_agent[@]}" "$agent_bin" udp4 -p 8888 >"$logdir/agent.log" 2>&1 9>&- &
  sitl_pids+=($!)
  (ROS_DOMAIN_ID="$domain" PX4_SIM_MODEL=sihsim_quadx PX4_SIMULATOR=sihsim \
    exec "${rt_px4[@]}" "$px4_bin/px4" -d -w "$work" "$px4_root/build/px4_sitl_default/etc" </dev/null) >"$logdir/px4.log" 2>&1 9>&- &
  sitl_pids+=($!)
  local pids=("${sitl_pids[@]}")
  local t=0
  until grep -q "Ready for takeoff" "$logdir/px4.log" 2>/dev/null; do
    sleep 0.5
    t=$((t + 1))
    kill -0 "${pids[1]}" 2>/dev/null || { tail -20 "$logdir/px4.log" >&2; die "PX4 exited"; }
    [ "$t" -lt $((timeout * 2)) ] || { tail -20 "$logdir/px4.log" >&2; die "PX4 not ready after $timeout s"; }
  done
  # PX4's logger is one of the components SIH's lockstep clock waits for, and its disk writes
  # compete with the host's builds; the runtime keeps its own log. (Stopping it did not remove
  # the ~110 ms pauses PX4's odometry has on a busy host: docs/px4.md.) --px4-log keeps PX4's
  # ULog (in DIR/px4-work/log).
  if [ "$keep_log" != 1 ]; then
    (cd "$work" && "$px4_bin/px4-logger" stop) >>"$logdir/params.log" 2>&1 || die "px4-logger stop failed"
  fi
  for p in "${params[@]}"; do
    (cd "$work" && "$px4_bin/px4-param" set "${p%%=*}" "${p#*=}") >>"$logdir/params.log" 2>&1 ||
      die "param set $p failed"
  done
  local rc=0
  PX4_SITL_BIN="$px4_bin" PX4_SITL_LOG="$logdir/px4.log" PX4_SITL_DOMAIN="$domain" \
    PX4_SITL_WORK="$work" "$@" 9>&- || rc=$?
  stop_sitl
  return "$rc"
}

run() {
  local domain=0 logdir="" timeout=60 keep_log=0 params=()
  while [ $# -gt 0 ]; do
    case "$1" in
      --domain) domain="$2"; shift 2 ;;
      --param) params+=("$2"); shift 2 ;;
      --log) logdir="$2"; shift 2 ;;
      --timeout) timeout="$2"; shift 2 ;;
      --px4-log) keep_log=1; shift ;;
      --) shift; break ;;
      *) die "unknown option $1 (scripts/px4-sitl.sh run [--domain N] [--param N=V] [--log DIR] -- CMD)" ;;
    esac
  done
  [ $# -gt 0 ] || die "run: no command given (scripts/px4-sitl.sh run -- CMD ...)"
  status >/dev/null || die "not built in $cache (run scripts/px4-sitl.sh build)"
  [ -n "$logdir" ] || logdir="$(mktemp -d "${TMPDIR:-/tmp}/px4-sitl.XXXXXX")"
  mkdir -p "$logdir"
  logdir="$(cd "$logdir" && pwd)"
  local rc=0
  # PX4 SITL's daemon socket and lock live in /tmp (/tmp/px4-sock-0, /tmp/px4_lock-0), shared
  # by every network namespace: one PX4 at a time on this machine (others wait, at most 10 min).
  exec 9>"${TMPDIR:-/tmp}/float-px4-sitl.lock"
  flock -w 600 9 || die "another PX4 SITL run holds ${TMPDIR:-/tmp}/float-px4-sitl.lock"
  unshare -n "$0" __inner "$domain" "$logdir" "$timeout" "$keep_log" "${#params[@]}" "${params[@]}" "$@" || rc=$?
  exec 9>&-
  echo "px4-sitl: PX4 and agent output in $logdir" >&2
  return "$rc"
}

case "${1:-}" in
  build) build ;;
  status) status ;;
  run) shift; run "$@" ;;
  __inner) shift; inner "$@" ;;
  *) sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//'; exit 2 ;;
esac
