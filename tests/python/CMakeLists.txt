# The Python client's pytest suite, one ctest entry per *_test.py file, run
# with the project's Python (AEROPILOT_PYTHON, client/python/CMakeLists.txt:
# the venv of tools/install_deps.sh, with the package installed by the target
# aeropilot_python_package). Each file's run starts its own
# aeropilot-env-server from this build on a free loopback port.
file(GLOB python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.py)
# DeepMind's dm-env-rpc client refuses grpcio < 1.70 (the venv's is Debian's
# faster 1.51): its compliance suite imports PyPI's grpcio from the venv's
# side folder (tools/install_deps.sh).
get_filename_component(venv_bin ${AEROPILOT_PYTHON} DIRECTORY)
get_filename_component(venv_dir ${venv_bin} DIRECTORY)
foreach(test_file ${python_tests})
  get_filename_component(name ${test_file} NAME_WE)
  set(extra_env "")
  if(name STREQUAL "dm_env_rpc_test")
    set(extra_env ";PYTHONPATH=${venv_dir}/grpcio-pypi")
  endif()
  add_test(NAME python_${name}
           COMMAND ${AEROPILOT_PYTHON} -m pytest -q -rs -p no:cacheprovider ${test_file}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python_${name} PROPERTIES
    TIMEOUT 300
    LABELS python
    ENVIRONMENT "AEROPILOT_BIN_DIR=${CMAKE_BINARY_DIR}/bin;AEROPILOT_REFERENCE_DIR=${AEROPILOT_REFERENCE_DIR}${extra_env}"
    # A run skipped for a missing binary ("... not built", printed by -rs)
    # must not pass silently in ctest; other skips are shown with their reason.
    FAIL_REGULAR_EXPRESSION "not built")
endforeach()
