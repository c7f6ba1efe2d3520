#!/usr/bin/env bash
# The cost estimate printed before a study (pipelines/studies_cost.py) gives the wall time for
# make's own -j (read from make's command line, in each of its spellings) and, with WORKERS=N (make
# variable or environment), on N workers: the runs shared out longest first, never less than the
# longest run; and the estimate prices the runs' own contact law (DEMRUN_FLAGS).
# usage: slurm_cost.sh BIN_DIR WORK_DIR PYTHON
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/common.sh"
mk() {
  make -C "$src" -f Makefile.runs --no-print-directory RUNS="$work/r" BIN="$bin" PYTHON="$py" STUDY_BUILD= \
    PROFILE=quick "$@" -n v2 2>&1 | grep "^  total:"
}
for j in "-j3" "-j 3" "-kj3" "--jobs=3" "--jobs 3"; do
  # shellcheck disable=SC2086
  mk $j >t.txt && grep -q "with -j3 on 3 free cores" t.txt && ok || { bad "make $j: not the -j3 estimate"; cat t.txt; }
done
mk >t.txt && grep -q "with -j1 on 1 free core" t.txt && ok || { bad "make without -j: not one core"; cat t.txt; }
mk -j2 WORKERS=64 >t.txt && grep -q "with -j2 on 2 free cores, .* on 64 workers (WORKERS)" t.txt && ok \
  || { bad "WORKERS=64: no estimate on 64 workers"; cat t.txt; }
# v2 of the quick profile: 8 runs, so 64 workers take as long as the longest run
w=$(sed -n 's/.*, \([0-9.]* [a-z]*\) on 64 workers.*/\1/p' t.txt); l=$(sed -n 's/.*(the longest run \([0-9.]* [a-z]*\);.*/\1/p' t.txt)
[ -n "$w" ] && [ "$w" = "$l" ] && ok || bad "64 workers for 8 runs: '$w', the longest run '$l'"
WORKERS=4 mk -j2 >t.txt && grep -q "on 4 workers (WORKERS)" t.txt && ok || { bad "WORKERS=4 in the environment: ignored"; cat t.txt; }
# The estimate prices the runs' own contact law: studies.mk hands the cost model its BIN and
# DEMRUN_FLAGS, whose time step demrun resolves. Half of Hooke's default dt doubles the grain-steps,
# and Hertz's step is not Hooke's; before the tools exist, the estimate says it assumes Hooke's.
steps() {  # v2's grain-steps in the estimate of `make -n v2` with the given variables
  make -C "$src" -f Makefile.runs --no-print-directory RUNS="$work/r" BIN="$bin" PYTHON="$py" STUDY_BUILD= \
    PROFILE=quick "$@" -n v2 2>&1 | sed -n 's/^  v2 .*grains, *\([^ ]*\) grain-steps.*/\1/p'
}
half=$(cd "$src/pipelines" && "$py" -c 'import studies_cost as c; print(repr(0.01 * c.contact_time(0.75)))')
hooke=$(steps) halved=$(steps DEMRUN_FLAGS="--dt $half") hertz=$(steps DEMRUN_FLAGS='--normal hertz')
"$py" -c 'import sys; a, b = map(float, sys.argv[1:]); assert abs(b / a - 2) < 0.01' "$hooke" "$halved" 2>/dev/null && ok \
  || bad "DEMRUN_FLAGS='--dt $half': grain-steps '$halved', not twice Hooke's default '$hooke'"
[ -n "$hertz" ] && [ "$hertz" != "$hooke" ] && ok || bad "DEMRUN_FLAGS='--normal hertz': grain-steps '$hertz', Hooke's '$hooke'"
hertz_eq=$(steps DEMRUN_FLAGS='--normal=hertz')  # (the same option in CLI11's other spelling)
[ -n "$hertz_eq" ] && [ "$hertz_eq" = "$hertz" ] && ok || bad "DEMRUN_FLAGS='--normal=hertz': grain-steps '$hertz_eq', not '$hertz'"
make -C "$src" -f Makefile.runs --no-print-directory RUNS="$work/r" BIN="$work/nobin" PYTHON="$py" STUDY_BUILD= \
  PROFILE=quick DEMRUN_FLAGS='--normal hertz' -n v2 >t.txt 2>&1
grep -q "^studies_cost: note: no tools in $work/nobin yet: the time step is Hooke's" t.txt && grep -q "^  total:" t.txt \
  && ! grep -q Traceback t.txt && ok || { bad "no tools yet: not Hooke's estimate with a note"; cat t.txt; }
cd "$src/pipelines" && "$py" - <<'PY' && ok || bad "studies_cost.py: jobs_of or makespan wrong"
import studies_cost as c
cases = {("-j2",): 2, ("-j", "5"): 5, ("-kj7",): 7, ("--jobs=4",): 4, ("--jobs", "6"): 6, ("-j",): 0,
         ("-f", "Makefile.runs", "all"): None, ("-fj", "all"): None, ("-C", "-j3"): None, ("-j", "all"): 0}
for argv, want in cases.items():
    assert c.jobs_of(list(argv)) == want, (argv, c.jobs_of(list(argv)), want)
assert c.jobs_of(["all"], " -j8 --jobserver-auth=3,4") == 8   # a sub-make: MAKEFLAGS
assert c.jobs_of(["all"], "k -j3") == 3
assert c.makespan([5, 3, 3, 3], 2) == 8 and c.makespan([1] * 64, 64) == 1 and c.makespan([10, 1, 1], 64) == 10
assert c.makespan([4, 4, 2, 2], 2) == 6 and c.makespan([], 8) == 0
PY
summary slurm_cost.sh
