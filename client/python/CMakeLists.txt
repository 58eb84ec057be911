# Python client: generates the protobuf/gRPC stubs of every proto/aeropilot/v1
# .proto into client/python/aeropilot/_proto/ (git-ignored) with the system
# protoc and grpc_python_plugin, through the same script a user runs by hand.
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
