#!/usr/bin/env bash
# The layers of lib/ (ARCHITECTURE.md, "Layers"): each folder includes only its own headers and
# those of the folders below it, the table that CMakeLists.txt links by:
#   core <- io <- {scene, analysis, theory, dem}; {dem, scene} <- run; all of them <- cli <- tools
# Every #include "X/..." (or <X/...> naming a folder of lib/) in lib/ and tools/ is checked
# against it; an include against the grain, a folder of lib/ missing from the table or a path
# with ".." fails the test, each printed as FILE:LINE: TEXT; so does HDF5 named outside lib/io (a
# type such as hid_t or hsize_t, an H5* function or constant, hdf5.h). The check is then run on
# copies of lib/ with one forbidden line added, which it must refuse, so that it cannot pass
# vacuously.
# usage: layers.sh BIN_DIR WORK_DIR PYTHON   (BIN_DIR and PYTHON are not used)
#        layers.sh --check ROOT                (the tree's check alone: the build runs it)
root=$(cd "$(dirname "$0")/../.." && pwd)

# folder: the folders it may include ("granjet" is the generated version header, core's).
allowed() {
  case $1 in
    core)                        echo "core granjet" ;;
    io)                          echo "core granjet io" ;;
    scene|analysis|theory|dem)   echo "core granjet io $1" ;;
    run)                         echo "core granjet io dem scene run" ;;
    cli)                         echo "core granjet io scene analysis theory dem run cli" ;;
    tools)                       echo "core granjet io scene analysis theory dem run cli" ;;
    *)                           return 1 ;;
  esac
}
layers="core granjet io scene analysis theory dem run cli"

