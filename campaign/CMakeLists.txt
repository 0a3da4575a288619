# Campaign manager (issue 4): spec expansion, scheduler, SQLite store, queries.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
add_library(grains_campaign
  job_identity.cpp
  campaign_spec.cpp
  sqlite_db.cpp
  store.cpp
  store_claims.cpp
  store_results.cpp
  store_schema.cpp
  job_outputs.cpp
  process_identity.cpp
  job_process.cpp
  job_directory.cpp
  ensemble.cpp
  job_parameters.cpp
  scheduler.cpp
  slurm.cpp
  text_table.cpp
  query.cpp
  status.cpp
  cost_model.cpp
)
target_include_directories(grains_campaign PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(grains_campaign PUBLIC grains_engine nlohmann_json::nlohmann_json SQLite::SQLite3
                      PRIVATE OpenSSL::Crypto)
