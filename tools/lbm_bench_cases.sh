# The list layout's bench cases, shared by tools/bench_lbm_bins_ab.sh and
# tools/bench_lbm_knob_ab.sh (sourced): `args CASE` prints the `calib lbm
# bench` options of CASE; `row JSON` prints mlups, remote and local step.
args() { case $1 in
  box64) echo "--cells 200";; box32) echo "--cells 200 --precision f32";;
  rbb) echo "--cells 96 --phi 0.4 --d 16";; rcli) echo "--cells 96 --phi 0.4 --d 16 --boundary cli";;
  rbb32) echo "--cells 96 --phi 0.4 --d 16 --precision f32";;
  rr55) echo "--cells 55 --phi 0.4 --d 16 --n-spheres 16 --collision rr";;
  trt55) echo "--cells 55 --phi 0.4 --d 16 --n-spheres 16";;
  *) echo "unknown case $1" >&2; return 1;; esac; }
row() { python3 -c "import json,sys; v=json.load(sys.stdin); print('%.1f %.1f %.1f' % (v['mlups'], v.get('mlups_remote_step',0), v.get('mlups_local_step',0)))" <<<"$1"; }