# check LIB_DIR TOOLS_DIR: prints each violation; true when there is none.
check() {
  local lib=$1 tools=$2 base folder table="" found=0
  base=$(dirname "$lib")
  for dir in "$lib"/*/; do
    folder=$(basename "$dir")
    if allowed "$folder" >/dev/null; then
      table+="$folder=$(allowed "$folder");"
    else
      echo "lib/$folder: a folder of lib/ that is not in the layer table (tests/cli/layers.sh)"
      found=1
    fi
  done
  table+="tools=$(allowed tools);"
  (cd "$base" && grep -rnE '^[[:space:]]*#[[:space:]]*include' lib tools \
     --include='*.hpp' --include='*.cpp' --include='*.h' --include='*.in') |
    awk -v table="$table" -v layers="$layers" '
      BEGIN {
        n = split(table, rows, ";")
        for (r = 1; r <= n; ++r) if (rows[r] != "") {
          split(rows[r], kv, "="); may[kv[1]] = kv[2]
          m = split(kv[2], to, " "); for (k = 1; k <= m; ++k) ok[kv[1] "," to[k]] = 1
        }
        m = split(layers, ls, " "); for (k = 1; k <= m; ++k) layer[ls[k]] = 1
      }
      {
        file = $0; sub(/:.*/, "", file)
        rest = substr($0, length(file) + 2); line = rest; sub(/:.*/, "", line)
        text = substr(rest, length(line) + 2)
        split(file, parts, "/"); folder = parts[1] == "tools" ? "tools" : parts[2]
        if (!(folder in may)) next
        inc = text
        if (!match(inc, /include[[:space:]]*["<][^">]*[">]/)) next
        inc = substr(inc, RSTART, RLENGTH); sub(/^include[[:space:]]*/, "", inc)
        quoted = substr(inc, 1, 1) == "\""; inc = substr(inc, 2, length(inc) - 2)
        where = file ":" line ": " text
        if (inc ~ /\.\./) { print where " (no .. in an include)"; bad = 1; next }
        if (index(inc, "/") == 0) {
          if (quoted) { print where " (name the folder: \"layer/file\")"; bad = 1 }
          next
        }
        top = inc; sub(/\/.*/, "", top)
        if (!(top in layer)) {  # <...> outside lib/ (Eigen/Core, CLI/CLI.hpp, sys/wait.h)
          if (quoted) { print where " (not a folder of lib/)"; bad = 1 }
          next
        }
        if (!((folder "," top) in ok)) { print where " (" folder " may include only: " may[folder] ")"; bad = 1 }
      }
      END { exit bad }' || found=1
  # HDF5 through io only: outside lib/io, no HDF5 type (hid_t, hsize_t: io/h5.hpp's h5::Id and
  # h5::Size name them), no H5* function or constant and no HDF5 header, comments aside.
  (cd "$base" && grep -rnE '\<(hid_t|hsize_t|hssize_t|herr_t|htri_t)\>|\<H5[A-Z]?[a-z][A-Za-z0-9_]*[[:space:]]*\(|\<H5[A-Z]+_[A-Z0-9_]+\>|include[[:space:]]*[<"](hdf5|H5[A-Za-z_]*)\.h[">]' \
     lib tools --include='*.hpp' --include='*.cpp' --include='*.h' --include='*.in') |
    awk '
      {
        file = $0; sub(/:.*/, "", file)
        rest = substr($0, length(file) + 2); line = rest; sub(/:.*/, "", line)
        text = substr(rest, length(line) + 2)
        if (file ~ /^lib\/io\//) next
        code = text; sub(/\/\/.*/, "", code)
        if (code ~ /#[[:space:]]*include/) code = text  # (a header name holds no comment)
        if (code !~ /(^|[^A-Za-z0-9_])(hid_t|hsize_t|hssize_t|herr_t|htri_t)([^A-Za-z0-9_]|$)/ &&
            code !~ /(^|[^A-Za-z0-9_])H5[A-Z]?[a-z][A-Za-z0-9_]*[[:space:]]*\(/ &&
            code !~ /(^|[^A-Za-z0-9_])H5[A-Z]+_[A-Z0-9_]+/ &&
            code !~ /include[[:space:]]*[<"](hdf5|H5[A-Za-z_]*)\.h[">]/) next
        print file ":" line ": " text " (HDF5 is lib/io'"'"'s: call h5:: and io::, name h5::Id and h5::Size)"; bad = 1
      }
      END { exit bad }' || found=1
  [ "$found" = 0 ]
}

if [ "${1:-}" = --check ]; then
  check "$2/lib" "$2/tools" && exit 0
  echo "layers: an include against the layers of lib/, or HDF5 named outside lib/io (ARCHITECTURE.md, \"Layers\")" >&2
  exit 1
fi
source "$(dirname "$0")/common.sh"

# The tree as it is.
if out=$(check "$root/lib" "$root/tools"); then ok; else bad "includes against the layers:"; echo "$out"; fi

# Copies with one forbidden include each (and one allowed), which the check must tell apart.
try() {  # try FILE TEXT WANT(pass|fail)
  rm -rf copy; mkdir -p copy; cp -r "$root/lib" copy/lib; cp -r "$root/tools" copy/tools
  printf '%s\n' "$2" >>"copy/$1"
  if check copy/lib copy/tools >/dev/null; then got=pass; else got=fail; fi
  [ "$got" = "$3" ] && ok || bad "$1 + '$2': the check says $got, wanted $3"
}
try lib/dem/simulation.cpp '#include "scene/jet.hpp"' fail    # the violation the layers removed
try lib/dem/laws.hpp '#include "cli/cli.hpp"' fail
try lib/core/params.cpp '#include "io/h5.hpp"' fail
try lib/io/h5.cpp '#include "dem/system.hpp"' fail
try lib/scene/wall.cpp '#include "analysis/trajectory.hpp"' fail
try lib/run/demrun.cpp '#include "cli/cli.hpp"' fail
try lib/analysis/scatter.cpp '#  include <theory/fit.hpp>' fail
try lib/theory/fit.cpp '#include "../dem/system.hpp"' fail
try lib/dem/engine.cpp '#include "system.hpp"' fail
# HDF5's own names outside lib/io, which the check must refuse (in io, or in a comment: let through).
try lib/dem/checkpoint.cpp 'static hid_t g_file = -1;' fail
try lib/analysis/trajectory.hpp 'inline hsize_t rows_of() { return 0; }' fail
try tools/scatter.cpp 'herr_t status = 0;' fail
try lib/theory/fitkin.cpp 'void f() { H5Fflush(0, H5F_SCOPE_GLOBAL); }' fail
try lib/scene/wall.cpp 'const auto plist = H5P_DEFAULT;' fail
try lib/run/demrun.cpp '#include <hdf5.h>' fail
try lib/io/h5md.cpp 'static hid_t g_probe = H5I_INVALID_HID;' pass
try lib/dem/checkpoint.cpp '// (a crash inside H5Ocopy(), not a hid_t of ours)' pass
try lib/analysis/scatter.cpp 'static const gj::h5::Size g_rows = 0;' pass
mkdir_try() { rm -rf copy; mkdir -p copy; cp -r "$root/lib" copy/lib; cp -r "$root/tools" copy/tools; mkdir copy/lib/extra
  touch copy/lib/extra/x.cpp; if check copy/lib copy/tools >/dev/null; then bad "a folder outside the table passes"; else ok; fi; }
mkdir_try
try lib/run/demrun.cpp '#include "scene/jet.hpp"' pass
try lib/cli/cli.cpp '#include "dem/simulation.hpp"' pass
try tools/demrun.cpp '#include "analysis/scatter.hpp"' pass

summary layers
