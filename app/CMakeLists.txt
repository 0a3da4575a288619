add_executable(grains main.cpp cmd_run.cpp cmd_campaign.cpp cmd_analysis.cpp)
target_include_directories(grains PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(grains PRIVATE grains_engine grains_campaign grains_analysis CLI11::CLI11)
