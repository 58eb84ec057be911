include(GoogleTest)

# aeropilot_test(<name> SOURCES <files...> LIBS <targets...>): a GoogleTest
# binary whose tests ctest discovers, labelled with the folder it is in.
function(aeropilot_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    AEROPILOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    AEROPILOT_BINARY_DIR="${CMAKE_BINARY_DIR}")
  # Labelled by folder (sim, env, eval, trainer, ...): ctest -L trainer.
  get_filename_component(label ${CMAKE_CURRENT_SOURCE_DIR} NAME)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${label})
endfunction()

# Reference trajectories from the independent implementation, committed with
# their README under tests/data/reference (the repository stands alone).
set(AEROPILOT_REFERENCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data/reference"
    CACHE PATH "Directory holding cases.json and the reference CSVs")

foreach(dir architecture sim protocol nn env dm_env_rpc eval trainer tools python hardening hostile deploy metrics)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
