# pmon_bench_stream: what the benches that drive a live pmon-monitor share (bench/stream_client.h:
# the recorded UCI stream and the server's files for it, a paced Monitor stream client, /proc
# readings). Used by monitor_load and soak.
if(TARGET pmon-monitor AND TARGET pmon_eval)
  add_library(pmon_bench_stream STATIC ${CMAKE_CURRENT_LIST_DIR}/stream_client.cc)
  add_library(pmon::bench_stream ALIAS pmon_bench_stream)
  target_include_directories(pmon_bench_stream PUBLIC ${CMAKE_CURRENT_LIST_DIR})
  target_link_libraries(pmon_bench_stream PUBLIC pmon::grpc_monitor pmon::framework pmon::eval
                        pmon::throwaway_ca
                        PRIVATE pmon::flags)
endif()
