qfusion_add_test(sim_unit_tests
  SOURCES test_rng.cpp test_binomial.cpp test_truth.cpp test_sensors.cpp test_scenario.cpp
  LIBS qfusion::sim
  LABELS sim unit)

qfusion_add_test(sim_end_to_end_tests
  SOURCES test_end_to_end.cpp
  LIBS qfusion::sim
  LABELS sim integration)

qfusion_add_test(sim_results_tests
  SOURCES test_allan.cpp test_draws.cpp test_json_writer.cpp
  LIBS qfusion::sim
  LABELS sim unit)

qfusion_add_test(sim_montecarlo_tests
  SOURCES test_montecarlo.cpp test_profiles.cpp
  LIBS qfusion::sim
  LABELS sim integration)

qfusion_add_test(sim_fault_tests
  SOURCES test_faults.cpp
  LIBS qfusion::sim
  LABELS sim integration)

qfusion_add_test(sim_consistency_tests
  SOURCES test_consistency.cpp
  LIBS qfusion::sim
  LABELS sim integration)
# Under qemu-user (cross presets) 200 runs take minutes: 50 there, with the
# bounds derived for 50 (the native presets run 200).
if(CMAKE_CROSSCOMPILING)
  target_compile_definitions(sim_consistency_tests PRIVATE QFUSION_CONSISTENCY_RUNS=50)
endif()
