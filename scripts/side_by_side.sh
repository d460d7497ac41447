#!/bin/bash
# Side by side: a measurement of an earlier commit and of this checkout, alternated (so that the machine's
# noise hits both alike), the order swapped every round (REV first in odd rounds, this checkout first in even ones:
# the first run of a pair ran ahead of the second here, even with the same code on both sides). WHAT is "composed"
# (the default: the composed lock-step 3 s run with the recorder, its real-time factor) or "study" (make bench's study rows: the sequential reference loop's and the batch engine's
# scenarios of 3 s per second, and the whole study of 1000 scenarios).
#
#     scripts/side_by_side.sh REV [ROUNDS] [WHAT]      (after make setup; ROUNDS default 4)
set -eo pipefail
rev=${1:?usage: scripts/side_by_side.sh REV [ROUNDS] [composed|study]}
rounds=${2:-4}
what=${3:-composed}
case "$what" in composed|study) ;; *) echo "side_by_side: WHAT must be composed or study, got '$what'" >&2; exit 2;; esac
here=$(cd "$(dirname "$0")/.." && pwd)
old=$(mktemp -d)
trap 'rm -rf "$old"' EXIT
git -C "$here" worktree add -q --detach "$old/tree" "$rev"
trap 'git -C "$here" worktree remove --force "$old/tree"; rm -rf "$old"' EXIT
ln -s "$here/.venv" "$old/tree/.venv"
(cd "$old/tree/ros2_ws" && mkdir -p log && export VIRTUAL_ENV="$here/.venv" PATH="$here/.venv/bin:$PATH" \
   AMENT_PREFIX_PATH="$here/.venv" CMAKE_PREFIX_PATH="$here/.venv" &&
 colcon --log-base log build --event-handlers console_direct- --cmake-args -DBUILD_TESTING=OFF \
   -DPython3_EXECUTABLE="$here/.venv/bin/python" > log/last_build.txt 2>&1)
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$((150 + $$ % 50))} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
for tree in "$old/tree" "$here"; do  # compile and load every kernel once
  (cd "$tree" && source env.sh && python launch_scripts/run_system.py --deployment composed --duration 0.2 \
     --out "$old/warm" --overwrite > /dev/null && if [ "$what" = study ]; then python -m sc_study.batch; fi)
done
for round in $(seq "$rounds"); do
  order=("$old/tree" "$here")
  if (( round % 2 == 0 )); then order=("$here" "$old/tree"); fi
  for tree in "${order[@]}"; do
    label=$([ "$tree" = "$here" ] && echo "this checkout" || echo "$rev")
    if [ "$what" = study ]; then
      (cd "$tree/scripts" && source ../env.sh && python -c "import sys; from bench import study_speed; \
r = study_speed(); print(f'{sys.argv[1]:>14}  round {sys.argv[2]}: sequential {r[\"sequential_per_second\"]:.2f}/s, batch \
{r[\"batch_per_second\"]:.1f}/s ({r[\"batch_per_second\"] / r[\"sequential_per_second\"]:.1f}x), 1000 scenarios in \
{r[\"whole_1000\"]:.1f} s')" "$label" "$round")
      continue
    fi
    out="$old/run_$round"
    (cd "$tree" && source env.sh && python launch_scripts/run_system.py --deployment composed --duration 3 \
       --out "$out" --overwrite > /dev/null)
    python3 -c "import json, sys; m = json.load(open(sys.argv[1]))['reports']['plant_node']['metrics']; \
print(f'{sys.argv[2]:>14}  round {sys.argv[3]}: real-time factor {m[\"real_time_factor\"]:.3f}')" \
      "$out/run.json" "$label" "$round"
  done
done
