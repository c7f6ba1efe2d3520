#!/usr/bin/env bash
# A finished study is up to date: after `make all` on a tiny profile, `make -q all` is true and a
# second make does nothing (the report and settings.txt keep their dates); a changed value that no
# output reads makes only the report stale, the snapshot's time the snapshot too, and -q / -n write
# nothing. The build step is a stamp, remade only when a
# source is newer. RUNNER prefixes demrun, meshstats and scatter and nothing else, and under it
# demrun is given no --threads (its job step's CPUs); a run through a RUNNER gives the same files.
# A run stopped by SIGTERM leaves no trajectory under its final name, and make resumes it.
# usage: uptodate.sh BIN_DIR WORK_DIR PYTHON
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/common.sh"

# every study on tiny jets, one seed a point (about 30 s on 2 cores); make ARGS
TINY=(PROFILE=quick PSI0_E=0.75 "PSI0_X=0.5 1 1.5 2 2.5" PSI0_LENGTH=6 PSI0_TMIN=1 PSI0_TMAX=14 PSI0_SEEDS=1
      PSI0_FRAME_DT=2 "V2_ASPECT=1 2" V2_LENGTH=6 V2_TARGET=6 V2_TMIN=1 V2_TMAX=14 V2_SEEDS=1 V2_FRAME_DT=2
      RHEO_JET=6 RHEO_TARGET=9 RHEO_LENGTH=12 "RHEO_FILLS=0.5 0.7 0.9" RHEO_SEEDS=1 RHEO_TMIN=4 RHEO_TMAX=12
      RHEO_FRAME_DT=1 "STRONG_FILLS=0.5 0.9" STRONG_SEEDS=1)
mkb() { make -C "$src" -f Makefile.runs --no-print-directory BIN="$bin" PYTHON="$py" "${TINY[@]}" "$@"; }
mk() { mkb STUDY_BUILD= RUNS="$work/a" "$@"; }
P=$work/a/quick

mk -q all >/dev/null 2>&1 && bad "make -q all on a fresh tree: up to date" || ok
mk -j2 all >run.txt 2>&1 && [ -s "$P/report.md" ] && ok || { bad "make all failed"; tail -20 run.txt; }
mk -q all >q.txt 2>&1 && ok || { bad "make -q all after a complete run: not up to date"; mk -n all 2>&1 | tail; }
rep=$(stat -c %Y.%y "$P/report.md") set=$(stat -c %Y.%y "$P/settings.txt")
sleep 1
mk all >again.txt 2>&1 && grep -q "Nothing to be done for 'all'" again.txt && ok || { bad "second make all did something"; cat again.txt; }
[ "$(stat -c %Y.%y "$P/report.md")" = "$rep" ] && [ "$(stat -c %Y.%y "$P/settings.txt")" = "$set" ] && ok \
  || bad "second make all rewrote the report or settings.txt"

# a changed value that no output reads (the cost estimate's rate): the report is stale and nothing
# else; -q and -n leave settings.txt as it was
V=COST_RATE_FRICTIONAL=5e7
mk -q $V all >/dev/null 2>&1 && bad "$V: make -q all still true" || ok
mk -n $V all >plan.txt 2>/dev/null
grep -q "studies_report.py" plan.txt && ! grep -q "demrun\|meshstats\|scatter\|fitkin\|plot_" plan.txt && ok \
  || { bad "$V: make -n all is not the report alone"; cat plan.txt; }
[ "$(stat -c %Y.%y "$P/settings.txt")" = "$set" ] && ! grep -q "COST_RATE_FRICTIONAL = 5e7" "$P/settings.txt" && ok \
  || bad "make -q / -n rewrote settings.txt"
mk $V all >/dev/null 2>&1 && grep -q "^COST_RATE_FRICTIONAL = 5e7 \[command line\]$" "$P/settings.txt" \
  && grep -q "COST_RATE_FRICTIONAL.*5e7" "$P/report.md" && ok || bad "$V: settings.txt or the report not rewritten"
mk -q $V all >/dev/null 2>&1 && ok || bad "$V again: not up to date"
# the snapshot's time: the snapshot and the report, no run
mk -n $V SNAP_TIME=7 all >plan.txt 2>/dev/null
grep -q "plot_scene.py .*--time 7 " plan.txt && grep -q "studies_report.py" plan.txt \
  && ! grep -q "demrun\|meshstats\|scatter \|fitkin\|plot_studies\|plot_fitkin" plan.txt && ok \
  || { bad "SNAP_TIME=7: make -n all is not the snapshot and the report"; cat plan.txt; }

# the build step: a stamp newer than every source is up to date; an older one rebuilds, nothing more
mkdir -p b
touch b/tools.stamp
mkb RUNS="$work/a" BUILD="$work/b" $V -q all >/dev/null 2>&1 && ok || bad "a fresh build stamp: make -q all false"
touch -d 2000-01-01 b/tools.stamp
mkb RUNS="$work/a" BUILD="$work/b" $V -q all >/dev/null 2>&1 && bad "an old build stamp: make -q all true" || ok
mkb RUNS="$work/a" BUILD="$work/b" $V -n all >plan.txt 2>/dev/null
grep -q "cmake --build $work/b" plan.txt && ! grep -q "run_demrun\|meshstats\|scatter \|fitkin\|plot_" plan.txt && ok \
  || { bad "an old build stamp: the plan is not the build alone"; cat plan.txt; }

