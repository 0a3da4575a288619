cmake_minimum_required(VERSION 3.20)
project(grains VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Portable by default: the binary runs on any x86-64. GRAINS_NATIVE=ON tunes for the build machine.
option(GRAINS_NATIVE "Compile for the build machine's instruction set (-march=native)" OFF)
option(GRAINS_BUILD_TESTS "Build the GoogleTest suite" ON)

find_package(OpenMP REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3.9 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(valijson REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unknown-pragmas)
if(GRAINS_NATIVE)
  add_compile_options(-march=native)
endif()

# JSON Schemas are the single source of truth for input validation; embed them in the binary.
set(GRAINS_GENERATED ${CMAKE_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${GRAINS_GENERATED})
set(SCHEMA_FILES ${CMAKE_SOURCE_DIR}/schemas/scene.schema.json ${CMAKE_SOURCE_DIR}/schemas/campaign.schema.json)
add_custom_command(
  OUTPUT ${GRAINS_GENERATED}/embedded_schemas.hpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${GRAINS_GENERATED}/embedded_schemas.hpp
          -DINPUTS="${SCHEMA_FILES}" -P ${CMAKE_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${SCHEMA_FILES} ${CMAKE_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "Embedding JSON schemas")
add_custom_target(grains_schemas DEPENDS ${GRAINS_GENERATED}/embedded_schemas.hpp)
# Code version recorded in summaries, checkpoints and campaign stores: regenerated at every
# build from `git describe --dirty` (the file is only rewritten when it changes).
add_custom_target(grains_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT=${GRAINS_GENERATED}/version.hpp
          -DPROJECT_VERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/write_version.cmake
  BYPRODUCTS ${GRAINS_GENERATED}/version.hpp
  COMMENT "Recording the code version")

add_subdirectory(engine)
add_subdirectory(campaign)
add_subdirectory(analysis)
add_subdirectory(app)
add_subdirectory(bench)  # the benchmark driver (bench/README.md), linked against the engine

if(GRAINS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
