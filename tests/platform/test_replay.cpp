// A simulated session, run through qfusiond's own data path (pipeline::Pipeline:
// frames and edges through the EventAssembler, the engine, the OutputStage,
// recorded as it goes), then
// replayed from the recording files with protocol::Replayer: the engine
// outputs and the transmitted frames must be bit-identical. Also with
// injected wire faults and health records, with the time-merge fallback, and
// against the same events fed to an engine directly.
#include <catch2/catch.hpp>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

#include "qfusion/core/engine.hpp"
#include "qfusion/protocol/output_stage.hpp"
#include "qfusion/protocol/recording.hpp"
#include "qfusion/protocol/recording_stream.hpp"
#include "qfusion/protocol/replay.hpp"
#include "qfusion/protocol/wire_feed.hpp"
#include "qfusion/sim/scenario.hpp"
#include "bit_equal.hpp"
#include "live_run.hpp"
#include "recording_sink.hpp"

using namespace qfusion::protocol;
namespace hal = qfusion::hal;
namespace core = qfusion::core;
namespace sim = qfusion::sim;
namespace pipeline = qfusion::pipeline;
namespace fs = std::filesystem;
using qfusion::testsupport::LiveRun;
using qfusion::testsupport::RecordingSink;
using qfusion::testsupport::TimedFrame;
using qfusion::testsupport::same_bits;

namespace {

const FrameIds kIds{};

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("qfusion-replay-test-" + std::to_string(::getpid()) + "-" +
                                        std::to_string(counter()++));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  static int& counter() {
    static int c = 0;
    return c;
  }
  std::string file(const char* name) const { return (path / name).string(); }
};

bool same_frame(const CanFrame& a, const CanFrame& b) {
  return a.id == b.id && a.dlc == b.dlc && a.flags == b.flags && std::memcmp(a.data, b.data, sizeof a.data) == 0;
}

// Environment health, as the Linux loop would see it: a bus warning now and then.
std::uint16_t some_warnings(std::uint64_t set) {
  return (set % 7 == 3) ? health_flags::kCanErrorWarning : (set % 11 == 5 ? health_flags::kRealtimeDegraded : 0);
}

sim::ScenarioConfig scenario(double duration_s, std::uint64_t seed) {
  sim::ScenarioConfig sc;
  sc.seed = seed;
  sc.duration_s = duration_s;
  sc.t_start_ns = 1'000'000'000;  // a monotonic-looking start
  return sc;
}

TriggerConfig trigger_for(const sim::ScenarioConfig& sc) {
  TriggerConfig t;
  t.cycle_ns = static_cast<std::int64_t>(sc.atom.shot_period_s * 1e9);
  t.min_cycle_ns = 200'000'000;
  return t;
}

enum class Faults { None, Some };

// Runs the scenario live (into files) and returns the pipeline.
// wire: classic frames, or FD batch frames for the classical samples.
std::unique_ptr<LiveRun> run_live(const sim::ScenarioConfig& sc, const TempDir& dir, Faults faults,
                                  const WireOptions& wire = {}) {
  const core::EngineConfig cfg = sim::engine_config(sc);
  RecordingWriter* w = new RecordingWriter();
  std::string err;
  REQUIRE(w->open(dir.file("can.log"), dir.file("gpio.log"), "", "vcan0", err));
  auto live = std::make_unique<LiveRun>(pipeline::PipelineConfig{kIds, trigger_for(sc), cfg}, w, some_warnings);
  sim::Scenario scen(sc);
  WireFeed feed(scen, kIds, "gpiochip0", 0, wire);
  WireItem wi;
  std::uint64_t n = 0;
  while (feed.next(wi)) {
    ++n;
    if (faults == Faults::Some) {
      if (!wi.is_edge && n % 997 == 0) wi.frame.data[2] ^= 0x40;  // bad CRC
      if (!wi.is_edge && n % 1499 == 0) wi.frame.dlc = 6;         // wrong DLC
      if (n % 2003 == 0) continue;                                // lost frame / edge
      if (wi.is_edge && wi.edge.seq == 7) {                       // double trigger
        live->receive_item(wi);
        wi.edge.t += 1'000'000;
      }
      if (!wi.is_edge && n % 1201 == 0) live->receive_item(wi);   // repeated frame
      if (n % 3001 == 0) {                                        // unknown id
        WireItem u = wi;
        u.is_edge = false;
        u.frame = CanFrame{};
        u.frame.id = 0x123;
        u.frame.dlc = 8;
        live->receive_item(u);
      }
    }
    live->receive_item(wi);
  }
  live->finish();
  REQUIRE(w->close(err));
  delete w;
  live->stop_recording();
  REQUIRE(live->refused == 0);
  REQUIRE(live->transmitted == live->frames.size());
  return live;
}

