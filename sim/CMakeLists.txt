# The simulated backend (truth scenarios, sensor models, event merger, the
# runner that scores the engine against the truth) and the qfusion-sim tool.
add_library(qfusion_sim STATIC
  src/binomial.cpp
  src/truth.cpp
  src/classical_sensor.cpp
  src/atom_sensor.cpp
  src/scenario.cpp
  src/run.cpp
  src/draws.cpp
  src/allan.cpp
  src/allan_study.cpp
  src/rng.cpp
  src/profiles.cpp
  src/montecarlo.cpp
  src/montecarlo_io.cpp
  src/faults.cpp
  src/faults_spec.cpp
  src/faults_campaign.cpp
)
add_library(qfusion::sim ALIAS qfusion_sim)
target_include_directories(qfusion_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qfusion_sim PUBLIC qfusion::core PRIVATE qfusion::warnings)
# -ffp-contract=off comes from the top level: same bits on every architecture.

find_package(CLI11 CONFIG REQUIRED)
add_executable(qfusion-sim app/main.cpp app/report.cpp app/csv_writer.cpp
  app/cmd_draws.cpp app/cmd_allan.cpp app/cmd_montecarlo.cpp app/cmd_faults.cpp)
target_link_libraries(qfusion-sim PRIVATE qfusion::sim CLI11::CLI11 qfusion::warnings)
