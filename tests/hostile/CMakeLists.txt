# Hostile and heavy clients (issue 13): one ctest entry per *_test.py file.
# Each file starts the servers it attacks itself, inside a memory limit like the
# manifests' (conftest.py: a memory cgroup made by the test, else RLIMIT_AS),
# and checks afterwards that they still serve other clients. Run serially:
# they load the machine on purpose.
file(GLOB hostile_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.py)
foreach(test_file ${hostile_tests})
  get_filename_component(name ${test_file} NAME_WE)
  add_test(NAME hostile_${name}
           COMMAND ${AEROPILOT_PYTHON} -m pytest -q -rs -p no:cacheprovider ${test_file}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(hostile_${name} PROPERTIES
    TIMEOUT 300
    RUN_SERIAL TRUE
    LABELS hostile
    ENVIRONMENT "AEROPILOT_BIN_DIR=${CMAKE_BINARY_DIR}/bin"
    FAIL_REGULAR_EXPRESSION "not built")
endforeach()
