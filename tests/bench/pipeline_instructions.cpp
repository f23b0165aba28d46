// Instruction counts of qfusiond's user-space path per classical sample:
// decoding, the event assembler, the engine, the output decimation and the
// encoder (pipeline::Pipeline, as the Linux backend drives it, with a port
// that drops the frames instead of writing them). Run under
// `valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*timed_frame*'`
// (scripts/bench_instructions.sh does) and divide by the samples printed.
//
//   qfusion-pipeline-instructions CONFIG.toml CAN.log GPIO.log
//
// The recording (qfusion-sim-record, e.g. --fd for 4 kHz batch frames) is
// read into memory first, uncounted; each frame then goes through
// timed_frame(): push_frame and release up to its time, the live loop's
// per-wakeup work without the system calls. Prints "samples N frames M".
#include <cstdio>
#include <string>
#include <vector>

#include "qfusion/config/daemon_config.hpp"
#include "qfusion/pipeline/pipeline.hpp"
#include "qfusion/protocol/candump.hpp"
#include "qfusion/protocol/gpio_log.hpp"

namespace {

using namespace qfusion;

class FixedClock final : public hal::Clock {
 public:
  hal::TimeNs now() const override { return t; }
  hal::TimeNs t = 0;
};

class DropPort final : public pipeline::Port {
 public:
  void transmit(const protocol::CanFrame&) override { ++frames; }
  std::uint16_t environment_health() override { return 0; }
  std::uint64_t frames = 0;
};

[[gnu::noinline]] void timed_frame(pipeline::Pipeline& p, const protocol::CanFrame& f, hal::TimeNs t) {
  while (!p.push_frame(f, t, hal::TimeSource::Kernel)) p.release(INT64_MAX);
  p.release(t);
}

[[gnu::noinline]] void timed_edge(pipeline::Pipeline& p, const protocol::GpioEdge& e) {
  while (!p.push_edge(e)) p.release(INT64_MAX);
  p.release(e.t);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: qfusion-pipeline-instructions CONFIG.toml CAN.log GPIO.log\n");
    return 2;
  }
  config::DaemonConfig cfg;
  const config::ConfigResult cr = config::load_config_file(argv[1], cfg);
  if (!cr.ok) {
    std::fprintf(stderr, "qfusion-pipeline-instructions: %s\n", cr.message().c_str());
    return 2;
  }
  protocol::CandumpLog can;
  protocol::EdgeLog gpio;
  std::string err;
  if (!protocol::read_candump_file(argv[2], can, err) || !protocol::read_edge_log_file(argv[3], gpio, err)) {
    std::fprintf(stderr, "qfusion-pipeline-instructions: %s\n", err.c_str());
    return 2;
  }
  pipeline::PipelineConfig pc{cfg.can.ids, cfg.trigger(), cfg.engine};
  pc.decimation = static_cast<std::uint32_t>(cfg.output.decimation);
  FixedClock clock;
  DropPort port;
  pipeline::Pipeline pipe(pc, clock, port, nullptr);
  // Frames and edges merged by time, as the live loop sees them.
  std::size_t e = 0;
  std::uint64_t frames = 0;
  for (const protocol::CandumpRecord& r : can.records) {
    while (e < gpio.edges.size() && gpio.edges[e].t <= r.t) {
      if (gpio.edges[e].type == protocol::EdgeType::Rising) {
        clock.t = gpio.edges[e].t;
        timed_edge(pipe, gpio.edges[e]);
      }
      ++e;
    }
    clock.t = r.t;
    timed_frame(pipe, r.frame, r.t);
    ++frames;
  }
  pipe.finish();
  std::printf("samples %llu frames %llu fused_frames_out %llu\n",
              static_cast<unsigned long long>(pipe.engine().counters().classical_received),
              static_cast<unsigned long long>(frames), static_cast<unsigned long long>(port.frames));
  return 0;
}
