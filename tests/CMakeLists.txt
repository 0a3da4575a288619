find_package(GTest REQUIRED)
# Every tests/**/test_*.cpp is part of the suite.
file(GLOB_RECURSE GRAINS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(grains_tests test_main.cpp ${GRAINS_TEST_SOURCES})
target_include_directories(grains_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR})
target_link_libraries(grains_tests PRIVATE grains_engine GTest::gtest)
if(TARGET grains_campaign)
  target_link_libraries(grains_tests PRIVATE grains_campaign)
endif()
if(TARGET grains_analysis)
  target_link_libraries(grains_tests PRIVATE grains_analysis)
endif()
# Tests that drive the executable find it here.
target_compile_definitions(grains_tests PRIVATE GRAINS_EXE="$<TARGET_FILE:grains>"
                           GRAINS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(grains_tests grains)
include(GoogleTest)
gtest_discover_tests(grains_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
