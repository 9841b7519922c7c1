#!/usr/bin/env bash
# A/B of several calib binaries on the list layout's bench cases
# (README, LBM layouts: "On a machine without AVX-512"), interleaved, in
# one call. One row per run: case, binary, mlups, mlups_remote_step,
# mlups_local_step.
#
# usage: tools/bench_lbm_bins_ab.sh REPS "CASES" BIN... (under /work/bin/bench)
# cases: box64 box32 rbb rcli rbb32 rr55 trt55; env THREADS (2), STEPS (20)
reps=$1; cases=$2; shift 2
args() { case $1 in
  box64) echo "--cells 200";; box32) echo "--cells 200 --precision f32";;
  rbb) echo "--cells 96 --phi 0.4 --d 16";; rcli) echo "--cells 96 --phi 0.4 --d 16 --boundary cli";;
  rbb32) echo "--cells 96 --phi 0.4 --d 16 --precision f32";;
  rr55) echo "--cells 55 --phi 0.4 --d 16 --n-spheres 16 --collision rr";;
  trt55) echo "--cells 55 --phi 0.4 --d 16 --n-spheres 16";; esac; }
for r in $(seq $reps); do for c in $cases; do for b in "$@"; do
  out=$($b lbm bench --threads ${THREADS:-2} --steps ${STEPS:-20} --no-stream --layout list $(args $c) --json)
  echo "$c $(basename $b) $(python3 -c "import json,sys; v=json.load(sys.stdin); print('%.1f %.1f %.1f' % (v['mlups'], v.get('mlups_remote_step',0), v.get('mlups_local_step',0)))" <<<"$out")"
done; done; done
