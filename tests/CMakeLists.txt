find_package(Catch2 2 REQUIRED)
include(Catch)

# One Catch2 executable per test folder; ctest labels say what kind of test (and what cost) each is.
# stability-long (minutes) is left out of the default run: make -f Makefile.runs stability-long.
# (the eight-lane contact law's and links' test, built as lib/dem/laws.cpp is: CMakeLists.txt,
# GRANJET_AVX512)
if(GRANJET_AVX512_FLAGS)
  set_source_files_properties(unit/test_kernels.cpp PROPERTIES COMPILE_OPTIONS "${GRANJET_AVX512_FLAGS}")
endif()
foreach(kind unit physics stability stability-long)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${kind}/*.cpp)
  if(srcs)
    add_executable(test_${kind} ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp ${srcs})
    target_link_libraries(test_${kind} PRIVATE granjet Catch2::Catch2)
    target_compile_definitions(test_${kind} PRIVATE
      GRANJET_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
      GRANJET_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
    add_dependencies(test_${kind} jetgen wallgen demrun meshstats scatter fitkin)
    # --warn NoTests: a ctest entry whose name matches no test case fails instead of passing.
    catch_discover_tests(test_${kind} EXTRA_ARGS --warn NoTests PROPERTIES LABELS ${kind}
                         TEST_PREFIX "${kind}: " WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  endif()
endforeach()

# Golden files: the real binaries rerun with the commands stored in testdata/, compared with
# tolerance (tests/golden/golden.py; `make golden-update` writes .new files and shows the diff).
set(GRANJET_PYTHON /usr/bin/python3 CACHE FILEPATH "Debian's python3, with h5py and numpy")
add_test(NAME "golden: all" COMMAND ${GRANJET_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/golden/golden.py
         check --bin ${CMAKE_BINARY_DIR}/bin --testdata ${CMAKE_SOURCE_DIR}/testdata
         --work ${CMAKE_BINARY_DIR}/golden-work)
set_tests_properties("golden: all" PROPERTIES LABELS golden)

# The tools as a user runs them (tests/cli/NAME.sh BIN_DIR WORK_DIR PYTHON, label cli): exit
# codes, one-line errors, no output on failure. A script that exits 77 counts as skipped.
function(granjet_cli_test name script)
  add_test(NAME "cli: ${name}" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/${script}.sh
           ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-${script} ${GRANJET_PYTHON})
  set_tests_properties("cli: ${name}" PROPERTIES LABELS cli SKIP_RETURN_CODE 77)
endfunction()
granjet_cli_test("contract" contract)                    # every tool's exit codes and outputs
granjet_cli_test("analysis contract" analysis_contract)  # scatter and fitkin
granjet_cli_test("demrun" demrun)                        # refusals, restart, threads, --virial-wall
granjet_cli_test("studies" studies)                      # a small study through Makefile.runs
granjet_cli_test("demo options" demo_options)            # changed make variables remake what they touch
granjet_cli_test("faults" faults)          # SIGTERM/SIGINT/SIGKILL during demrun, RLIMIT_FSIZE
granjet_cli_test("outputs" outputs)        # outputs naming inputs or each other, missing folders
granjet_cli_test("full disk" fulldisk)     # a full tmpfs under the checkpoint (root, else skipped)
granjet_cli_test("config" config)          # --config: unknown keys refused, records accepted back
granjet_cli_test("usage" usage)            # seeds, fitkin's domain and subcommands, plot scripts
granjet_cli_test("words" words)            # the tree speaks of the project alone (git checkout)
granjet_cli_test("h5md refs" h5md_refs)    # every object reference resolves in its own file
granjet_cli_test("unfinished inputs" unfinished)  # finished = 0 runs given to the analysis
granjet_cli_test("ranges" ranges)          # jetgen makes only what demrun accepts; psi0 counts
granjet_cli_test("drivers" drivers)        # golden and fuzz drivers fail when they run nothing
granjet_cli_test("targets" targets)        # wallgen --centre, X_built, scatter --direction, fitkin --x
granjet_cli_test("golden refs" golden_refs)  # golden.py compares references by target, strings by text
granjet_cli_test("h5dump" h5dump)          # h5dump reads every tool's output (skipped without it)
granjet_cli_test("paraview" paraview)      # ParaView reads the XDMF sidecar (skipped without pvbatch)
granjet_cli_test("slurm threads" slurm_threads)  # --threads follows SLURM_CPUS_PER_TASK unless given
granjet_cli_test("up to date" uptodate)    # a finished study: make -q all true; RUNNER on the heavy steps
granjet_cli_test("slurm" slurm)            # a one-machine Slurm cluster: srun --exact, one job per run, scancel
granjet_cli_test("slurm cost" slurm_cost)  # the estimate for make -j and for WORKERS=N workers
granjet_cli_test("laws" laws)              # --normal/--tangential: defaults as before, refusals, Hertz resume/threads/--config bitwise
granjet_cli_test("hertz lammps" hertz_lammps)  # a Hertz collision: e, t_c as LAMMPS gran/hertz/history (skipped without lmp)
granjet_cli_test("layers" layers)          # each folder of lib/ includes only the layers below it (ARCHITECTURE.md)

add_custom_target(golden-update
  COMMAND ${GRANJET_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/golden/golden.py update
          --bin ${CMAKE_BINARY_DIR}/bin --testdata ${CMAKE_SOURCE_DIR}/testdata
          --work ${CMAKE_BINARY_DIR}/golden-work
  DEPENDS jetgen wallgen
  COMMENT "Rerun the golden commands; write .new files and show differences (ACCEPT=1 to replace)")

# Seeded mutation fuzzing of every reader (tests/fuzz/fuzz_readers.py): exit 0 or 1 only, one
# line on failure, no output left behind (-DGRANJET_FUZZ_MUTANTS=N for more or fewer mutants).
set(GRANJET_FUZZ_MUTANTS 300 CACHE STRING "mutants of the fuzz test")
add_test(NAME "fuzz: readers" COMMAND ${GRANJET_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_readers.py
         --bin ${CMAKE_BINARY_DIR}/bin --work ${CMAKE_BINARY_DIR}/fuzz-work
         --mutants ${GRANJET_FUZZ_MUTANTS})
set_tests_properties("fuzz: readers" PROPERTIES LABELS fuzz)
