# libFuzzer targets (AEROPILOT_BUILD_FUZZ=ON, clang only; tools/ci/fuzz.sh
# builds and runs them). The code under test is instrumented by the
# -fsanitize=fuzzer-no-link,address,undefined flags fuzz.sh passes to every
# target; the fuzzer binaries add the libFuzzer main.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "AEROPILOT_BUILD_FUZZ needs clang (libFuzzer): "
                      "configure with -DCMAKE_CXX_COMPILER=clang++ (see tools/ci/fuzz.sh)")
endif()

function(aeropilot_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE ${F_LIBS})
endfunction()

aeropilot_fuzzer(episode_fuzzer SOURCES episode_fuzzer.cc LIBS aeropilot_sim)
if(TARGET aeropilot_env)
  aeropilot_fuzzer(env_request_fuzzer SOURCES env_request_fuzzer.cc LIBS aeropilot_env)
endif()
aeropilot_fuzzer(checkpoint_fuzzer SOURCES checkpoint_fuzzer.cc LIBS aeropilot_nn)
