#!/usr/bin/env bash
# repeat_rostest.sh TEST N HOGS ONE_CORE LOGDIR: run the rostest TEST.test N times in a
# row (make test-repeat), each run a line with its verdict and time, stopping at the
# first failure; HOGS CPU hogs (`yes`) beside it the whole time; ONE_CORE=1 pins the
# rostest and one hog to core 0 (a machine with half the CPU, busy). The hogs are this
# script's own children, stopped by PID. Exit status: non-zero when a run failed.
set -u
test=$1; n=$2; hogs=$3; one_core=$4; logs=$5
mkdir -p "$logs"
hog_pids=()
stop_hogs() { for pid in "${hog_pids[@]}"; do kill "$pid" 2>/dev/null; done; hog_pids=(); }
trap stop_hogs EXIT INT TERM
pin=()
if [ "$one_core" = 1 ]; then
  pin=(taskset -c 0)
  taskset -c 0 yes > /dev/null & hog_pids+=($!)
  what="on core 0 beside a CPU hog"
else
  for _ in $(seq "$hogs"); do yes > /dev/null & hog_pids+=($!); done
  what="beside $hogs CPU hog(s)"
fi
passed=0
for i in $(seq "$n"); do
  start=$(date +%s)
  log="$logs/$test.$i.log"
  if "${pin[@]}" rostest --text subt_scoring "$test.test" > "$log" 2>&1; then
    passed=$((passed + 1))
    echo "$test run $i/$n $what: passed in $(( $(date +%s) - start )) s"
  else
    echo "$test run $i/$n $what: FAILED in $(( $(date +%s) - start )) s (log: $log)"
    grep -E "^(FAIL|ERROR):|AssertionError|never said" "$log" | head -n 10
    break
  fi
done
echo "$test: $passed of $n passed $what"
[ "$passed" = "$n" ]
