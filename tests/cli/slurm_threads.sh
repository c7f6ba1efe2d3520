#!/usr/bin/env bash
# demrun's --threads follows the CPUs Slurm gives a job step (SLURM_CPUS_PER_TASK) when the option is
# not given, and the option (or --config) wins when it is; a value that is not an integer in
# [1, 4096] is ignored (one thread). Seen through the note demrun prints for more threads than cores.
# usage: slurm_threads.sh BIN_DIR WORK_DIR PYTHON
source "$(dirname "$0")/common.sh"
D="$bin/demrun"
"$bin/jetgen" --diameter 4 --length 6 --fill 0.9 --seed 1 -o jet.h5 || exit 1
"$bin/wallgen" --diameter 5 -o wall.h5 || exit 1
cores=$(env -u OMP_NUM_THREADS -u OMP_THREAD_LIMIT nproc)  # (as OpenMP counts them)
over=$(( cores + 1 ))
# run NAME [demrun options]: a short run; its stderr in NAME.err
run() { local name=$1; shift; "$D" --jet jet.h5 --wall wall.h5 --t-end 0.5 --progress none -o "$name.h5" "$@" 2>"$name.err"; }

SLURM_CPUS_PER_TASK=$over run env; st=$?
[ "$st" = 0 ] && [ "$(wc -l <env.err)" = 1 ] && grep -q -- "--threads $over is more than the $cores cores" env.err \
  && ok || { bad "SLURM_CPUS_PER_TASK=$over without --threads: exit $st, not $over threads"; cat env.err; }
SLURM_CPUS_PER_TASK=$over run given --threads 1; st=$?
[ "$st" = 0 ] && [ ! -s given.err ] && ok || { bad "--threads 1 did not win over SLURM_CPUS_PER_TASK (exit $st)"; cat given.err; }
printf 'threads = 1\n' >one.toml
SLURM_CPUS_PER_TASK=$over run config --config one.toml; st=$?
[ "$st" = 0 ] && [ ! -s config.err ] && ok || { bad "--config's threads did not win over SLURM_CPUS_PER_TASK (exit $st)"; cat config.err; }
for v in "" 0 -3 abc "${over}x" 99999; do
  SLURM_CPUS_PER_TASK=$v run odd; st=$?
  [ "$st" = 0 ] && [ ! -s odd.err ] && ok || { bad "SLURM_CPUS_PER_TASK='$v': exit $st, or not one thread"; cat odd.err; }
done
# resuming a run: the step's CPUs too
SLURM_CPUS_PER_TASK=1 "$D" --jet jet.h5 --wall wall.h5 --t-end 0.3 --progress none --checkpoint ck.h5 -o part.h5 2>/dev/null
SLURM_CPUS_PER_TASK=$over "$D" --resume ck.h5 --t-end 0.5 --progress none -o resumed.h5 2>resumed.err; st=$?
[ "$st" = 0 ] && grep -q -- "--threads $over is more than" resumed.err && ok \
  || { bad "--resume with SLURM_CPUS_PER_TASK=$over: exit $st, not $over threads"; cat resumed.err; }
# the trajectory does not depend on where the thread count came from
"$py" - <<'PY' && ok || bad "SLURM_CPUS_PER_TASK changed the trajectory"
import h5py, numpy as np
a, b = h5py.File("env.h5", "r"), h5py.File("given.h5", "r")
for k in ("position", "velocity"):
    assert np.array_equal(a[f"particles/grains/{k}/value"][()], b[f"particles/grains/{k}/value"][()]), k
PY
summary slurm_threads.sh
