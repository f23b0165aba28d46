// Instruction counts of the engine's per-sample and per-shot calls, for a
// measure that does not drift with the machine's load: run under
// `valgrind --tool=callgrind --collect-atstart=no --toggle-collect=<fn>`
// (scripts/bench_instructions.sh does), which counts only inside the named
// function, and divide by the calls this program prints.
//
//   qfusion-engine-instructions classical|shot [200|4000] [qfusion|paper]
//
// It replays the benchmarks' stream (bench_support.hpp) after its warm-up:
// `classical` passes every classical sample through timed_classical() and
// the other events untimed; `shot` passes each trigger and the readout that
// closes it through timed_shot(). Prints "calls N".
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "bench_support.hpp"
#include "qfusion/core/engine.hpp"

namespace qfusion::bench {
namespace {

using Kind = hal::InputEvent::Kind;

[[gnu::noinline]] void timed_classical(core::Engine& e, const hal::ClassicalSample& s) { e.on_classical(s); }
[[gnu::noinline]] void timed_trigger(core::Engine& e, const hal::ShotTrigger& t) { e.on_trigger(t); }
[[gnu::noinline]] void timed_readout(core::Engine& e, const hal::ShotReadout& r) { e.on_readout(r); }

int run(bool shots, const Stream& s, core::Mode mode) {
  NullSink sink;
  core::EngineConfig cfg{};
  cfg.mode = mode;
  cfg.classical.rate_hz = s.rate_hz;
  core::Engine engine(cfg, sink);
  std::size_t i = 0;
  for (; i < s.warmup_end; ++i) engine.on_event(s.events[i]);
  std::size_t calls = 0;
  for (; i < s.events.size(); ++i) {
    const hal::InputEvent& ev = s.events[i];
    if (!shots && ev.kind == Kind::Classical) {
      timed_classical(engine, ev.classical);
      ++calls;
    } else if (shots && ev.kind == Kind::Trigger) {
      timed_trigger(engine, ev.trigger);
      ++calls;
    } else if (shots && ev.kind == Kind::Readout) {
      const std::uint64_t before = sink.shots;
      timed_readout(engine, ev.readout);
      if (sink.shots != before + 1) {
        std::fprintf(stderr, "qfusion-engine-instructions: a readout did not close its shot\n");
        return 1;
      }
    } else {
      engine.on_event(ev);
    }
  }
  std::printf("calls %zu\n", calls);
  return 0;
}

}  // namespace
}  // namespace qfusion::bench

int main(int argc, char** argv) {
  using namespace qfusion::bench;
  const bool ok_kind = argc >= 2 && (!std::strcmp(argv[1], "classical") || !std::strcmp(argv[1], "shot"));
  const bool ok_rate = argc < 3 || !std::strcmp(argv[2], "200") || !std::strcmp(argv[2], "4000");
  const bool ok_mode = argc < 4 || !std::strcmp(argv[3], "qfusion") || !std::strcmp(argv[3], "paper");
  if (!ok_kind || !ok_rate || !ok_mode || argc > 4) {
    std::fprintf(stderr, "usage: qfusion-engine-instructions classical|shot [200|4000] [qfusion|paper]\n");
    return 2;
  }
  const bool fast = argc >= 3 && !std::strcmp(argv[2], "4000");
  const auto mode = argc == 4 && !std::strcmp(argv[3], "paper") ? qfusion::core::Mode::Paper : qfusion::core::Mode::QFusion;
  return run(!std::strcmp(argv[1], "shot"), fast ? stream_4khz() : default_stream(), mode);
}
