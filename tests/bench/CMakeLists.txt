# Google Benchmark targets (Debian's libbenchmark-dev). Not part of the test
# run: build and run them with scripts/bench.sh (preset 'bench').
find_package(benchmark REQUIRED)

add_executable(qfusion-bench
  bench_support.cpp
  bench_engine.cpp
  bench_components.cpp
)
target_link_libraries(qfusion-bench PRIVATE
  qfusion::core benchmark::benchmark benchmark::benchmark_main qfusion::warnings)

# Instruction counts per engine call under callgrind (scripts/bench_instructions.sh):
# steady where wall time drifts with the machine's load.
add_executable(qfusion-engine-instructions bench_support.cpp engine_instructions.cpp)
target_link_libraries(qfusion-engine-instructions PRIVATE qfusion::core benchmark::benchmark qfusion::warnings)

# The same for qfusiond's whole user-space path per classical sample (decode,
# assembler, engine, decimation, encoder) over a recording.
add_executable(qfusion-pipeline-instructions pipeline_instructions.cpp)
target_link_libraries(qfusion-pipeline-instructions PRIVATE
  qfusion::pipeline qfusion::protocol qfusion::daemon_config qfusion::warnings)
