add_executable(grains main.cpp)
target_link_libraries(grains PRIVATE grains_engine CLI11::CLI11)
