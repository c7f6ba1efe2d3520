# Sourced by the benchmarks that time a window of the standard scene from its checkpoint
# (bench/instructions.sh, bench/awake_together.sh): in the current folder, the standard jet and
# target, and the checkpoint of the standard run at time $1, each made once and then reused.
#   standard_window BIN T_FROM     sets ck (the checkpoint's file name) and DT (the time step);
#                                  on failure calls the caller's die
standard_window() {
  local bin=$1 t_from=$2
  DT=0.002
  ck="ck$t_from.h5"
  [ -e jet.h5 ] || "$bin/jetgen" --diameter 10 --length 200 --fill 0.9 --seed 11 -o jet.h5 >/dev/null
  [ -e wall.h5 ] || "$bin/wallgen" --diameter 22 -o wall.h5 >/dev/null
  if [ ! -e "$ck" ]; then
    echo "$(basename "$0" .sh): the standard scene to t = $t_from for the window's checkpoint (once per WORK)" >&2
    "$bin/demrun" --jet jet.h5 --wall wall.h5 --dt "$DT" --t-end "$t_from" --frame-dt 25 --threads 1 \
      --progress none --checkpoint "$ck" -o to-start.h5 || die "the run to t = $t_from failed"
  fi
}
