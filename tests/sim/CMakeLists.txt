qfusion_add_test(sim_unit_tests
  SOURCES test_rng.cpp test_binomial.cpp test_truth.cpp test_sensors.cpp test_scenario.cpp test_anti_alias.cpp
  LIBS qfusion::sim_model
  LABELS sim unit)

qfusion_add_test(sim_end_to_end_tests
  SOURCES test_end_to_end.cpp
  LIBS qfusion::sim_studies
  LABELS sim integration)

# The field-dynamics goals on a reduced set of the stress studies.
qfusion_add_test(sim_stress_tests
  SOURCES test_stress.cpp
  LIBS qfusion::sim_studies
  LABELS sim integration)

qfusion_add_test(sim_results_tests
  SOURCES test_allan.cpp test_draws.cpp test_json_writer.cpp
  LIBS qfusion::sim_studies
  LABELS sim unit)

qfusion_add_test(sim_montecarlo_tests
  SOURCES test_montecarlo.cpp test_montecarlo_faults.cpp test_profiles.cpp test_study_table.cpp
          test_covariance_propagator.cpp test_classical_rate.cpp
  LIBS qfusion::sim_studies
  LABELS sim integration)

qfusion_add_test(sim_fault_tests
  SOURCES test_faults.cpp test_fault_drift.cpp
  LIBS qfusion::sim_studies
  LABELS sim integration)

qfusion_add_test(sim_consistency_tests
  SOURCES test_consistency.cpp
  LIBS qfusion::sim_studies
  LABELS sim integration)
# Under qemu-user (cross presets) 200 runs take minutes: 50 there, with the
# bounds derived for 50 (the native presets run 200).
if(CMAKE_CROSSCOMPILING)
  target_compile_definitions(sim_consistency_tests PRIVATE QFUSION_CONSISTENCY_RUNS=50)
endif()

# The model library (what a backend links) holds no studies code, no threads,
# no throw: its archive's symbols against the studies library's.
add_test(NAME sim_model_symbols
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/model_symbols.sh ${CMAKE_NM}
                 $<TARGET_FILE:qfusion_sim_model> $<TARGET_FILE:qfusion_sim_studies>)
set_tests_properties(sim_model_symbols PROPERTIES LABELS "sim;unit")

# The covariance propagator shares no code with the filter it checks.
add_test(NAME sim_propagator_symbols
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/propagator_symbols.sh ${CMAKE_NM}
                 $<TARGET_FILE:qfusion_sim_studies>)
set_tests_properties(sim_propagator_symbols PROPERTIES LABELS "sim;unit")

# qfusion-sim's --estimate-scale-factor defaults (the mode's engine default).
if(TARGET qfusion-sim AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME sim_cli_scale_factor
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_scale_factor_test.sh $<TARGET_FILE:qfusion-sim>
                   ${CMAKE_CURRENT_BINARY_DIR}/cli_scale_factor)
  set_tests_properties(sim_cli_scale_factor PROPERTIES LABELS "sim;unit" TIMEOUT 60)
endif()

# qfusion-sim's --classical-rate (run and montecarlo) and its errors.
if(TARGET qfusion-sim AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME sim_cli_classical_rate
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_classical_rate_test.sh $<TARGET_FILE:qfusion-sim>
                   ${CMAKE_CURRENT_BINARY_DIR}/cli_classical_rate)
  set_tests_properties(sim_cli_classical_rate PROPERTIES LABELS "sim;unit" TIMEOUT 60)
endif()

# The offline smoother: its model, the batch comparison, and over the engine.
qfusion_add_test(sim_smoother_tests
  SOURCES test_smoother.cpp
  LIBS qfusion::smoother
  LABELS sim unit)
qfusion_add_test(sim_smoother_engine_tests
  SOURCES test_smoother_engine.cpp
  LIBS qfusion::sim_studies qfusion::smoother
  LABELS sim integration)

# --smooth on qfusion-sim run / montecarlo and qfusion-replay (a simulated recording).
if(TARGET qfusion-sim AND TARGET qfusion-replay AND TARGET qfusion-sim-record AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME sim_cli_smooth
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_smooth_test.sh $<TARGET_FILE:qfusion-sim>
                   $<TARGET_FILE:qfusion-replay> $<TARGET_FILE:qfusion-sim-record>
                   ${CMAKE_SOURCE_DIR}/tests/cross/replay_config.toml ${CMAKE_CURRENT_BINARY_DIR}/cli_smooth)
  set_tests_properties(sim_cli_smooth PROPERTIES LABELS "sim;unit" TIMEOUT 60)
endif()

# qfusion-sim run / montecarlo --config: the example scenario files
# (sim/scenarios), file against flags, --print-config, refusals.
if(TARGET qfusion-sim AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME sim_cli_scenario
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_scenario_test.sh $<TARGET_FILE:qfusion-sim>
                   ${PROJECT_SOURCE_DIR}/sim/scenarios ${CMAKE_CURRENT_BINARY_DIR}/cli_scenario)
  set_tests_properties(sim_cli_scenario PROPERTIES LABELS "sim;unit" TIMEOUT 120)
endif()

# qfusion-sim sweep, --shard and merge: byte-identical merges and the refusals
# (tests/sim/cli_sweep_test.sh); the same through a single-node Slurm
# (tests/sim/slurm_test.sh, label slurm).
if(TARGET qfusion-sim AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME sim_cli_sweep
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_sweep_test.sh $<TARGET_FILE:qfusion-sim>
                   ${CMAKE_CURRENT_SOURCE_DIR}/sweep_scenario.toml ${CMAKE_CURRENT_BINARY_DIR}/cli_sweep)
  set_tests_properties(sim_cli_sweep PROPERTIES LABELS "sim;unit" TIMEOUT 120)
endif()
if(TARGET qfusion-sim AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME sim_slurm_sweep
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh $<TARGET_FILE:qfusion-sim>
                   ${CMAKE_CURRENT_SOURCE_DIR}/sweep_scenario.toml ${CMAKE_SOURCE_DIR}/scripts/slurm
                   ${CMAKE_CURRENT_BINARY_DIR}/slurm_sweep)
  # 77: slurm-wlm or munge missing outside CI (under CI=true the test fails instead).
  set_tests_properties(sim_slurm_sweep PROPERTIES LABELS "sim;slurm" TIMEOUT 90 SKIP_RETURN_CODE 77)
endif()
