#!/usr/bin/env bash
# Runs the libFuzzer targets (tests/fuzz) for longer than the ctest budget and
# prints one row per target: seconds, executions, exec/s, coverage (edges) and
# features, corpus size, findings (crash/leak/timeout/oom artifacts).
#
#   scripts/fuzz.sh [-t SECONDS] [-j JOBS] [-B BUILD_DIR] [TARGET...]
#
#   -t  seconds per target (default 300)
#   -j  targets run at the same time (default 1)
#   -B  the fuzz build tree (default build/fuzz; configured with --preset fuzz)
#   TARGET  default: every fuzz_* target of tests/fuzz/CMakeLists.txt
#
# The corpus grows in BUILD_DIR/fuzz-long/<target>/corpus (kept between runs,
# seeded from tests/fuzz/corpus/<target>, which is never written); findings
# land in BUILD_DIR/fuzz-long/<target>/artifacts; logs next to them. The table
# is also written to BUILD_DIR/fuzz-long/summary.txt. Exit status 1 if any
# target found something.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
seconds=300
jobs=1
build="$root/build/fuzz"
while getopts "t:j:B:h" opt; do
  case $opt in
    t) seconds=$OPTARG ;;
    j) jobs=$OPTARG ;;
    B) build=$(cd "$OPTARG" && pwd) ;;
    h) sed -n '2,17p' "$0"; exit 0 ;;
    *) exit 2 ;;
  esac
done
shift $((OPTIND - 1))

if [[ $# -gt 0 ]]; then
  targets=("$@")
else
  mapfile -t targets < <(grep -oE '^qfusion_add_fuzzer\(fuzz_[a-z0-9_]+' "$root/tests/fuzz/CMakeLists.txt" | sed 's/.*(//')
fi
[[ -f "$build/CMakeCache.txt" ]] || cmake --preset fuzz >/dev/null
cmake --build "$build" --target "${targets[@]}" -j 2 >/dev/null

out="$build/fuzz-long"
mkdir -p "$out"

run_one() {
  local t=$1 dir="$out/$1"
  mkdir -p "$dir/corpus" "$dir/artifacts"
  local dict=()
  [[ -f "$root/tests/fuzz/${t#fuzz_}.dict" ]] && dict=(-dict="$root/tests/fuzz/${t#fuzz_}.dict")
  local before
  before=$(find "$dir/artifacts" -type f | wc -l)
  local rc=0
  ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1} \
  UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1} \
    "$build/tests/fuzz/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$dir/artifacts/" "${dict[@]}" "$dir/corpus" "$root/tests/fuzz/corpus/$t" \
    >"$dir/log.txt" 2>&1 || rc=$?
  local after
  after=$(find "$dir/artifacts" -type f | wc -l)
  echo "$rc $((after - before))" >"$dir/result"
}

running=0
for t in "${targets[@]}"; do
  run_one "$t" &
  running=$((running + 1))
  if [[ $running -ge $jobs ]]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait

status=0
{
  printf '%-16s %8s %12s %8s %8s %8s %8s %12s %9s\n' target seconds executions exec/s cov ft corpus corpus_kb findings
  for t in "${targets[@]}"; do
    dir="$out/$t"
    log="$dir/log.txt"
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    # The last status line: "#N  DONE  cov: C ft: F corp: K/SIZE ..."
    last=$(grep -E '^#[0-9]+' "$log" | grep -E 'cov: ' | tail -1 || true)
    cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
    ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
    files=$(find "$dir/corpus" -type f | wc -l)
    kb=$(du -sk "$dir/corpus" | cut -f1)
    read -r rc found <"$dir/result"
    findings=$found
    [[ $rc -ne 0 && $found -eq 0 ]] && findings="rc=$rc"
    printf '%-16s %8s %12s %8s %8s %8s %8s %12s %9s\n' "$t" "$seconds" "${execs:-?}" "${rate:-?}" "${cov:-?}" \
      "${ft:-?}" "$files" "$kb" "$findings"
  done
} | tee "$out/summary.txt"
for t in "${targets[@]}"; do
  read -r rc found <"$out/$t/result"
  if [[ $rc -ne 0 || $found -ne 0 ]]; then status=1; fi
done
[[ $status -eq 0 ]] || echo "findings: see $out/<target>/artifacts and log.txt" >&2
exit $status
