cmake_minimum_required(VERSION 3.20)
project(granjet VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(GRANJET_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(GRANJET_NATIVE "Optimise for the build machine (-march=native)" OFF)
option(GRANJET_AVX "Use AVX2 (VEX-encoded) instructions when the build machine has them" ON)
option(GRANJET_AVX512 "With GRANJET_AVX: eight contacts and links at once in AVX-512 when the build machine has it" ON)
option(GRANJET_LTO "Link-time optimisation and -fno-trapping-math for the Release build" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(fmt REQUIRED)
find_package(CLI11 QUIET CONFIG)
find_package(OpenMP)
find_package(Threads REQUIRED)
find_path(CLI11_INCLUDE CLI/CLI.hpp REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow)
# -mavx2: the same IEEE operations as SSE2, in three-operand VEX encoding (fewer register copies,
# so a faster force pass and integration: docs/PERFORMANCE.md, "The pair list"), and the
# contact loop's 3-vectors in one register each (dem/vec4.hpp, which needs AVX2's permutes); no
# FMA, so results are bitwise those of the plain x86-64 build. Only where the build machine runs
# AVX2 (the binaries then need it); -ffp-contract=off says so, should a later flag bring FMA in.
if(GRANJET_NATIVE)
  add_compile_options(-march=native)
elseif(GRANJET_AVX AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  try_run(GRANJET_AVX_RUNS GRANJET_AVX_COMPILES ${CMAKE_BINARY_DIR}/avx-check
          ${CMAKE_SOURCE_DIR}/cmake/avx_check.cpp COMPILE_DEFINITIONS -mavx2)
  if(GRANJET_AVX_COMPILES AND GRANJET_AVX_RUNS EQUAL 0)
    add_compile_options(-mavx2 -ffp-contract=off)
    message(STATUS "granjet: building with -mavx2 (GRANJET_AVX=OFF for plain x86-64)")
    # GRANJET_AVX512: the contact law on eight contacts at once, one 512-bit register per
    # component (dem/contact4.hpp), and the wall's links likewise (dem/kernels.hpp), the same
    # IEEE operations lane by lane, so the same bits. Only the files that compile the engine and
    # the links (lib/dem/laws.cpp, wall_forces.cpp) and their test (tests/CMakeLists.txt) are
    # built so, so that Eigen's reductions elsewhere keep their four lanes and their order of
    # additions; -mfma only because Eigen asks for it beside -mavx512f (-ffp-contract=off keeps
    # products and sums apart). Only where the build machine runs AVX-512F (the binaries then
    # need it).
    if(GRANJET_AVX512)
      try_run(GRANJET_AVX512_RUNS GRANJET_AVX512_COMPILES ${CMAKE_BINARY_DIR}/avx512-check
              ${CMAKE_SOURCE_DIR}/cmake/avx512_check.cpp COMPILE_DEFINITIONS -mavx512f -mfma)
      if(GRANJET_AVX512_COMPILES AND GRANJET_AVX512_RUNS EQUAL 0)
        set(GRANJET_AVX512_FLAGS -mavx512f -mfma)
        set_source_files_properties(lib/dem/laws.cpp lib/dem/wall_forces.cpp PROPERTIES
                                    COMPILE_OPTIONS "${GRANJET_AVX512_FLAGS}")
        message(STATUS "granjet: the contact law on eight lanes, -mavx512f (GRANJET_AVX512=OFF for four)")
      endif()
    endif()
  else()
    message(STATUS "granjet: this machine has no AVX2: plain x86-64 build")
  endif()
endif()
# GRANJET_LTO: link-time optimisation, which inlines across files, and -fno-trapping-math (no
# code relies on floating-point traps, so GCC may compute an operation whose result a branch
# discards). Every operation keeps its IEEE result, so the bits stay the same. Off by default:
# one thread runs a little faster, but with a busy core two threads then gain less against one
# (docs/PERFORMANCE.md, "Link-time optimisation").
if(GRANJET_LTO)
  add_compile_options(-fno-trapping-math)
  include(CheckIPOSupported)
  check_ipo_supported(RESULT GRANJET_IPO_OK OUTPUT GRANJET_IPO_WHY LANGUAGES CXX)
  if(GRANJET_IPO_OK)
    set(CMAKE_INTERPROCEDURAL_OPTIMIZATION_RELEASE ON)
  else()
    message(STATUS "granjet: no link-time optimisation here: ${GRANJET_IPO_WHY}")
  endif()
endif()
if(GRANJET_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Version and git revision, stamped into every output file (/h5md/creator): written at configure
# time and brought up to date at every build (cmake/version.cmake).
set(GRANJET_VERSION_HPP ${CMAKE_BINARY_DIR}/generated/granjet/version.hpp)
set(GRANJET_VERSION_ARGS -DSRC=${CMAKE_SOURCE_DIR} -DIN=${CMAKE_SOURCE_DIR}/lib/core/version.hpp.in
    -DOUT=${GRANJET_VERSION_HPP} -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake)
execute_process(COMMAND ${CMAKE_COMMAND} ${GRANJET_VERSION_ARGS})
add_custom_target(granjet_version ALL COMMAND ${CMAKE_COMMAND} ${GRANJET_VERSION_ARGS}
                  BYPRODUCTS ${GRANJET_VERSION_HPP} VERBATIM)

# The libraries: one per folder of lib/, each linked only to the layers below it, so that the
# layers form a DAG (ARCHITECTURE.md, "Layers"; tests/cli/layers.sh checks every #include
# against the same table):
#   core <- io <- {scene, analysis, theory, dem}; {dem, scene} <- run; all of them <- cli <- tools
# Every library sees lib/ (headers are named by folder, "dem/simulation.hpp").
function(granjet_layer name)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/lib/${name}/*.cpp)
  add_library(granjet_${name} STATIC ${srcs})
  target_link_libraries(granjet_${name} PUBLIC ${ARGN})
endfunction()
granjet_layer(core Eigen3::Eigen fmt::fmt Threads::Threads)
target_include_directories(granjet_core PUBLIC ${CMAKE_SOURCE_DIR}/lib ${CMAKE_BINARY_DIR}/generated)
if(OpenMP_CXX_FOUND)
  target_link_libraries(granjet_core PUBLIC OpenMP::OpenMP_CXX)
endif()
granjet_layer(io granjet_core ${HDF5_C_LIBRARIES})
target_include_directories(granjet_io SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
add_dependencies(granjet_io granjet_version)
foreach(layer scene analysis theory dem)
  granjet_layer(${layer} granjet_io)
endforeach()
granjet_layer(run granjet_dem granjet_scene)
granjet_layer(cli granjet_run granjet_analysis granjet_theory)
target_include_directories(granjet_cli PUBLIC ${CLI11_INCLUDE})
add_dependencies(granjet_cli granjet_version)
# The build checks the includes against the same table first (tests/cli/layers.sh --check), so
# that an include against the grain stops it before any library compiles.
file(GLOB_RECURSE GRANJET_LAYER_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/lib/*.hpp
     ${CMAKE_SOURCE_DIR}/lib/*.cpp ${CMAKE_SOURCE_DIR}/lib/*.in ${CMAKE_SOURCE_DIR}/tools/*.cpp)
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/layers.stamp
  COMMAND bash ${CMAKE_SOURCE_DIR}/tests/cli/layers.sh --check ${CMAKE_SOURCE_DIR}
  COMMAND ${CMAKE_COMMAND} -E touch ${CMAKE_BINARY_DIR}/layers.stamp
  DEPENDS ${GRANJET_LAYER_FILES} ${CMAKE_SOURCE_DIR}/tests/cli/layers.sh
  COMMENT "Checking the includes of lib/ and tools/ against the layers" VERBATIM)
add_custom_target(granjet_layers DEPENDS ${CMAKE_BINARY_DIR}/layers.stamp)
foreach(layer core io scene analysis theory dem run cli)
  add_dependencies(granjet_${layer} granjet_layers)
endforeach()
# All of them, for the tools and the tests.
add_library(granjet INTERFACE)
target_link_libraries(granjet INTERFACE granjet_cli)

# The tools: one thin main per file in tools/.
file(GLOB GRANJET_TOOLS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tools/*.cpp)
foreach(src ${GRANJET_TOOLS})
  get_filename_component(tool ${src} NAME_WE)
  add_executable(${tool} ${src})
  target_link_libraries(${tool} PRIVATE granjet)
  set_target_properties(${tool} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  install(TARGETS ${tool} RUNTIME DESTINATION bin)
endforeach()

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
