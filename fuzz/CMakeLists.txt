# Fuzz targets (docs/fuzzing.md). Each target's entry function (fuzz_TARGET.cpp) is built
# once, into
#   fuzz_replay_TARGET: a plain driver (replay_main.cpp) that runs every file of the target's
#     seed corpus (corpus/TARGET/) and its regression inputs (regressions/TARGET/), registered
#     with ctest in every build (any compiler, with or without sanitizers);
#   fuzz_TARGET: the libFuzzer program, with EYERAY_FUZZ=ON (clang; the libraries are then
#     instrumented for it, see the top CMakeLists.txt).
set(EYERAY_FUZZ_TARGETS scene dataset sequence mesh png exr)

foreach(target ${EYERAY_FUZZ_TARGETS})
  add_library(fuzz_entry_${target} OBJECT fuzz_${target}.cpp)
  target_link_libraries(fuzz_entry_${target} PUBLIC eyeray)

  add_executable(fuzz_replay_${target} replay_main.cpp)
  target_link_libraries(fuzz_replay_${target} PRIVATE fuzz_entry_${target})
  add_test(NAME Fuzz.Replay.${target}
           COMMAND fuzz_replay_${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target}
                   ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
  set_tests_properties(Fuzz.Replay.${target} PROPERTIES LABELS fuzz-replay)

  if(EYERAY_FUZZ)
    add_executable(fuzz_${target})
    target_link_libraries(fuzz_${target} PRIVATE fuzz_entry_${target})
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
