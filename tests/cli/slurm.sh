#!/usr/bin/env bash
# The studies on a one-machine Slurm cluster (docs/CLUSTER.md), brought up here: munged with its
# own key and socket, slurmctld and slurmd in the foreground, slurm.conf from `hostname -s` and
# nproc, all state and logs in a temporary folder; every daemon stopped by its PID at the end.
# A tiny v2 study, run (1) inside one allocation, make -j2 RUNNER='srun -n1 -c1 --exact', and
# (2) as one job per run from the "login node", RUNNER='srun -n1 -c1 --quit-on-interrupt', gives
# files bitwise the same (datasets and parameters) as plain make -j2, every heavy step being a
# Slurm job step (1) or job (2). An scancel in the middle of a study leaves no incomplete file under
# a final name, and a second make finishes only what is missing (the interrupted runs resume).
# Needs root and Debian's slurm-wlm and munge (pipelines/install-deps.sh); elsewhere exit 77 (skipped).
# usage: slurm.sh BIN_DIR WORK_DIR PYTHON
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/common.sh"
if [ "$(id -u)" != 0 ]; then echo "slurm cli: skipped (a Slurm cluster of one machine needs root)"; exit 77; fi
for c in munged munge slurmctld slurmd sbatch srun scancel squeue sinfo; do
  command -v "$c" >/dev/null || { echo "slurm cli: skipped ($c not installed: apt-get install slurm-wlm munge)"; exit 77; }
done

T=$(mktemp -d /tmp/granjet-slurm.XXXXXX) || exit 1
pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null
    wait "$p" 2>/dev/null
  done
  rm -rf "$T"
}
trap cleanup EXIT
trap 'exit 1' INT TERM

# --- the cluster -----------------------------------------------------------------------------------
mkdir -p "$T/munge" "$T/state" "$T/spool" "$T/log"
chmod 700 "$T/munge"
dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 2>/dev/null && chmod 400 "$T/munge/munge.key"
sock=$T/munge/munge.socket
munged -F --force --socket="$sock" --key-file="$T/munge/munge.key" --log-file="$T/log/munged.log" \
  --pid-file="$T/munge/munged.pid" --seed-file="$T/munge/munged.seed" >"$T/log/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do munge -S "$sock" -n 2>/dev/null | unmunge -S "$sock" >/dev/null 2>&1 && break; sleep 0.1; done
munge -S "$sock" -n | unmunge -S "$sock" >/dev/null 2>&1 && ok || { bad "munged did not start"; cat "$T/log/munged.out"; exit 1; }

