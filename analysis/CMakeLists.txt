# The paper's analysis (issue 6): bistability fits, fixed-volume reconstruction, slope windows,
# banding verdicts and gnuplot figures, read from a campaign store.
add_library(grains_analysis
  dataset.cpp
  reconstruction.cpp
  slopes.cpp
  flow_exponents.cpp
  bistability.cpp
  state_visits.cpp
  banding.cpp
  report.cpp
  plot.cpp
  plot/gnuplot.cpp
  plot/curves.cpp
  plot/distributions.cpp
)
target_include_directories(grains_analysis PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(grains_analysis PUBLIC grains_campaign grains_engine nlohmann_json::nlohmann_json)
