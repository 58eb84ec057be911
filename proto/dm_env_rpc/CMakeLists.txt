# DeepMind's dm_env_rpc protocol, generated at build time from the installed
# dm-env-rpc package (its wheel ships no .proto, only the descriptors embedded
# in dm_env_rpc_pb2.py): ${AEROPILOT_PYTHON} writes the FileDescriptorSet of
# dm_env_rpc.proto and its imports, then Debian's protoc and grpc_cpp_plugin
# generate C++ from it (--descriptor_set_in) into aeropilot_dm_env_rpc_proto.
# Without dm-env-rpc in that Python the transport is skipped, not the build.

execute_process(
  COMMAND ${AEROPILOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/write_descriptor_set.py --sources
  OUTPUT_VARIABLE descriptor_sources
  ERROR_VARIABLE why
  RESULT_VARIABLE failed
  OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT failed EQUAL 0)
  string(STRIP "${why}" why)
  string(REGEX REPLACE ".*\n" "" why "${why}")  # the exception's last line
  if(why STREQUAL "")
    set(why "${failed}")  # e.g. no such interpreter
  endif()
  message(WARNING "dm_env_rpc transport: skipped (AEROPILOT_PYTHON=${AEROPILOT_PYTHON} cannot "
                 "read the dm-env-rpc package: ${why}; bash tools/install_deps.sh makes the venv)")
  return()
endif()
string(REPLACE "\n" ";" descriptor_sources "${descriptor_sources}")
message(STATUS "dm_env_rpc transport: protocol from ${descriptor_sources}")

set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(descriptor_set ${CMAKE_CURRENT_BINARY_DIR}/dm_env_rpc.pb)
set(base ${gen_dir}/dm_env_rpc/v1/dm_env_rpc)
set(status ${gen_dir}/google/rpc/status)
get_target_property(grpc_cpp_plugin gRPC::grpc_cpp_plugin LOCATION)
file(MAKE_DIRECTORY ${gen_dir})

add_custom_command(
  OUTPUT ${descriptor_set}
  COMMAND ${AEROPILOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/write_descriptor_set.py
          ${descriptor_set}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/write_descriptor_set.py ${descriptor_sources}
  COMMENT "dm_env_rpc descriptor set from the installed dm-env-rpc package")
add_custom_command(
  OUTPUT ${base}.pb.cc ${base}.pb.h ${base}.grpc.pb.cc ${base}.grpc.pb.h
         ${status}.pb.cc ${status}.pb.h
  COMMAND protobuf::protoc
  ARGS --descriptor_set_in=${descriptor_set} --cpp_out=${gen_dir}
       dm_env_rpc/v1/dm_env_rpc.proto google/rpc/status.proto
  COMMAND protobuf::protoc
  ARGS --descriptor_set_in=${descriptor_set} --grpc_out=${gen_dir}
       --plugin=protoc-gen-grpc=${grpc_cpp_plugin} dm_env_rpc/v1/dm_env_rpc.proto
  DEPENDS ${descriptor_set}
  COMMENT "protoc dm_env_rpc.proto, google/rpc/status.proto (from the descriptor set)")

# google/protobuf/any.proto, also imported, is libprotobuf's own.
add_library(aeropilot_dm_env_rpc_proto
  ${base}.pb.cc ${base}.grpc.pb.cc ${status}.pb.cc)
target_include_directories(aeropilot_dm_env_rpc_proto PUBLIC ${gen_dir})
target_link_libraries(aeropilot_dm_env_rpc_proto PUBLIC gRPC::grpc++ protobuf::libprotobuf)
target_compile_options(aeropilot_dm_env_rpc_proto PRIVATE -w)