host=$(hostname -s) cpus=$(nproc)
read -r port1 port2 < <("$py" -c "
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(('', 0))
print(*[x.getsockname()[1] for x in s])")
: >"$T/plugstack.conf"
export SLURM_CONF=$T/slurm.conf
cat >"$SLURM_CONF" <<CONF
ClusterName=granjet
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port1
SlurmdPort=$port2
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
SlurmctldDebug=verbose
PlugStackConfig=$T/plugstack.conf
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
KillWait=10
MailProg=/bin/true
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -D -c -f "$SLURM_CONF" >"$T/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$T/log/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [ "$(sinfo -h -o %t 2>/dev/null)" = idle ] && break; sleep 0.2; done
if [ "$(sinfo -h -o %t 2>/dev/null)" = idle ] && srun -n1 true 2>srun.err; then ok; else
  bad "the cluster did not come up: $(sinfo -h -o %t 2>&1)"; cat srun.err; tail -5 "$T/log/slurmctld.log" "$T/log/slurmd.log"; exit 1
fi

# --- the study: v2 on two aspects, two seeds each (4 runs), its table -------------------------------
mk() {
  local runs=$1; shift
  make -C "$src" -f Makefile.runs --no-print-directory RUNS="$runs" BIN="$bin" PYTHON="$py" STUDY_BUILD= \
    PROFILE=quick "V2_ASPECT=1 2" V2_SEEDS=2 "$@" "$runs/quick/v2/v2.tsv"
}
# wait_job ID [SECONDS]: until the job has left the queue
wait_job() { for _ in $(seq $((${2:-90} * 5))); do squeue -h -j "$1" 2>/dev/null | grep -q . || return 0; sleep 0.2; done; return 1; }
# steps JOB: the job's steps slurmd has launched; jobs_made: the jobs srun has asked for so far
steps() { grep -c "launch task StepId=$1\.[0-9]" "$T/log/slurmd.log"; }
jobs_made() { grep -c "_slurm_rpc_allocate_resources" "$T/log/slurmctld.log"; }
heavy=6  # 4 demrun runs and 2 scatter

mk "$work/plain" -j2 >plain.txt 2>&1 && ok || { bad "plain make failed"; tail plain.txt; }

job=$(sbatch --parsable -n 2 -o alloc.out --chdir "$work" \
  --wrap "$(printf '%q ' make -C "$src" -f Makefile.runs --no-print-directory RUNS="$work/alloc" BIN="$bin" \
  PYTHON="$py" STUDY_BUILD= PROFILE=quick "V2_ASPECT=1 2" V2_SEEDS=2 -j2 "RUNNER=srun -n1 -c1 --exact" \
  "$work/alloc/quick/v2/v2.tsv")")
wait_job "$job" 120 && ok || { bad "the allocation's job $job did not end"; scancel "$job"; }
[ -s "$work/alloc/quick/v2/v2.tsv" ] && ok || { bad "inside the allocation: no v2.tsv"; tail alloc.out; }
[ "$(steps "$job")" -ge $heavy ] && ok || bad "inside the allocation: $(steps "$job") job steps, wanted $heavy or more"
"$py" "$src/tests/cli/slurm_compare.py" "$work/plain/quick" "$work/alloc/quick" >cmp1.txt && ok \
  || { bad "srun --exact in an allocation: files differ from plain make"; tail cmp1.txt; }

j0=$(jobs_made)
mk "$work/perjob" -j2 "RUNNER=srun -n1 -c1 --quit-on-interrupt" >perjob.txt 2>&1 && ok || { bad "one job per run failed"; tail perjob.txt; }
[ $(( $(jobs_made) - j0 )) -ge $heavy ] && ok || bad "one job per run: $(( $(jobs_made) - j0 )) jobs, wanted $heavy or more"
"$py" "$src/tests/cli/slurm_compare.py" "$work/plain/quick" "$work/perjob/quick" >cmp2.txt && ok \
  || { bad "one job per run: files differ from plain make"; tail cmp2.txt; }

# --- scancel in the middle: longer runs (a jet of 200 d), cancelled once a run has finished and
# another is under way; then no incomplete file under a final name, and make resumes
R=$work/cancel
long=(V2_LENGTH=200 V2_TMAX=150)
job=$(sbatch --parsable -n 2 -o cancel.out --chdir "$work" \
  --wrap "$(printf '%q ' make -C "$src" -f Makefile.runs --no-print-directory RUNS="$R" BIN="$bin" PYTHON="$py" \
  STUDY_BUILD= PROFILE=quick "V2_ASPECT=1 2" V2_SEEDS=2 "${long[@]}" -j2 "RUNNER=srun -n1 -c1 --exact" \
  "$R/quick/v2/v2.tsv")")
cancelled=
for _ in $(seq 600); do
  # a run has finished (its sidecar, written last, is there) and another is under way (its
  # output's temporary name): past the end of the first, cancel
  if compgen -G "$R/quick/v2/*/traj-*.xmf" >/dev/null && compgen -G "$R/quick/v2/*/.traj-*" >/dev/null; then
    sleep 0.5
    if compgen -G "$R/quick/v2/*/.traj-*" >/dev/null; then scancel "$job" && cancelled=yes; break; fi
  fi
  squeue -h -j "$job" 2>/dev/null | grep -q . || break
  sleep 0.1
done
[ "$cancelled" ] && ok || bad "no moment with a finished run and one under way (job $job): $(ls -a "$R"/quick/v2/* 2>&1 | tr '\n' ' ')"
wait_job "$job" 60 && ok || bad "the cancelled job $job did not leave the queue"
for _ in $(seq 100); do pgrep -f "$R/" >/dev/null || break; sleep 0.1; done
! pgrep -f "$R/" >/dev/null && ok || bad "processes of the cancelled study still run: $(pgrep -af "$R/")"
find "$R" -name '*.h5' ! -name '.*' ! -name '*.ckpt.h5' >final.txt
"$py" - final.txt <<'PY' && ok || bad "an incomplete file or an interrupted run under a final name after scancel"
import os, sys, h5py
for p in open(sys.argv[1]).read().split():
    with h5py.File(p, "r") as f:
        assert f.attrs.get("complete", 1) == 1, f"{p}: complete = 0"
        if os.path.basename(p).startswith("traj-"):
            assert f.attrs["finished"] == 1, f"{p}: finished = {f.attrs['finished']}"
PY
done_trajs=$(ls "$R"/quick/v2/*/traj-[0-9].h5 2>/dev/null)
compgen -G "$R/quick/v2/*/traj-*.ckpt.h5" >/dev/null && ok || bad "after scancel: no run left its checkpoint"

ndone=$(echo "$done_trajs" | grep -c .)
[ "$ndone" -ge 1 ] && [ "$ndone" -lt 4 ] && [ ! -e "$R/quick/v2/v2.tsv" ] && ok \
  || bad "after scancel: $ndone of 4 runs finished, v2.tsv $( [ -e "$R/quick/v2/v2.tsv" ] && echo made || echo missing)"
before=$(for f in $done_trajs "$R"/quick/v2/*/jet-*.h5; do stat -c '%n %Y.%y' "$f"; done)
mk "$R" -j2 "${long[@]}" "RUNNER=srun -n1 -c1 --quit-on-interrupt" >resume.txt 2>&1 && [ -s "$R/quick/v2/v2.tsv" ] && ok \
  || { bad "make after scancel failed"; tail resume.txt; }
after=$(for f in $done_trajs "$R"/quick/v2/*/jet-*.h5; do stat -c '%n %Y.%y' "$f"; done)
[ "$before" = "$after" ] && ok || bad "make after scancel remade finished files"
[ "$(grep -c "run_demrun.sh " resume.txt)" = $((4 - ndone)) ] && ok \
  || bad "make after scancel ran $(grep -c "run_demrun.sh " resume.txt) runs, wanted $((4 - ndone))"
if grep -q "resuming" resume.txt; then ok; else
  bad "no interrupted run resumed from its checkpoint"; grep -i "resum\|checkpoint" resume.txt cancel.out | head
fi
mk "$R" -q "${long[@]}" >/dev/null 2>&1 && ok || bad "after the second make: not up to date"
summary slurm.sh
