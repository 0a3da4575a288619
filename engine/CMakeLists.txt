# The engine: one realisation of the model, as a library used by the CLI, the campaign
# manager and the tests.
add_library(grains_engine
  core/simd.cpp
  state/particles.cpp
  neighbor/neighbor_list.cpp
  forces/contact_forces.cpp
  lubrication/squeeze_lubrication.cpp
  lubrication/tangential_lubrication.cpp
  lubrication/lubrication_kernels.cpp
  integrate/velocity_verlet.cpp
  observables/stress.cpp
  observables/contact_number.cpp
  observables/energy_audit.cpp
  observables/profiles.cpp
  observables/binary_collision.cpp
  protocols/protocol.cpp
  protocols/fixed_normal_stress.cpp
  protocols/fixed_shear_stress.cpp
  prepare/packing.cpp
  scene/schema_validator.cpp
  scene/protocol_spec.cpp
  scene/scene.cpp
  stats/block_average.cpp
  stats/trend.cpp
  stats/gaussian_mixture.cpp
  io/checkpoint.cpp
  io/snapshot_writer.cpp
  run/stop_signals.cpp
  run/summary.cpp
  run/runner.cpp
  simulation.cpp
)
add_dependencies(grains_engine grains_schemas grains_version)
target_include_directories(grains_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${GRAINS_GENERATED})
target_link_libraries(grains_engine PUBLIC OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json Eigen3::Eigen
                      PRIVATE valijson)

# The AVX-512 kernels of the pair loop and of the integrator are their own translation units,
# compiled for AVX-512 and entered only when the CPU has it (core/simd.cpp checks at run time):
# the library stays portable to any x86-64. No FMA contraction in those loops, so their scalar
# and vector paths agree bit for bit.
set_source_files_properties(forces/contact_forces.cpp integrate/velocity_verlet.cpp lubrication/lubrication_kernels.cpp
                            PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-mavx512f -mavx512dq -mavx512vl" GRAINS_CXX_HAS_AVX512)
if(GRAINS_CXX_HAS_AVX512 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  target_sources(grains_engine PRIVATE forces/pair_loop_avx512.cpp integrate/velocity_verlet_avx512.cpp
                 lubrication/lubrication_kernels_avx512.cpp)
  # (GCC 12 warns falsely about the undefined registers inside its own intrinsics.)
  set_source_files_properties(forces/pair_loop_avx512.cpp integrate/velocity_verlet_avx512.cpp
                              lubrication/lubrication_kernels_avx512.cpp PROPERTIES
                              COMPILE_OPTIONS "-mavx512f;-mavx512dq;-mavx512vl;-ffp-contract=off;-Wno-maybe-uninitialized;-Wno-uninitialized")
  target_compile_definitions(grains_engine PRIVATE GRAINS_HAVE_AVX512_KERNEL)
endif()
