# Fuzzing (issue 15, docs/fuzzing.md): libFuzzer targets of the node, the SLCAN codec and the
# mission/scenario JSON parsers, their seed corpora and the regression inputs of fixed findings.
#
# Two kinds of tests:
#   fuzz.<target>         libFuzzer for MARV_FUZZ_SECONDS (default 30; the environment variable
#                         of the same name overrides it when the test runs), seeded with
#                         corpus/<target>/ and regressions/<target>/ (label "fuzz"). Only with a
#                         clang that links -fsanitize=fuzzer (MARV_FUZZ); otherwise skipped at
#                         configure time with a message.
#   fuzz.<target>_replay  every regression input and seed once, through a plain main()
#                         (replay_main.c, no libFuzzer; ASan + UBSan where the compiler has
#                         them): any compiler, so a fixed finding stays fixed in the gcc build
#                         too (label "fuzz-replay").
#
# Part of the marv build (the top-level CMakeLists.txt adds it), or a project of its own, which
# is what `tools/marv test` builds with clang next to the default tree:
#   cmake -S tests/fuzz -B build/fuzz-clang -G Ninja -DCMAKE_C_COMPILER=clang
#   cmake --build build/fuzz-clang && ctest --test-dir build/fuzz-clang -L fuzz
# The code under test is compiled here again, from its sources, with the sanitizers and the
# fuzzer's coverage instrumentation (the tree's own marv_core stays as it is).
cmake_minimum_required(VERSION 3.20)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(marv_fuzz LANGUAGES C)
  enable_testing()
  option(MARV_WERROR "Treat warnings as errors" ON)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
  endif()
endif()

