# Python client.
#
# 1. The project's Python: AEROPILOT_PYTHON, the venv tools/install_deps.sh
#    makes at <repo>/.venv (PyPI's grpcio, protobuf, numpy, gymnasium, the test
#    extras). The target aeropilot_python_package reinstalls client/python into
#    it whenever a file of the package or a .proto changes, so the installed
#    package (whose stubs setup.py generates at install time) is never stale;
#    the pytest suite (tests/python) runs that install.
# 2. The source tree's own stubs (target aeropilot_python_stubs): generated
#    into client/python/aeropilot/_proto/ (git-ignored) with the system protoc
#    and grpc_python_plugin, for running the package from the source tree on
#    PYTHONPATH with Debian's python3 (the aeropilot-eval wrapper does).
# (AEROPILOT_PYTHON is defined once, in the root CMakeLists.txt.)

find_program(AEROPILOT_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)

file(GLOB aeropilot_python_protos CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/proto/aeropilot/v1/*.proto)
set(stub_dir ${CMAKE_CURRENT_SOURCE_DIR}/aeropilot/_proto/aeropilot/v1)
set(stub_outputs)
foreach(proto ${aeropilot_python_protos})
  get_filename_component(name ${proto} NAME_WE)
  list(APPEND stub_outputs ${stub_dir}/${name}_pb2.py ${stub_dir}/${name}_pb2_grpc.py)
endforeach()

add_custom_command(
  OUTPUT ${stub_outputs}
  COMMAND ${CMAKE_COMMAND} -E env
          PROTOC=$<TARGET_FILE:protobuf::protoc>
          GRPC_PYTHON_PLUGIN=${AEROPILOT_GRPC_PYTHON_PLUGIN}
          PROTO_DIR=${PROJECT_SOURCE_DIR}/proto
          sh ${CMAKE_CURRENT_SOURCE_DIR}/generate_stubs.sh
  DEPENDS ${aeropilot_python_protos} ${CMAKE_CURRENT_SOURCE_DIR}/generate_stubs.sh
  COMMENT "Python stubs for ${aeropilot_python_protos}")
add_custom_target(aeropilot_python_stubs ALL DEPENDS ${stub_outputs})

file(GLOB_RECURSE aeropilot_python_sources CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/aeropilot/*.py)
list(FILTER aeropilot_python_sources EXCLUDE REGEX "/_proto/")
set(package_stamp ${CMAKE_CURRENT_BINARY_DIR}/aeropilot_python_package.stamp)
add_custom_command(
  OUTPUT ${package_stamp}
  COMMAND ${AEROPILOT_PYTHON} -m pip install --quiet --disable-pip-version-check
          --no-deps --no-build-isolation ${CMAKE_CURRENT_SOURCE_DIR}
  COMMAND ${CMAKE_COMMAND} -E touch ${package_stamp}
  DEPENDS ${aeropilot_python_sources} ${aeropilot_python_protos}
          ${CMAKE_CURRENT_SOURCE_DIR}/setup.py ${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml
  COMMENT "Installing client/python into ${AEROPILOT_PYTHON}")
if(EXISTS ${AEROPILOT_PYTHON})
  add_custom_target(aeropilot_python_package ALL DEPENDS ${package_stamp})
else()
  message(STATUS "aeropilot: ${AEROPILOT_PYTHON} not found (bash tools/install_deps.sh makes "
                 "it); the Python tests need it")
  add_custom_target(aeropilot_python_package DEPENDS ${package_stamp})
endif()
