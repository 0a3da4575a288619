# The engine: one realisation of the model, as a library used by the CLI, the campaign
# manager and the tests.
add_library(grains_engine
  state/particles.cpp
  neighbor/neighbor_list.cpp
  contact/contact_forces.cpp
  lubrication/squeeze_lubrication.cpp
  integrate/velocity_verlet.cpp
  observables/stress.cpp
  observables/contact_number.cpp
  observables/energy_audit.cpp
  protocols/protocol.cpp
  protocols/fixed_normal_stress.cpp
  protocols/fixed_shear_stress.cpp
  prepare/packing.cpp
  scene/schema_validator.cpp
  scene/scene.cpp
  stats/block_average.cpp
  stats/trend.cpp
  io/checkpoint.cpp
  run/stop_signals.cpp
  run/summary.cpp
  run/runner.cpp
  simulation.cpp
)
add_dependencies(grains_engine grains_schemas grains_version)
target_include_directories(grains_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${GRAINS_GENERATED})
target_link_libraries(grains_engine PUBLIC OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json Eigen3::Eigen
                      PRIVATE valijson)