struct ReplayOut {
  std::vector<TimedFrame> frames;
  RecordingSink sink;
  DecodeCounters dc;
  core::EngineCounters ec;
  std::uint64_t health_used = 0;
};

// rec: a loaded Recording, or a RecordingStream on the files.
template <class Rec>
ReplayOut run_replay(const sim::ScenarioConfig& sc, Rec& rec) {
  ReplayOut out;
  Replayer rp(sim::engine_config(sc), kIds, trigger_for(sc));
  rp.set_frame_sink([&](hal::TimeNs t, const CanFrame& f) { out.frames.push_back({t, f}); });
  rp.set_output_sink(&out.sink);
  rp.run(rec);
  out.dc = rp.assembler().decode_counters();
  out.ec = rp.engine().counters();
  out.health_used = rp.health_records_used();
  return out;
}

void require_identical(const LiveRun& live, const ReplayOut& rp) {
  REQUIRE(rp.sink.fused.size() == live.sink.fused.size());
  REQUIRE(rp.sink.shots.size() == live.sink.shots.size());
  REQUIRE(rp.frames.size() == live.frames.size());
  std::size_t bad_fused = 0, bad_shots = 0, bad_frames = 0;
  for (std::size_t i = 0; i < live.sink.fused.size(); ++i) bad_fused += same_bits(live.sink.fused[i], rp.sink.fused[i]) ? 0 : 1;
  for (std::size_t i = 0; i < live.sink.shots.size(); ++i) bad_shots += same_bits(live.sink.shots[i], rp.sink.shots[i]) ? 0 : 1;
  for (std::size_t i = 0; i < live.frames.size(); ++i) {
    bad_frames += (same_frame(live.frames[i].f, rp.frames[i].f) && live.frames[i].t == rp.frames[i].t) ? 0 : 1;
  }
  CHECK(bad_fused == 0);
  CHECK(bad_shots == 0);
  CHECK(bad_frames == 0);
  const DecodeCounters& a = live.pipe().assembler().decode_counters();
  CHECK(a.frames == rp.dc.frames);
  CHECK(a.accepted == rp.dc.accepted);
  for (int r = 0; r < kRejectCount; ++r) CHECK(a.rejected[r] == rp.dc.rejected[r]);
  CHECK(a.classical_gaps == rp.dc.classical_gaps);
  CHECK(a.readout_gaps == rp.dc.readout_gaps);
  CHECK(std::memcmp(&live.pipe().engine().counters(), &rp.ec, sizeof rp.ec) == 0);
}

}  // namespace

TEST_CASE("replay of a simulated recording is bit-identical to the live run") {
  TempDir dir;
  const sim::ScenarioConfig sc = scenario(120.0, 42);
  const auto live = run_live(sc, dir, Faults::None);
  REQUIRE(live->sink.fused.size() > 20000);
  REQUIRE(live->sink.shots.size() > 100);
  CHECK(live->pipe().engine().counters().shot_count(hal::ShotDecision::Accepted) > 100);

  Recording rec;
  std::vector<std::string> errors;
  REQUIRE(load_recording(dir.file("can.log"), dir.file("gpio.log"), rec, errors));
  CHECK(errors.empty());
  CHECK(rec.ordered);
  CHECK(rec.health.size() == live->sink.shots.size());
  const ReplayOut rp = run_replay(sc, rec);
  CHECK(rp.health_used == rec.health.size());
  require_identical(*live, rp);
  CHECK(live->pipe().assembler().decode_counters().rejected_total() == 0);
}

