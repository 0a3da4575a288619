# grains_bench: times the engine's stepping alone from a prepared sheared state (see README.md).
add_executable(grains_bench ${CMAKE_CURRENT_SOURCE_DIR}/grains_bench.cpp)
target_link_libraries(grains_bench PRIVATE grains_engine)
# host_sync: what two threads cost each other on this host (cache-line round trip, fork/join, barrier).
find_package(Threads REQUIRED)
add_executable(host_sync ${CMAKE_CURRENT_SOURCE_DIR}/host_sync.cpp)
target_link_libraries(host_sync PRIVATE OpenMP::OpenMP_CXX Threads::Threads)
