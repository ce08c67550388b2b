# An out-of-tree monitor plugin built against an installed pmon:
#   cmake --install <pmon build> --prefix /opt/pmon
#   cmake -S examples/monitor_plugin -B /tmp/knn -DCMAKE_PREFIX_PATH=/opt/pmon && cmake --build /tmp/knn
#   pmon-monitor --plugin-dir /tmp/knn/plugins --plugin knn ...
cmake_minimum_required(VERSION 3.25)
project(pmon_knn_example LANGUAGES CXX)

find_package(pmon 0.1 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

pmon_add_monitor_plugin(knn OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/plugins knn_plugin.cc)
pmon_plugin_options(pmon_knn knn_options.proto)
target_link_libraries(pmon_knn PRIVATE nlohmann_json::nlohmann_json)
