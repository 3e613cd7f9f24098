#!/usr/bin/env bash
# bbsea beside MuJoCo, PyBullet and OMPL on the same work, in one invocation, on this machine.
#
# Installs the peers from PyPI into a venv of their own (.venv/peers: mujoco 4.1.0, pybullet
# 3.2.7, ompl 2.0.1, numpy) and the Debian packages MuJoCo's off-screen rendering and the profile
# need (EGL/Mesa, OSMesa, linux-perf); builds bbsea's benches; writes the work as files
# (`cargo bench --bench peers -- export`: the scenes' bodies and joints after the settle, the
# cameras, the IK targets, the planning problem); then runs bbsea and each peer alternately,
# ROUNDS rounds, and prints the ratio table. Then the end-to-end figures: demonstrations per
# minute (`cargo bench --bench collect`) and where an attempt's time goes (a perf profile of one
# collection, scripts/perf_stages.py), and where a physics step goes (a perf profile of one physics
# run). Everything lands in OUT (default out/bench-peers).
#
# Usage: scripts/bench-peers.sh [ROUNDS]   (default 5; ONLY=ik,rrt limits the work items)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
rounds=${1:-5}
out=${OUT:-$root/out/bench-peers}
mkdir -p "$out"
export OMP_WAIT_POLICY=PASSIVE

apt_install() {
  local missing=()
  for pkg in "$@"; do dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg"); done
  [ ${#missing[@]} -eq 0 ] && return 0
  local sudo=()
  if [ "$(id -u)" != 0 ]; then
    command -v sudo >/dev/null || { echo "bench-peers: ${missing[*]} missing; install them as root" >&2; exit 1; }
    sudo=(sudo -n)
  fi
  echo "bench-peers: installing ${missing[*]}" >&2
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}" >&2 ||
    { "${sudo[@]}" apt-get update -q >&2 &&
      "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}" >&2; }
}
apt_install python3-venv libegl1 libgl1-mesa-dri libosmesa6 linux-perf

venv=$root/.venv/peers
if [ ! -x "$venv/bin/pip" ]; then rm -rf "$venv" && python3 -m venv "$venv"; fi
if ! "$venv/bin/python" -c 'import mujoco, pybullet, ompl, numpy' 2>/dev/null; then
  echo "bench-peers: installing mujoco, pybullet, ompl into $venv" >&2
  "$venv/bin/python" -m pip install -q --disable-pip-version-check \
    mujoco==4.1.0 pybullet==3.2.7 ompl==2.0.1 numpy==2.4.6 >&2
fi
# bbsea renders on one thread; so does Mesa's llvmpipe under MuJoCo with this.
export LP_NUM_THREADS=1

bash scripts/libtorch.sh >/dev/null
cargo build --release --locked -q --bin bbsea --example profile_step
peers=$(cargo bench --locked -q --bench peers --no-run --message-format=json-render-diagnostics |
  "$venv/bin/python" -c 'import json,sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("executable") and m.get("target", {}).get("name") == "peers": print(m["executable"])')
[ -x "$peers" ] || { echo "bench-peers: the peers bench did not build" >&2; exit 1; }
"$peers" export "$out/export"

{
  "$venv/bin/python" scripts/peers/run.py --bbsea "$peers" --export "$out/export" --rounds "$rounds" \
    --out "$out/results.jsonl" ${ONLY:+--only "$ONLY"}
  echo
  echo "End to end (bbsea only): \`cargo bench --bench collect\`, pick-and-place, both cameras 64² RGB-D at 10 Hz, MCAP written"
  echo
  cargo bench --locked -q --bench collect 2>/dev/null | sed -n 's/^\(--jobs [12]: .*\)$/- \1/p'
  echo
  if ! perf record -q -o /dev/null true 2>/dev/null; then
    echo "(perf cannot record here: kernel.perf_event_paranoid is $(cat /proc/sys/kernel/perf_event_paranoid); run as root or lower it for the profiles)"
    exit 0
  fi
  # One collection under perf: 20 pick-and-place attempts, one job, sampled at 500 Hz.
  rm -rf "$out/profile-demos"
  perf record -q -F 500 --call-graph dwarf,16384 -o "$out/collect.perf" \
    target/release/bbsea collect --tasks suites/pick_place.json --demos-per-task 5 --max-attempts 5 \
    --jobs 1 --out "$out/profile-demos" >/dev/null 2>&1
  # --no-inline: resolving inlined frames through addr2line takes minutes; the stages are named by
  # functions that are not inlined.
  perf script --no-inline -i "$out/collect.perf" 2>/dev/null >"$out/collect.perf.txt"
  echo "Where an attempt's time goes (\`perf record\` of \`bbsea collect --tasks suites/pick_place.json --demos-per-task 5 --jobs 1\`, CPU time by stage):"
  echo
  attempts=$(python3 -c 'import json,sys; print(sum(t["attempts"] for t in json.load(open(sys.argv[1]))["tasks"]))' \
    "$out/profile-demos/report.json")
  python3 scripts/perf_stages.py attempt "$out/collect.perf.txt" 500 "$attempts"
  echo
  # Where a physics step goes: table3, nothing asleep, 20,000 steps, sampled at 1 kHz.
  perf record -q -F 1000 --call-graph dwarf,32768 -o "$out/step.perf" \
    target/release/examples/profile_step scenes/table3.json >/dev/null 2>&1
  perf script --no-inline -i "$out/step.perf" 2>/dev/null >"$out/step.perf.txt"
  echo "Where a physics step goes (\`perf record\` of \`examples/profile_step scenes/table3.json\`, 20,000 steps, nothing asleep):"
  echo
  python3 scripts/perf_stages.py step "$out/step.perf.txt" 1000 20000
} | tee "$out/table.md"
