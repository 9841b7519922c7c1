#!/usr/bin/env bash
# A/B of one benchmarking knob of the list layout (README, LBM layouts),
# one binary, the knob's values interleaved in one call. One row per run:
# case, value, mlups, mlups_remote_step, mlups_local_step.
#
# usage: tools/bench_lbm_knob_ab.sh BIN  (under /work/bin/bench)
# env: KNOB (CALIB_LBM_MASKED), VALUES ("0 1"), REPS (1),
#      CASES ("box64 box32 rbb rcli rr55"), THREADS (2), STEPS (20)
set -u
bin=$1
knob=${KNOB:-CALIB_LBM_MASKED}
reps=${REPS:-1}
cases=${CASES:-"box64 box32 rbb rcli rr55"}
values=${VALUES:-"0 1"}
. "$(dirname "$0")/lbm_bench_cases.sh"
for r in $(seq "$reps"); do for c in $cases; do for v in $values; do
  out=$(env "$knob=$v" "$bin" lbm bench --threads "${THREADS:-2}" --steps "${STEPS:-20}" --no-stream --layout list $(args "$c") --json)
  echo "$c $v $(row "$out")"
done; done; done