TEST_CASE("replay with wire faults and health records is bit-identical") {
  TempDir dir;
  const sim::ScenarioConfig sc = scenario(60.0, 7);
  const auto live = run_live(sc, dir, Faults::Some);
  const DecodeCounters& dc = live->pipe().assembler().decode_counters();
  CHECK(dc.rejected[static_cast<int>(Reject::BadCrc)] > 0);
  CHECK(dc.rejected[static_cast<int>(Reject::WrongDlc)] > 0);
  CHECK(dc.rejected[static_cast<int>(Reject::BadCounter)] > 0);
  CHECK(dc.rejected[static_cast<int>(Reject::UnknownId)] > 0);
  CHECK(dc.classical_gaps > 0);
  CHECK(live->pipe().assembler().trigger_counters().glitches == 1);

  Recording rec;
  std::vector<std::string> errors;
  REQUIRE(load_recording(dir.file("can.log"), dir.file("gpio.log"), rec, errors));
  CHECK(errors.empty());
  const ReplayOut rp = run_replay(sc, rec);
  require_identical(*live, rp);
  // The status sets carry the recorded environment flags and the derived decode-reject flag.
  StatusAssembler sa(kIds);
  std::size_t warn = 0, rejects = 0;
  StatusReadback last;
  for (const TimedFrame& tf : rp.frames) {
    StatusReadback sb;
    if (tf.f.id == kIds.status && sa.push(tf.f, sb)) {
      warn += (sb.health_flags & health_flags::kCanErrorWarning) ? 1 : 0;
      rejects += (sb.health_flags & health_flags::kDecodeRejects) ? 1 : 0;
      last = sb;
    }
  }
  CHECK(last.trigger_faults == 1);  // the glitch, dropped before the engine, is counted
  CHECK(warn > 0);
  CHECK(rejects > 0);
}

TEST_CASE("streamed from its files, a recording with wire faults and health records replays bit-identically") {
  TempDir dir;
  const sim::ScenarioConfig sc = scenario(60.0, 7);
  const auto live = run_live(sc, dir, Faults::Some);
  RecordingStream rec;
  std::string err;
  REQUIRE(rec.open(dir.file("can.log"), dir.file("gpio.log"), kIds, err));
  REQUIRE(rec.ordered());
  const ReplayOut rp = run_replay(sc, rec);
  require_identical(*live, rp);
  CHECK(rp.health_used == rec.health_records());
  CHECK(rp.health_used > 50);
}

TEST_CASE("streamed from its files, edge logs without frames_before are merged by time") {
  TempDir dir;
  const sim::ScenarioConfig sc = scenario(30.0, 3);
  const auto live = run_live(sc, dir, Faults::None);
  // The edge log without its last column.
  std::ifstream in(dir.file("gpio.log"));
  std::ofstream out(dir.file("gpio_by_time.log"));
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != '#') line = line.substr(0, line.rfind(' '));
    out << line << '\n';
  }
  out.close();
  RecordingStream rec;
  std::string err;
  REQUIRE(rec.open(dir.file("can.log"), dir.file("gpio_by_time.log"), kIds, err));
  REQUIRE_FALSE(rec.ordered());
  REQUIRE(rec.streamable());
  const ReplayOut rp = run_replay(sc, rec);
  require_identical(*live, rp);
}

TEST_CASE("edge logs without frames_before are merged by time") {
  TempDir dir;
  const sim::ScenarioConfig sc = scenario(30.0, 3);
  const auto live = run_live(sc, dir, Faults::None);
  Recording rec;
  std::vector<std::string> errors;
  REQUIRE(load_recording(dir.file("can.log"), dir.file("gpio.log"), rec, errors));
  for (GpioEdge& e : rec.edges) e.has_frames_before = false;
  rec.ordered = false;
  const ReplayOut rp = run_replay(sc, rec);
  require_identical(*live, rp);
}

TEST_CASE("the recorded pipeline matches feeding the decoded events straight to an engine") {
  // The assembler must not change the events: the same scenario, each event
  // put through the wire codec on its own and fed in the simulator's order.
  const sim::ScenarioConfig sc = scenario(60.0, 11);
  TempDir dir;
  const auto live = run_live(sc, dir, Faults::None);

  RecordingSink direct;
  core::Engine engine(sim::engine_config(sc), direct);
  sim::Scenario scen(sc);
  Encoder enc(kIds);
  Decoder dec(kIds);
  hal::InputEvent ev;
  std::uint32_t latest = 0;
  while (scen.next(ev)) {
    hal::InputEvent q = ev;
    if (ev.kind == hal::InputEvent::Kind::Classical) {
      REQUIRE(dec.decode(enc.classical(ev.classical), quantise_can_time(ev.classical.t), hal::TimeSource::Kernel,
                         latest, q) == Reject::None);
    } else if (ev.kind == hal::InputEvent::Kind::Readout) {
      REQUIRE(dec.decode(enc.readout(ev.readout), quantise_can_time(ev.readout.t_rx), hal::TimeSource::Kernel, latest,
                         q) == Reject::None);
    } else {
      q.trigger.time_source = hal::TimeSource::Kernel;
      latest = ev.trigger.seq;
    }
    engine.on_event(q);
  }
  engine.flush();
  REQUIRE(direct.fused.size() == live->sink.fused.size());
  REQUIRE(direct.shots.size() == live->sink.shots.size());
  std::size_t bad = 0;
  for (std::size_t i = 0; i < direct.fused.size(); ++i) bad += same_bits(direct.fused[i], live->sink.fused[i]) ? 0 : 1;
  for (std::size_t i = 0; i < direct.shots.size(); ++i) bad += same_bits(direct.shots[i], live->sink.shots[i]) ? 0 : 1;
  CHECK(bad == 0);
}

