#!/usr/bin/env bash
# Soft-sphere throughput side by side with the LAMMPS peer (issue 15):
# installs LAMMPS from Debian when missing, then, under /work/bench.lock so
# that benchmarks never overlap, runs /work/shared/peers/lammps_granular_box.in
# on 2 ranks and `calib dpm bench` on 2 threads on the same state
# (N = 4 nc^3, phi = 0.3, e = 0.9, kn = 1e5, dt = t_c/50, skin 0.2) and
# prints both particle-step rates and their ratio. With reps > 1 the two
# codes run alternately reps times each and the best run of each is compared
# (one stray process on a 2-core machine halves a 2-thread rate; the best of
# a few is the rate of the code, the same rule for both). Under /work/bin/bench
# (its gate /work/bench.quiet is up and it holds the lock) the runs go
# straight on; otherwise they take /work/bench.lock themselves.
# Usage: [CALIB=path/to/calib] script/peer-lammps.sh [nc=20] [fric=0] [nrun=2000] [reps=1]; run dir /work/peers/lammps.
set -euo pipefail
nc=${1:-20}; fric=${2:-0}; nrun=${3:-2000}; reps=${4:-1}
export DEBIAN_FRONTEND=noninteractive
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
if ! command -v lmp >/dev/null 2>&1; then
  echo "peer-lammps: apt-get install lammps openmpi-bin" >&2
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends lammps openmpi-bin >/dev/null
fi
calib=${CALIB:-$(cd "$(dirname "$0")/.." && pwd)/target/release/calib}
run=/work/peers/lammps; mkdir -p "$run"; cd "$run"
n=$((4 * nc * nc * nc)); mu=0; kt=0; [ "$fric" = 0 ] || { mu=0.5; kt=0.2857142857142857; }
lock="flock /work/bench.lock"; [ -e /work/bench.quiet ] && lock=""
$lock bash -c "
  for r in \$(seq 1 $reps); do
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1 \
      mpirun -np 2 --bind-to core lmp -in /work/shared/peers/lammps_granular_box.in -var nc $nc -var fric $fric \
      -var nrun $nrun -log log.\$r.lammps -screen none
    '$calib' dpm bench --n $n --phi 0.3 --e 0.9 --friction $mu --kt-over-kn $kt --kn 1e5 --skin 0.2 --steps $nrun --json > calib.\$r.json
  done
"
python3 - "$n" "$nrun" "$reps" <<'PY'
import json, sys
n, steps, reps = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
lmp, cal = [], []
for r in range(1, reps + 1):
    loop = [l for l in open(f"log.{r}.lammps") if l.startswith("Loop time")][-1].split()[3]
    lmp.append(n * steps / float(loop))
    cal.append(json.load(open(f"calib.{r}.json")))
best = max(cal, key=lambda c: c["particle_steps_per_s"])
runs = " ".join(f"{a/1e6:.1f}/{c['particle_steps_per_s']/1e6:.1f}" for a, c in zip(lmp, cal))
# each calib run follows its LAMMPS run within seconds, so the two usually
# share the machine's state (this VM's speed flips by ~2x between minutes):
# the median of the paired ratios is the steadier figure
pairs = sorted(c["particle_steps_per_s"] / a for a, c in zip(lmp, cal))
med = pairs[len(pairs) // 2] if len(pairs) % 2 else 0.5 * (pairs[len(pairs) // 2 - 1] + pairs[len(pairs) // 2])
print(f"N = {n}: LAMMPS 2 ranks {max(lmp)/1e6:.1f} M particle-steps/s; calib {best['threads']} threads {best['particle_steps_per_s']/1e6:.1f} M; ratio {best['particle_steps_per_s']/max(lmp):.2f} (best of {reps}; runs LAMMPS/calib: {runs}); paired ratios median {med:.2f} ({pairs[0]:.2f}-{pairs[-1]:.2f})")
PY
