# The library graph of docs/architecture.md, checked on the sources: a file
# that includes across a forbidden edge fails the build's tests.
add_test(NAME architecture.include_layering
  COMMAND ${AEROPILOT_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/include_layering_test.py
          ${PROJECT_SOURCE_DIR})
set_tests_properties(architecture.include_layering PROPERTIES LABELS architecture)
