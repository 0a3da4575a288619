find_package(GTest REQUIRED)
add_executable(grains_tests
  test_main.cpp
  test_contact_law.cpp
)
target_include_directories(grains_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(grains_tests PRIVATE grains_engine GTest::gtest)
include(GoogleTest)
gtest_discover_tests(grains_tests DISCOVERY_TIMEOUT 60)
