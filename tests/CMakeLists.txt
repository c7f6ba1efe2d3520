find_package(Catch2 2 REQUIRED)
include(Catch)

# One Catch2 executable per test folder; ctest labels say what kind of test (and what cost) each is.
# stability-long (minutes) is left out of the default run: make -f Makefile.runs stability-long.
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

# The tools as a user runs them: exit codes, one-line errors, no output on failure.
add_test(NAME "cli: contract" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/contract.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-work ${GRANJET_PYTHON})
set_tests_properties("cli: contract" PROPERTIES LABELS cli)
add_test(NAME "cli: analysis contract" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/analysis_contract.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-analysis-work ${GRANJET_PYTHON})
set_tests_properties("cli: analysis contract" PROPERTIES LABELS cli)

add_custom_target(golden-update
  COMMAND ${GRANJET_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/golden/golden.py update
          --bin ${CMAKE_BINARY_DIR}/bin --testdata ${CMAKE_SOURCE_DIR}/testdata
          --work ${CMAKE_BINARY_DIR}/golden-work
  DEPENDS jetgen wallgen
  COMMENT "Rerun the golden commands; write .new files and show differences (ACCEPT=1 to replace)")

add_test(NAME "cli: demrun" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/demrun.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-demrun ${GRANJET_PYTHON})
set_tests_properties("cli: demrun" PROPERTIES LABELS cli)
add_test(NAME "cli: studies" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/studies.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-studies ${GRANJET_PYTHON})
set_tests_properties("cli: studies" PROPERTIES LABELS cli)

# Faults from outside: SIGTERM/SIGINT/SIGKILL during demrun, a full disk (RLIMIT_FSIZE).
add_test(NAME "cli: faults" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/faults.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-faults ${GRANJET_PYTHON})
set_tests_properties("cli: faults" PROPERTIES LABELS cli)

# Outputs that name an input or each other, missing folders, what a run would silently ignore.
add_test(NAME "cli: outputs" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/outputs.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-outputs ${GRANJET_PYTHON})
set_tests_properties("cli: outputs" PROPERTIES LABELS cli)
# A real full disk under the checkpoint alone (tmpfs; needs root, else counted as skipped).
add_test(NAME "cli: full disk" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/fulldisk.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-fulldisk ${GRANJET_PYTHON})
set_tests_properties("cli: full disk" PROPERTIES LABELS cli SKIP_RETURN_CODE 77)
# --config (unknown keys refused, records accepted back) and the usage a user meets first (seeds,
# fitkin's domain and subcommands, the plot scripts' failures).
add_test(NAME "cli: config" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/config.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-config ${GRANJET_PYTHON})
set_tests_properties("cli: config" PROPERTIES LABELS cli)
add_test(NAME "cli: usage" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/usage.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-usage ${GRANJET_PYTHON})
set_tests_properties("cli: usage" PROPERTIES LABELS cli)
# The tracked text files speak of the project alone (no work items, no first person singular,
# no paths outside the repository); skipped (77) outside a git checkout.
add_test(NAME "cli: words" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/words.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-words ${GRANJET_PYTHON})
set_tests_properties("cli: words" PROPERTIES LABELS cli SKIP_RETURN_CODE 77)
# Every object reference in every file the tools write resolves within that file (H5MD's
# particles_group of /connectivity names /particles/wall of the same file).
add_test(NAME "cli: h5md refs" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/h5md_refs.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-h5md-refs ${GRANJET_PYTHON})
set_tests_properties("cli: h5md refs" PROPERTIES LABELS cli)

# Interrupted runs (finished = 0) given to meshstats and scatter: a warning line each, outputs
# written, the count recorded in /parameters.
add_test(NAME "cli: unfinished inputs" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/unfinished.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-unfinished ${GRANJET_PYTHON})
set_tests_properties("cli: unfinished inputs" PROPERTIES LABELS cli)

# Ranges the tools agree on: jetgen makes only what demrun accepts (positions within 1e6 d), and
# scatter --help, fitkin psi0's refusal and its fit state one minimum count of points.
add_test(NAME "cli: ranges" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/ranges.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/cli-ranges ${GRANJET_PYTHON})
set_tests_properties("cli: ranges" PROPERTIES LABELS cli)

# Seeded mutation fuzzing of every reader (tests/fuzz/fuzz_readers.py): exit 0 or 1 only, one
# line on failure, no output left behind (-DGRANJET_FUZZ_MUTANTS=N for more or fewer mutants).
set(GRANJET_FUZZ_MUTANTS 300 CACHE STRING "mutants of the fuzz test")
add_test(NAME "fuzz: readers" COMMAND ${GRANJET_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_readers.py
         --bin ${CMAKE_BINARY_DIR}/bin --work ${CMAKE_BINARY_DIR}/fuzz-work
         --mutants ${GRANJET_FUZZ_MUTANTS})
set_tests_properties("fuzz: readers" PROPERTIES LABELS fuzz)
