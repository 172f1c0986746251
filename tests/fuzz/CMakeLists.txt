# One fuzz target per reader (tests/fuzz/<reader>.cpp defines fuzz_one; docs/formats.md, "Fuzzing"). Every build
# registers its deterministic replay (fuzz_replay_<reader>: the seeds, a fixed number of mutations, label fuzz) in
# ctest; FUNCO_FUZZ=ON (clang, `make fuzz`) also builds the libFuzzer executable fuzz_<reader>.
set(fuzz_dir ${CMAKE_CURRENT_SOURCE_DIR})
# Inputs per replay: a few seconds each in the Release build, well under a minute under the sanitizers.
set(replay_inputs 4000)
file(GLOB regress_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${fuzz_dir}/regress/*)

add_library(funco_fuzz_scratch STATIC scratch.cpp)
target_link_libraries(funco_fuzz_scratch PUBLIC funco_core)

# funco_fuzz_target(reader SEEDS dir [SOURCES extra.cpp...] LINKS libs...): the seeds must all be accepted;
# tests/fuzz/regress/<reader> (inputs that once crashed the reader) must not crash it.
function(funco_fuzz_target name)
  cmake_parse_arguments(F "" "SEEDS" "SOURCES;LINKS" ${ARGN})
  set(inputs --valid ${F_SEEDS})
  if(${fuzz_dir}/regress/${name} IN_LIST regress_dirs)
    list(APPEND inputs ${fuzz_dir}/regress/${name})
  endif()
  add_executable(fuzz_replay_${name} ${name}.cpp replay.cpp ${F_SOURCES})
  target_link_libraries(fuzz_replay_${name} PRIVATE funco_fuzz_scratch ${F_LINKS})
  add_test(NAME fuzz.${name} COMMAND fuzz_replay_${name} --inputs ${replay_inputs} ${inputs})
  # Leaks are findings here (in a sanitizer build): the readers keep nothing to exit. The unit tests run without
  # leak detection (make test-asan: OpenBLAS, OpenMP and Open MPI do).
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 300 ENVIRONMENT
                       "FUNCO_TEST_TMP=${CMAKE_BINARY_DIR}/test_tmp;ASAN_OPTIONS=halt_on_error=1:abort_on_error=1:detect_leaks=1")
  if(FUNCO_FUZZ)
    add_executable(fuzz_${name} ${name}.cpp libfuzzer_main.cpp ${F_SOURCES})
    target_link_libraries(fuzz_${name} PRIVATE funco_fuzz_scratch ${F_LINKS})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
endfunction()

set(corpus ${fuzz_dir}/corpus)
funco_fuzz_target(csv SEEDS ${corpus}/csv LINKS funco_data)
funco_fuzz_target(jsonl SEEDS ${corpus}/jsonl LINKS funco_data)
funco_fuzz_target(fgs SEEDS ${corpus}/fgs LINKS funco_data)
funco_fuzz_target(pt SEEDS ${corpus}/pt LINKS funco_data)
funco_fuzz_target(checkpoint SEEDS ${corpus}/checkpoint LINKS funco_nn)
# The annotation reader and the part schema alone, not all of funco_hand (meshes, rendering), so the clang build
# stays small.
funco_fuzz_target(annotation SEEDS ${CMAKE_SOURCE_DIR}/datasets/annotations
                  SOURCES ${CMAKE_SOURCE_DIR}/datasets/hand/annotation.cpp ${CMAKE_SOURCE_DIR}/models/hand/part_schema.cpp
                  LINKS funco_core yaml-cpp)
funco_fuzz_target(manifest SEEDS ${corpus}/manifest LINKS funco_core)

# Rewrites the seed corpus (fuzz_seeds tests/fuzz/corpus) after a format change.
add_executable(fuzz_seeds seeds.cpp)
target_link_libraries(fuzz_seeds PRIVATE funco_data funco_nn)
