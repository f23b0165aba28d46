# The simulator in two libraries and the qfusion-sim tool.
#
# qfusion_sim_model: the simulated hardware (truth profiles, the classical and
# atom sensor models, the scenario that merges their events, fault injection,
# the random streams). What a backend links (qfusiond's simulated backend,
# qfusion-sim-feed, qfusion-sim-record). Built without exceptions, and it
# starts no threads; tests/sim/model_symbols.sh checks that its archive holds
# no studies code, no threads and no throw.
add_library(qfusion_sim_model STATIC
  src/model/contract.cpp
  src/model/rng.cpp
  src/model/binomial.cpp
  src/model/truth.cpp
  src/model/profiles.cpp
  src/model/anti_alias.cpp
  src/model/classical_sensor.cpp
  src/model/atom_sensor.cpp
  src/model/scenario.cpp
  src/model/faults.cpp
  src/model/faults_spec.cpp
)
add_library(qfusion::sim_model ALIAS qfusion_sim_model)
target_include_directories(qfusion_sim_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qfusion_sim_model PUBLIC qfusion::core PRIVATE qfusion::warnings)
target_compile_options(qfusion_sim_model PRIVATE -fno-exceptions)
# -ffp-contract=off comes from the top level: same bits on every architecture.

# qfusion_smoother: the offline fixed-interval smoother of a recorded session
# (include/qfusion/smoother/rts_smoother.hpp), for qfusion-sim and
# qfusion-replay. It allocates and writes temporary files: never on a
# backend's link line.
add_library(qfusion_smoother STATIC
  src/smoother/augmented_model.cpp
  src/smoother/session_recorder.cpp
  src/smoother/timeline.cpp
  src/smoother/rts_smoother.cpp
  src/smoother/smoothed_csv.cpp
)
add_library(qfusion::smoother ALIAS qfusion_smoother)
target_include_directories(qfusion_smoother PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qfusion_smoother PUBLIC qfusion::core PRIVATE qfusion::warnings)
# A day-long session's files pass 2 GiB (the smoothed CSV: ~230 bytes per
# sample): 64-bit file offsets on 32-bit ARM too (no off_t in its interface).
target_compile_definitions(qfusion_smoother PRIVATE _FILE_OFFSET_BITS=64)

# qfusion_sim_studies: what drives the engine over the model and scores it
# (the run scorer, the Figs 3/4 draws, Allan, the Monte Carlo campaigns with
# their covariance propagator and study table, the fault campaign). Threads
# and exceptions are allowed here; nothing on a backend's link line uses it.
add_library(qfusion_sim_studies STATIC
  src/studies/run.cpp
  src/studies/draws.cpp
  src/studies/allan.cpp
  src/studies/allan_study.cpp
  src/studies/covariance_propagator.cpp
  src/studies/campaign.cpp
  src/studies/campaign_smooth.cpp
  src/studies/study_table.cpp
  src/studies/montecarlo_io.cpp
  src/studies/faults_campaign.cpp
  src/studies/sweep.cpp
  src/studies/shard_file.cpp
)
add_library(qfusion::sim_studies ALIAS qfusion_sim_studies)
target_link_libraries(qfusion_sim_studies PUBLIC qfusion::sim_model qfusion::smoother PRIVATE qfusion::warnings)

find_package(CLI11 CONFIG REQUIRED)
add_executable(qfusion-sim app/main.cpp app/report.cpp app/csv_writer.cpp
  app/cmd_draws.cpp app/cmd_allan.cpp app/cmd_montecarlo.cpp app/cmd_faults.cpp
  app/scenario_file.cpp        # --config: qfusiond's TOML parser (platform/config)
  app/cmd_sweep.cpp app/cmd_merge.cpp app/sweep_scenario.cpp)
target_link_libraries(qfusion-sim PRIVATE qfusion::sim_studies qfusion::smoother qfusion::daemon_sim CLI11::CLI11
  qfusion::warnings)
# sweep: sets keys in the scenario's TOML table (toml++) before the parser reads it.
find_package(tomlplusplus REQUIRED)
target_link_libraries(qfusion-sim PRIVATE tomlplusplus::tomlplusplus)
