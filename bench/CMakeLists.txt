# grains_bench: times the engine's stepping alone from a prepared sheared state (see README.md).
add_executable(grains_bench ${CMAKE_CURRENT_SOURCE_DIR}/grains_bench.cpp)
target_link_libraries(grains_bench PRIVATE grains_engine)