# RUNNER: on demrun, meshstats and scatter alone; no --threads under it, --threads 1 without
mkb STUDY_BUILD= RUNS="$work/c" RUNNER=RUN -n all >plan.txt 2>/dev/null
n=$(grep -c "run_demrun.sh\|/meshstats \|/scatter " plan.txt)
[ "$n" -gt 0 ] && [ "$(grep "run_demrun.sh" plan.txt | grep -c " RUN sh pipelines/run_demrun.sh")" = "$(grep -c run_demrun.sh plan.txt)" ] \
  && [ "$(grep -c "^RUN $bin/meshstats \|^RUN $bin/scatter " plan.txt)" = "$(grep -c "/meshstats \|/scatter " plan.txt)" ] \
  && ! grep -v "run_demrun.sh\|/meshstats \|/scatter " plan.txt | grep -q "RUN" && ! grep -q -- "--threads" plan.txt \
  && ok || { bad "RUNNER=RUN: not exactly the heavy steps prefixed"; cat plan.txt; }
mkb STUDY_BUILD= RUNS="$work/c" -n all 2>/dev/null | grep "run_demrun.sh" | grep -vq -- "--threads 1 " \
  && bad "without a RUNNER a run is not given --threads 1" || ok
# a real run through a RUNNER (a script that logs and runs its arguments): the same files
printf '#!/bin/sh\necho "$*" >>"%s/runner.log"\nexec "$@"\n' "$work" >runner.sh && chmod +x runner.sh
pt=psi0/e0.75-X1
mkb STUDY_BUILD= RUNS="$work/r" RUNNER="$work/runner.sh" "$work/r/quick/$pt/scatter.h5" >runner.txt 2>&1 && ok \
  || { bad "a point through RUNNER failed"; tail runner.txt; }
[ "$(grep -c "^sh pipelines/run_demrun.sh " runner.log)" = 1 ] && [ "$(grep -c "^$bin/scatter " runner.log)" = 1 ] \
  && [ "$(wc -l <runner.log)" = 2 ] && ok || { bad "RUNNER ran other than one demrun and one scatter"; cat runner.log; }
"$py" "$src/tests/cli/slurm_compare.py" "$work/a/quick" "$work/r/quick" "$pt/*.h5" >cmp.txt && ok \
  || { bad "the point through RUNNER differs from the plain run"; cat cmp.txt; }
# and the comparison sees a difference
cp -r "$work/r/quick/$pt" x && "$py" -c "
import h5py; f = h5py.File('x/scatter.h5', 'r+'); d = f['scatter/counts']; d[0] = d[0] + 1"
mkdir -p y && mv x y/"$(basename $pt)"
"$py" "$src/tests/cli/slurm_compare.py" "$work/a/quick/psi0" "$work/y" "$(basename $pt)/*.h5" >cmp2.txt \
  && bad "slurm_compare.py missed a changed dataset" || grep -q "scatter.h5:/scatter/counts: dataset differs" cmp2.txt && ok \
  || { bad "slurm_compare.py: wrong report"; cat cmp2.txt; }
# a run stopped as Slurm stops a job step (scancel, a time limit): make killed, and SIGTERM to every
# other process of the run at once. No trajectory under its final name (demrun keeps its frames so
# far there, finished = 0, which run_demrun.sh outlives and removes), the checkpoint stays, and make
# again resumes the run and finishes it
I=$work/int/quick/v2/l1
mkint() { mkb STUDY_BUILD= RUNS="$work/int" V2_ASPECT=1 V2_SEEDS=1 V2_LENGTH=200 V2_TMAX=150 "$@" "$I/traj-1.h5"; }
setsid bash -c "$(declare -f mkb mkint); $(declare -p TINY src bin py work I); mkint" >int.txt 2>&1 &
pg=$!
for _ in $(seq 300); do compgen -G "$I/.traj-1*" >/dev/null && break; sleep 0.1; done
sleep 0.5
pkill -KILL -g "$pg" -x make; kill -TERM -- -"$pg" 2>/dev/null
for _ in $(seq 100); do pgrep -g "$pg" >/dev/null || break; sleep 0.1; done
[ ! -e "$I/traj-1.h5" ] && [ -s "$I/traj-1.ckpt.h5" ] && ok \
  || { bad "a run stopped by SIGTERM: $(ls -a "$I" | tr '\n' ' ')"; tail -5 int.txt; }
mkint >int2.txt 2>&1 && grep -q "resuming $I/traj-1.h5" int2.txt && [ ! -e "$I/traj-1.ckpt.h5" ] \
  && [ "$("$py" -c "import h5py; print(h5py.File('$I/traj-1.h5', 'r').attrs['finished'])")" = 1 ] && ok \
  || { bad "make after the stop: not resumed to a finished run"; tail -5 int2.txt; }
summary uptodate.sh