TEST_CASE("record_events writes a replayable recording of a scenario") {
  TempDir dir;
  const sim::ScenarioConfig sc = scenario(20.0, 5);
  RecordingWriter w;
  std::string err;
  REQUIRE(w.open(dir.file("can.log"), dir.file("gpio.log"), "", "vcan0", err));
  sim::Scenario scen(sc);
  const RecordStats st = record_events(scen, kIds, trigger_for(sc), w);
  REQUIRE(w.close(err));
  CHECK(st.edges == 20);
  CHECK(st.frames == 4001 + 20);
  Recording rec;
  std::vector<std::string> errors;
  REQUIRE(load_recording(dir.file("can.log"), dir.file("gpio.log"), rec, errors));
  CHECK(errors.empty());
  CHECK(rec.frames.size() == st.frames);
  CHECK(rec.edges.size() == st.edges);
  CHECK(rec.health.empty());
  const ReplayOut rp = run_replay(sc, rec);
  CHECK(rp.sink.fused.size() == 4001);
  CHECK(rp.sink.shots.size() == 20);
  CHECK(rp.health_used == 0);
}

TEST_CASE("FD batch frames: replay of a recording is bit-identical to the live run") {
  TempDir dir;
  const sim::ScenarioConfig sc = scenario(60.0, 42);
  WireOptions wire;
  wire.batch = 8;
  wire.batch_age_us = 30;
  const auto live = run_live(sc, dir, Faults::None, wire);
  const DecodeCounters& dc = live->pipe().assembler().decode_counters();
  // 60 s at the scenario's rate in batches of 8: every sample went in a batch frame.
  CHECK(dc.batch_samples == live->pipe().engine().counters().classical_received);
  CHECK(dc.batch_frames * 8 >= dc.batch_samples);
  CHECK(dc.batch_frames > 1000);
  CHECK(dc.rejected_total() == 0);
  REQUIRE(live->sink.shots.size() > 50);
  // The receiver's stamps t_rx - age - (n - 1 - i) * period are the samples'
  // own (microsecond) times: the scenario samples on a fixed grid.
  sim::Scenario scen(sc);
  hal::InputEvent ev;
  std::size_t k = 0, off_grid = 0;
  while (scen.next(ev)) {
    if (ev.kind != hal::InputEvent::Kind::Classical) continue;
    if (k < live->sink.fused.size() && live->sink.fused[k].t != quantise_can_time(ev.classical.t)) ++off_grid;
    ++k;
  }
  CHECK(k == live->sink.fused.size());
  CHECK(off_grid == 0);

  Recording rec;
  std::vector<std::string> errors;
  REQUIRE(load_recording(dir.file("can.log"), dir.file("gpio.log"), rec, errors));
  CHECK(errors.empty());
  std::size_t fd = 0;
  for (const CandumpRecord& r : rec.frames) fd += is_fd(r.frame) ? 1 : 0;
  CHECK(fd == dc.batch_frames);
  require_identical(*live, run_replay(sc, rec));
  CHECK(run_replay(sc, rec).dc.batch_samples == dc.batch_samples);
}

TEST_CASE("FD batch frames with wire faults replay bit-identically") {
  TempDir dir;
  const sim::ScenarioConfig sc = scenario(60.0, 7);
  WireOptions wire;
  wire.batch = 5;
  wire.batch_age_us = 0;
  const auto live = run_live(sc, dir, Faults::Some, wire);
  const DecodeCounters& dc = live->pipe().assembler().decode_counters();
  CHECK(dc.rejected[static_cast<int>(Reject::BadCrc)] > 0);
  CHECK(dc.rejected[static_cast<int>(Reject::WrongDlc)] > 0);
  CHECK(dc.rejected[static_cast<int>(Reject::BadCounter)] > 0);
  CHECK(dc.classical_gaps > 0);
  Recording rec;
  std::vector<std::string> errors;
  REQUIRE(load_recording(dir.file("can.log"), dir.file("gpio.log"), rec, errors));
  CHECK(errors.empty());
  require_identical(*live, run_replay(sc, rec));
}
