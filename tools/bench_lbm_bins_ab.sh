#!/usr/bin/env bash
# A/B of several calib binaries on the list layout's bench cases
# (README, LBM layouts: "On a machine without AVX-512"), interleaved, in
# one call. One row per run: case, binary, mlups, mlups_remote_step,
# mlups_local_step.
#
# usage: tools/bench_lbm_bins_ab.sh REPS "CASES" BIN... (under /work/bin/bench)
# cases: box64 box32 rbb rcli rbb32 rr55 trt55; env THREADS (2), STEPS (20)
reps=$1; cases=$2; shift 2
. "$(dirname "$0")/lbm_bench_cases.sh"
for r in $(seq $reps); do for c in $cases; do for b in "$@"; do
  out=$($b lbm bench --threads ${THREADS:-2} --steps ${STEPS:-20} --no-stream --layout list $(args $c) --json)
  echo "$c $(basename $b) $(row "$out")"
done; done; done
