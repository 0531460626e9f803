#!/usr/bin/env bash
# make demo: assemble a scene (default: the table) through the ROS graph, headless. The step images
# are drawn off-screen beside the run (pipeline/step_images.py), so no rviz renders in software
# while the physics runs. Leaves out/<task>/report.json, plan.json and images/. Usage: demo.sh [task] [seed]
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
set +u  # the catkin setup scripts read unset variables
# shellcheck disable=SC1091
source env.sh
set -u
task=${1:-worlds/table}
seed=${2:-0}
name=$(basename "$task")
out="$repo/out/$name"
mkdir -p "$out"
rm -rf "$out/images"

port=$((12000 + RANDOM % 2000))
export ROS_MASTER_URI="http://localhost:$port"

echo "demo: assembling $task (seed $seed), ROS master :$port; log in $out/roslaunch.log"
roslaunch -p "$port" pr2_assembly assemble.launch task:="$task" seed:="$seed" out:="$out" \
  headless:=true images:=true 2>&1 | tee "$out/roslaunch.log" | grep --line-buffered -E '^\[ *[0-9.]+ s\]|^(part|SUCCESS|FAILED)|^[a-z_0-9]+ +(prepare|build) ' || true

python - "$out/report.json" "$out/plan.json" <<'PY'
import json, sys
report, plan = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
print(f"demo: {report['task']}: {'SUCCESS' if report['success'] else 'FAILED'}: {report['message']}")
# arm trajectory time only (as arm planning's message names it: no gripper actions, no settling)
motion_s = sum(s["times"][-1] for m in plan["motions"] for s in m["segments"] if s.get("times"))
sim_s = report["timings_s"].get("sim", 0.0)
if sim_s > 0:
    print(f"demo: simulated {motion_s:.1f} s of arm trajectories in {sim_s:.1f} s: {motion_s / sim_s:.1f}x real time")
sys.exit(0 if report["success"] else 1)
PY
ls "$out/images" | sed 's/^/demo: image /'
