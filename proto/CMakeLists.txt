# protoc custom command -> proto library (as gRPC's route_guide example).
set(AEROPILOT_PROTOS
  ${CMAKE_CURRENT_SOURCE_DIR}/aeropilot/v1/env.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/aeropilot/v1/eval.proto)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${gen_dir})
get_target_property(grpc_cpp_plugin gRPC::grpc_cpp_plugin LOCATION)

set(gen_srcs)
foreach(proto ${AEROPILOT_PROTOS})
  get_filename_component(name ${proto} NAME_WE)
  set(base ${gen_dir}/aeropilot/v1/${name})
  add_custom_command(
    OUTPUT ${base}.pb.cc ${base}.pb.h ${base}.grpc.pb.cc ${base}.grpc.pb.h
    COMMAND protobuf::protoc
    ARGS --grpc_out=${gen_dir} --cpp_out=${gen_dir}
         -I ${CMAKE_CURRENT_SOURCE_DIR}
         --plugin=protoc-gen-grpc=${grpc_cpp_plugin}
         ${proto}
    DEPENDS ${proto}
    COMMENT "protoc ${name}.proto")
  list(APPEND gen_srcs ${base}.pb.cc ${base}.grpc.pb.cc)
endforeach()

add_library(aeropilot_proto ${gen_srcs})
target_include_directories(aeropilot_proto PUBLIC ${gen_dir})
target_link_libraries(aeropilot_proto PUBLIC gRPC::grpc++ protobuf::libprotobuf)
target_compile_options(aeropilot_proto PRIVATE -w)
