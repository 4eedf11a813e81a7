#!/bin/bash
# Score your SLAM on a SubT run in CI (doc/ci.md): install, run, gate, keep report.html.
# A job step for GitHub Actions or GitLab CI on Ubuntu 20.04 + ROS Noetic (or Debian 12);
# keep $OUT as the job's artifacts. Exit status: non-zero when the gate failed.
#   WS    the catkin workspace, your SLAM package in $WS/src (default ~/catkin_ws)
#   TEST  the .test file (default: this folder's slam_gate.test)
#   OUT   where results.json, gate.xml (JUnit), gate.md and report.html go (default ./ci_out)
#   SUBT_SCORING_GIT  subt_scoring's git URL (to install it; or put it in $WS/src yourself)
#   TEST_ARGS  more arguments of the .test, e.g. "rate:=10 bag:=/data/sr_B_route1.bag"
set -u -o pipefail
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
WS=${WS:-$HOME/catkin_ws}
TEST=${TEST:-$HERE/slam_gate.test}
OUT=${OUT:-$PWD/ci_out}

# install (once per runner: skipped when the workspace is built)
if [ ! -e "$WS/devel/setup.bash" ]; then
  set -e
  mkdir -p "$WS/src"
  [ -d "$WS/src/subt_scoring" ] || git clone --depth 1 "${SUBT_SCORING_GIT:?set it to the git URL of subt_scoring}" \
    "$WS/src/subt_scoring"
  source /opt/ros/noetic/setup.bash 2>/dev/null || true
  (cd "$WS" && rosdep install --from-paths src --ignore-src -y -r)
  (cd "$WS" && catkin_make -DPYTHON_EXECUTABLE=/usr/bin/python3)
  (cd "$WS" && catkin_make sample_run_sr_B_loop -DPYTHON_EXECUTABLE=/usr/bin/python3)  # the sample run
  set +e
fi
source "$WS/devel/setup.bash"

# run and gate: the bag plays with your SLAM; score_gate fails the test on a missed requirement
mkdir -p "$OUT"
rm -f "$OUT/gate.xml" "$OUT/gate.md" "$OUT/report.html"
rostest --text "$TEST" out:="$OUT" ${TEST_ARGS:-} 2>&1 | tee "$OUT/rostest.log"
# (rostest --text exits 0 whatever its tests say: the verdict is the gate's JUnit file)
if [ ! -s "$OUT/gate.xml" ]; then
  echo "slam gate: no verdict written ($OUT/gate.xml): see $OUT/rostest.log"
  status=1
else
  catkin_test_results "$OUT"
  status=$?
fi

# what to look at, whatever the verdict: the gate's page, else one from what was written
if [ ! -s "$OUT/report.html" ] && [ -s "$OUT/results.json" ]; then
  rosrun subt_scoring subt_score report "$OUT/results.json" -o "$OUT/report.html"
fi
if [ -n "${GITHUB_STEP_SUMMARY:-}" ] && [ -s "$OUT/gate.md" ]; then
  cat "$OUT/gate.md" >> "$GITHUB_STEP_SUMMARY"
fi
echo "slam gate: exit $status; report: $OUT/report.html"
exit "$status"
