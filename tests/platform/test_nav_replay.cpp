// The navigation frames through qfusiond's data path (pipeline::Pipeline)
// against qfusion-replay's (protocol::Replayer + pipeline::ReplayDecimation),
// with navigation origin reset commands inside the recording: the replay
// gives the live frames bit for bit, the resets land at the same samples.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

#include "qfusion/pipeline/replay_decimation.hpp"
#include "qfusion/protocol/nav_codec.hpp"
#include "qfusion/protocol/recording.hpp"
#include "qfusion/protocol/replay.hpp"
#include "qfusion/protocol/wire_feed.hpp"
#include "qfusion/sim/scenario.hpp"
#include "live_run.hpp"

using namespace qfusion;
using testsupport::LiveRun;
using testsupport::TimedFrame;

namespace {

namespace fs = std::filesystem;

struct Dir {
  fs::path path = fs::temp_directory_path() / ("qfusion-nav-test-" + std::to_string(::getpid()));
  Dir() { fs::create_directories(path); }
  ~Dir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const char* n) const { return (path / n).string(); }
};

protocol::FrameIds nav_ids() {
  protocol::FrameIds ids;
  ids.nav_reset_enabled = true;
  return ids;
}

// The commands injected, at scenario time t_s: two accepted, a stale repeat
// and one with a bad CRC between them.
struct Command {
  double t_s;
  std::uint8_t counter;
  bool bad_crc;
};
constexpr Command kCommands[] = {{5.0, 7, false}, {6.0, 7, false}, {7.0, 8, true}, {12.0, 9, false}};

}  // namespace

TEST_CASE("navigation frames with origin resets: qfusion-replay's path gives qfusiond's frames bit for bit") {
  sim::ScenarioConfig sc;
  sc.seed = 5;
  sc.duration_s = 20.0;
  sc.t_start_ns = 1'000'000'000;
  protocol::TriggerConfig trig;
  trig.cycle_ns = static_cast<std::int64_t>(sc.atom.shot_period_s * 1e9);
  trig.min_cycle_ns = 200'000'000;
  const protocol::FrameIds ids = nav_ids();
  const std::uint32_t every = protocol::nav_every(sim::engine_config(sc).classical.rate_hz, 10.0);
  REQUIRE(every == 20);

  Dir dir;
  protocol::RecordingWriter w;
  std::string err;
  REQUIRE(w.open(dir.file("can.log"), dir.file("gpio.log"), "", "vcan0", err));
  pipeline::PipelineConfig pc{ids, trig, sim::engine_config(sc)};
  pc.nav_every = every;
  LiveRun run(pc, &w);
  sim::Scenario scen(sc);
  protocol::WireFeed feed(scen, ids, "gpiochip0", 0);
  protocol::WireItem wi;
  std::size_t next = 0;
  while (feed.next(wi)) {
    const std::size_t n_cmd = sizeof kCommands / sizeof kCommands[0];
    while (next < n_cmd && sc.t_start_ns + static_cast<hal::TimeNs>(kCommands[next].t_s * 1e9) <= wi.t) {
      protocol::WireItem c;
      c.t = sc.t_start_ns + static_cast<hal::TimeNs>(kCommands[next].t_s * 1e9);
      c.frame = protocol::nav_reset_command(ids, kCommands[next].counter);
      if (kCommands[next].bad_crc) c.frame.data[7] ^= 0x5A;
      run.receive_item(c);
      ++next;
    }
    run.receive_item(wi);
  }
  run.finish();
  run.stop_recording();
  REQUIRE(w.close(err));

  const auto& dc = run.pipe().assembler().decode_counters();
  CHECK(dc.nav_reset_accepted == 2);
  CHECK(dc.nav_reset_refused[static_cast<int>(protocol::Reject::BadCounter)] == 1);
  CHECK(dc.nav_reset_refused[static_cast<int>(protocol::Reject::BadCrc)] == 1);
  CHECK(run.pipe().engine().nav_resets() == 2);
  const std::uint64_t samples = run.pipe().engine().counters().classical_accepted;
  CHECK(run.pipe().nav_output().sets() == samples / every);

  protocol::Recording rec;
  std::vector<std::string> errors;
  REQUIRE(protocol::load_recording(dir.file("can.log"), dir.file("gpio.log"), rec, errors));
  protocol::Replayer rp(sim::engine_config(sc), ids, trig);
  std::vector<TimedFrame> replayed;
  pipeline::ReplayDecimation rd(rp, ids, 1, [&](hal::TimeNs t, const protocol::CanFrame& f) {
    replayed.push_back({t, f});
  }, nullptr, every);
  rp.run(rec);
  CHECK(rp.engine().nav_resets() == 2);
  CHECK(rd.nav_output().sets() == run.pipe().nav_output().sets());

  REQUIRE(replayed.size() == run.frames.size());
  std::size_t bad = 0, nav_frames = 0;
  protocol::NavAssembler na(ids);
  std::vector<protocol::NavReadback> sets;
  for (std::size_t i = 0; i < replayed.size(); ++i) {
    const auto& a = replayed[i];
    const auto& b = run.frames[i];
    const bool same = a.f.id == b.f.id && a.f.dlc == b.f.dlc && std::memcmp(a.f.data, b.f.data, sizeof a.f.data) == 0 &&
                      a.t == b.t;
    bad += same ? 0 : 1;
    if (b.f.id == ids.navigation) {
      ++nav_frames;
      protocol::NavReadback nb;
      if (na.push(b.f, nb)) sets.push_back(nb);
    }
  }
  CHECK(bad == 0);
  CHECK(nav_frames == protocol::kNavFrames * run.pipe().nav_output().sets());
  REQUIRE(sets.size() == run.pipe().nav_output().sets());
  // NavResets steps 0 -> 1 -> 2 at the sets after 5 s and 12 s; the first
  // set after each reset is less than one period (0.1 s) of motion from 0.
  const double rate = sim::engine_config(sc).classical.rate_hz;
  std::uint64_t last = 0;
  int steps = 0;
  for (const auto& s : sets) {
    if (s.state.resets != last) {
      ++steps;
      CHECK(s.state.resets == last + 1);
      CHECK(std::fabs(s.state.position) <= (std::fabs(s.state.velocity) + 1.0) * 0.1);
      CHECK(s.state.position_sigma <= s.state.velocity_sigma * 0.1 + 0.01);
      const double t_valid = static_cast<double>(s.state.seq) / rate;  // seq from 0 at the scenario start
      CHECK(t_valid > (steps == 1 ? 5.0 : 12.0));
      CHECK(t_valid <= (steps == 1 ? 5.0 : 12.0) + 0.1 + 1.0 / rate);
      last = s.state.resets;
    }
  }
  CHECK(steps == 2);
}