get_filename_component(MARV_FUZZ_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
if(NOT COMMAND marv_strict_warnings)
  list(APPEND CMAKE_MODULE_PATH ${MARV_FUZZ_ROOT}/cmake)
  include(MarvWarnings)
endif()

include(CheckCSourceCompiles)

set(MARV_FUZZ_SECONDS 30 CACHE STRING
    "seconds each fuzz.<target> test fuzzes (env MARV_FUZZ_SECONDS overrides it at run time)")
# UBSan's default set holds the C99 checks that matter here: signed-integer-overflow, shift,
# float-cast-overflow, integer-divide-by-zero (plus bounds, null, alignment, ...); a float
# division by zero is added (IEEE gives inf, but no code here means to make one). The
# unsigned-overflow and implicit-conversion checks are left out: the code relies on modular
# unsigned arithmetic and explicit narrowing casts, as C99 defines them.
set(MARV_FUZZ_SANITIZERS "address,undefined,float-divide-by-zero" CACHE STRING
    "-fsanitize= list of the fuzz and replay builds")
set(_san -fsanitize=${MARV_FUZZ_SANITIZERS} -fno-sanitize-recover=all -fno-omit-frame-pointer)

# --- can this compiler fuzz? (libFuzzer: clang with its runtime, libclang-rt-14-dev on Debian)
set(_fuzz_probe "#include <stddef.h>\n#include <stdint.h>\nint LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) { return (n > 0u && d[0] == 1u) ? 1 : 0; }\n")
set(MARV_FUZZ_SKIP_REASON "" CACHE INTERNAL "why the fuzz targets are not built")
if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
  set(_fuzz_default OFF)
  set(MARV_FUZZ_SKIP_REASON "the C compiler is ${CMAKE_C_COMPILER_ID}, libFuzzer needs clang (configure a tree with -DCMAKE_C_COMPILER=clang)" CACHE INTERNAL "")
else()
  set(CMAKE_REQUIRED_FLAGS "-fsanitize=fuzzer,${MARV_FUZZ_SANITIZERS}")
  set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=fuzzer,${MARV_FUZZ_SANITIZERS}")
  check_c_source_compiles("${_fuzz_probe}" MARV_HAVE_LIBFUZZER)
  unset(CMAKE_REQUIRED_FLAGS)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
  if(MARV_HAVE_LIBFUZZER)
    set(_fuzz_default ON)
  else()
    set(_fuzz_default OFF)
    set(MARV_FUZZ_SKIP_REASON "${CMAKE_C_COMPILER} cannot link -fsanitize=fuzzer,${MARV_FUZZ_SANITIZERS} (Debian: apt-get install clang libclang-rt-14-dev)" CACHE INTERNAL "")
  endif()
endif()
option(MARV_FUZZ "libFuzzer targets and their fuzz.<target> tests (tests/fuzz)" ${_fuzz_default})
if(MARV_FUZZ AND NOT _fuzz_default)
  message(STATUS "MARV_FUZZ is ON, but ${MARV_FUZZ_SKIP_REASON}: fuzz targets skipped")
  set(MARV_FUZZ_ACTIVE OFF CACHE INTERNAL "")
elseif(MARV_FUZZ)
  message(STATUS "Fuzz targets (tests/fuzz): fuzz_node, fuzz_slcan, fuzz_mission, "
                 "${MARV_FUZZ_SECONDS} s each (ctest -L fuzz)")
  set(MARV_FUZZ_SKIP_REASON "" CACHE INTERNAL "")
  set(MARV_FUZZ_ACTIVE ON CACHE INTERNAL "")
else()
  if(MARV_FUZZ_SKIP_REASON STREQUAL "")
    set(MARV_FUZZ_SKIP_REASON "MARV_FUZZ is OFF" CACHE INTERNAL "")
  endif()
  message(STATUS "Fuzz targets skipped: ${MARV_FUZZ_SKIP_REASON}; the regression replays "
                 "(fuzz.*_replay) are built")
  set(MARV_FUZZ_ACTIVE OFF CACHE INTERNAL "")
endif()

# --- can this compiler sanitize the replays?
set(CMAKE_REQUIRED_FLAGS "${_san}")
string(REPLACE ";" " " CMAKE_REQUIRED_FLAGS "${CMAKE_REQUIRED_FLAGS}")
set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=${MARV_FUZZ_SANITIZERS}")
check_c_source_compiles("int main(void) { return 0; }" MARV_FUZZ_REPLAY_SANITIZE)
unset(CMAKE_REQUIRED_FLAGS)
unset(CMAKE_REQUIRED_LINK_OPTIONS)

# --- the sources under test
set(_fw ${MARV_FUZZ_ROOT}/firmware)
file(GLOB _core_sources CONFIGURE_DEPENDS ${_fw}/src/*.c)
# the mission loader: every source of firmware/mission/src but its generator program
file(GLOB _mission_sources CONFIGURE_DEPENDS ${_fw}/mission/src/*.c)
list(FILTER _mission_sources EXCLUDE REGEX "_main\\.c$")
# the simulator (marv_sim: the scenario parser, plant, sensors, ...; marv_sim_batch: the
# lockstep runs): sim_host/src without its programs and the parts that need LCM or a bus
file(GLOB _sim_sources CONFIGURE_DEPENDS ${MARV_FUZZ_ROOT}/sim_host/src/*.c)
list(FILTER _sim_sources EXCLUDE REGEX "(_main|/lcmlog|/live)\\.c$")

# Libraries of one instrumentation variant: <variant>_core (the firmware core, its strict
# warnings) and <variant>_mission (mission loader + scenario parser, host warnings).
function(marv_fuzz_libraries variant)
  cmake_parse_arguments(A "" "" "COMPILE;LINK" ${ARGN})
  add_library(marv_${variant}_core STATIC ${_core_sources})
  target_include_directories(marv_${variant}_core PUBLIC ${_fw}/include)
  set_target_properties(marv_${variant}_core PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                                                        C_EXTENSIONS OFF)
  marv_strict_warnings(marv_${variant}_core)
  target_compile_definitions(marv_${variant}_core PRIVATE MARV_BEST_ABLATION=1)
  target_compile_options(marv_${variant}_core PRIVATE ${A_COMPILE})
  target_link_options(marv_${variant}_core INTERFACE ${A_LINK})
  target_link_libraries(marv_${variant}_core PUBLIC m)

  add_library(marv_${variant}_mission STATIC ${_mission_sources} ${_sim_sources})
  target_include_directories(marv_${variant}_mission PUBLIC ${_fw}/mission/include
                                                             ${MARV_FUZZ_ROOT}/sim_host/include)
  set_target_properties(marv_${variant}_mission PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                                                           C_EXTENSIONS OFF)
  marv_host_warnings(marv_${variant}_mission)
  target_compile_options(marv_${variant}_mission PRIVATE -Wconversion ${A_COMPILE})
  target_link_libraries(marv_${variant}_mission PUBLIC marv_${variant}_core)
endfunction()

function(marv_fuzz_harness_flags target)
  set_target_properties(${target} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                                             C_EXTENSIONS OFF)
  marv_host_warnings(${target})
  target_compile_options(${target} PRIVATE -Wconversion)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endfunction()

# target -> the library variant it needs, its -max_len and its dictionary (optional)
set(MARV_FUZZ_TARGETS node slcan mission)
set(_lib_node core)
set(_lib_slcan core)
set(_lib_mission mission)
set(_maxlen_node 8192)
set(_maxlen_slcan 4096)
set(_maxlen_mission 8192)
set(_dict_slcan ${CMAKE_CURRENT_SOURCE_DIR}/slcan.dict)
set(_dict_mission ${CMAKE_CURRENT_SOURCE_DIR}/mission.dict)

# --- replays (every compiler)
if(MARV_FUZZ_REPLAY_SANITIZE)
  set(_replay_compile ${_san} -g)
  if(CMAKE_C_COMPILER_ID STREQUAL "GNU")
    # gcc's -fsanitize=shift instrumentation makes -Wconversion report a sign change that is
    # not in the source ("(h.valid >> (i - 1)) & 1u" in marv_node.c, gcc 12): not an error here
    list(APPEND _replay_compile -Wno-sign-conversion)
  endif()
  marv_fuzz_libraries(fuzzreplay COMPILE ${_replay_compile} LINK -fsanitize=${MARV_FUZZ_SANITIZERS})
else()
  message(STATUS "fuzz replays: ${CMAKE_C_COMPILER_ID} has no -fsanitize=${MARV_FUZZ_SANITIZERS}, "
                 "the replays check the harnesses' invariants only")
  marv_fuzz_libraries(fuzzreplay)
endif()
foreach(t IN LISTS MARV_FUZZ_TARGETS)
  add_executable(fuzz_replay_${t} fuzz_${t}.c replay_main.c)
  marv_fuzz_harness_flags(fuzz_replay_${t})
  set_source_files_properties(replay_main.c PROPERTIES COMPILE_DEFINITIONS _DEFAULT_SOURCE)
  target_link_libraries(fuzz_replay_${t} PRIVATE marv_fuzzreplay_${_lib_${t}})
  if(MARV_FUZZ_REPLAY_SANITIZE)
    target_compile_options(fuzz_replay_${t} PRIVATE ${_san} -g)
  endif()
  # regressions/<target>/ may not exist yet (git keeps no empty folder): -o
  add_test(NAME fuzz.${t}_replay
           COMMAND fuzz_replay_${t} -o ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t}
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  set_tests_properties(fuzz.${t}_replay PROPERTIES LABELS "fuzz-replay" TIMEOUT 300
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
endforeach()

# The node corpus's generator (tests/fuzz/corpus/node is its output, see docs/fuzzing.md).
add_executable(fuzz_gen_node_corpus gen_node_corpus.c)
marv_fuzz_harness_flags(fuzz_gen_node_corpus)
target_link_libraries(fuzz_gen_node_corpus PRIVATE marv_fuzzreplay_core)
if(MARV_FUZZ_REPLAY_SANITIZE)
  target_compile_options(fuzz_gen_node_corpus PRIVATE ${_san} -g)
endif()

# --- libFuzzer targets (clang)
if(MARV_FUZZ_ACTIVE)
  marv_fuzz_libraries(fuzz COMPILE -fsanitize=fuzzer-no-link ${_san} -g -O1
                           LINK -fsanitize=fuzzer,${MARV_FUZZ_SANITIZERS})
  add_custom_target(fuzz_all)
  foreach(t IN LISTS MARV_FUZZ_TARGETS)
    add_executable(fuzz_${t} fuzz_${t}.c)
    marv_fuzz_harness_flags(fuzz_${t})
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer ${_san} -g -O1)
    target_link_libraries(fuzz_${t} PRIVATE marv_fuzz_${_lib_${t}})
    add_dependencies(fuzz_all fuzz_${t})
    set(_dict "")
    if(DEFINED _dict_${t})
      set(_dict ${_dict_${t}})
    endif()
    add_test(NAME fuzz.${t}
             COMMAND ${CMAKE_COMMAND}
                     -DNAME=${t} -DFUZZER=$<TARGET_FILE:fuzz_${t}>
                     -DSECONDS=${MARV_FUZZ_SECONDS} -DMAX_LEN=${_maxlen_${t}} -DDICT=${_dict}
                     -DWORK=${CMAKE_CURRENT_BINARY_DIR}/work/${t}
                     -DCORPUS=${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}
                     -DREGRESSIONS=${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.cmake)
    # libFuzzer ends the run itself (and -timeout catches a hanging input); the ctest limit
    # leaves room for MARV_FUZZ_SECONDS given at run time (up to an hour more)
    math(EXPR _timeout "${MARV_FUZZ_SECONDS} + 3900")
    set_tests_properties(fuzz.${t} PROPERTIES LABELS "fuzz" TIMEOUT ${_timeout})
  endforeach()
endif()
