# pmon::proto — the protobuf messages (no services). A shared library so that the host and every
# plugin see one copy of the descriptors.
set(PMON_PROTO_MESSAGES
  pmon/v1/signal.proto
  pmon/v1/task.proto
  pmon/v1/dataset.proto
  pmon/v1/config.proto)

set(PMON_PROTO_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(PMON_PROTO_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${PMON_PROTO_GEN_DIR})

# pmon_generate_proto(OUT_SRCS OUT_HDRS GRPC proto...)
function(pmon_generate_proto out_srcs out_hdrs with_grpc)
  set(srcs)
  set(hdrs)
  foreach(p ${ARGN})
    get_filename_component(stem ${p} NAME_WE)
    get_filename_component(dir ${p} DIRECTORY)
    set(base ${PMON_PROTO_GEN_DIR}/${dir}/${stem})
    set(outputs ${base}.pb.cc ${base}.pb.h)
    set(plugin_args)
    if(with_grpc)
      list(APPEND outputs ${base}.grpc.pb.cc ${base}.grpc.pb.h)
      set(plugin_args --grpc_out=${PMON_PROTO_GEN_DIR}
          --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>)
    endif()
    add_custom_command(
      OUTPUT ${outputs}
      COMMAND protobuf::protoc --proto_path=${PMON_PROTO_SOURCE_DIR}
              --cpp_out=${PMON_PROTO_GEN_DIR} ${plugin_args} ${PMON_PROTO_SOURCE_DIR}/${p}
      DEPENDS ${PMON_PROTO_SOURCE_DIR}/${p}
      COMMENT "protoc ${p}")
    list(APPEND srcs ${base}.pb.cc)
    list(APPEND hdrs ${base}.pb.h)
    if(with_grpc)
      list(APPEND srcs ${base}.grpc.pb.cc)
      list(APPEND hdrs ${base}.grpc.pb.h)
    endif()
  endforeach()
  set(${out_srcs} ${srcs} PARENT_SCOPE)
  set(${out_hdrs} ${hdrs} PARENT_SCOPE)
endfunction()

pmon_generate_proto(msg_srcs msg_hdrs FALSE ${PMON_PROTO_MESSAGES})
add_library(pmon_proto SHARED ${msg_srcs} ${msg_hdrs})
add_library(pmon::proto ALIAS pmon_proto)
target_include_directories(pmon_proto PUBLIC $<BUILD_INTERFACE:${PMON_PROTO_GEN_DIR}>)
target_link_libraries(pmon_proto PUBLIC protobuf::libprotobuf)

# Each service API is its own library, pmon::grpc_<name>, generated when its file exists:
# proto/pmon/v1/<name>.proto. Servers and clients link the one they speak.
foreach(svc monitor scorbot controller)
  if(EXISTS ${PMON_PROTO_SOURCE_DIR}/pmon/v1/${svc}.proto)
    pmon_generate_proto(svc_srcs svc_hdrs TRUE pmon/v1/${svc}.proto)
    add_library(pmon_grpc_${svc} SHARED ${svc_srcs} ${svc_hdrs})
    add_library(pmon::grpc_${svc} ALIAS pmon_grpc_${svc})
    target_link_libraries(pmon_grpc_${svc} PUBLIC pmon::proto gRPC::grpc++)
  endif()
endforeach()
