// The fused output's decimation ([output] decimation, pipeline::FusedDecimator):
// the filter itself (boxcar mean: DC gain 1, null at the output rate, group
// delay (N-1)/2, sigma and flags per block), and qfusiond's data path
// (pipeline::Pipeline) against qfusion-replay's (protocol::Replayer with
// pipeline::ReplayDecimation): bit-identical frames with decimation on, and
// each decimated frame is the mean of the N per-sample outputs of the same
// session run undecimated.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

#include "qfusion/pipeline/fused_decimator.hpp"
#include "qfusion/pipeline/replay_decimation.hpp"
#include "qfusion/protocol/recording.hpp"
#include "qfusion/protocol/replay.hpp"
#include "qfusion/protocol/wire_feed.hpp"
#include "qfusion/sim/scenario.hpp"
#include "bit_equal.hpp"
#include "live_run.hpp"

using namespace qfusion;
using pipeline::FusedDecimator;
using testsupport::LiveRun;
using testsupport::TimedFrame;

namespace {

constexpr double kPi = 3.14159265358979323846;

hal::FusedOutput out_at(std::uint32_t k, double accel, double sigma = 1e-4, std::uint16_t flags = 0) {
  hal::FusedOutput o;
  o.t = 1'000'000 + static_cast<hal::TimeNs>(k) * 250'000;
  o.seq = k;
  o.accel = accel;
  o.accel_sigma = sigma;
  o.bias = 1e-3 * k;
  o.velocity = 0.5 * k;
  o.flags = flags;
  return o;
}

// The decimated outputs of a sequence.
std::vector<hal::FusedOutput> decimate(std::uint32_t n, const std::vector<double>& a) {
  FusedDecimator d(n);
  std::vector<hal::FusedOutput> r;
  for (std::uint32_t k = 0; k < a.size(); ++k) {
    hal::FusedOutput o;
    if (d.push(out_at(k, a[k]), o)) r.push_back(o);
  }
  return r;
}

}  // namespace

TEST_CASE("fused decimation 1 passes every output through unchanged") {
  FusedDecimator d(1);
  for (std::uint32_t k = 0; k < 100; ++k) {
    const hal::FusedOutput in = out_at(k, std::sin(0.37 * k) * 1e-3 + 9.80665, 1e-4 + 1e-7 * k, k % 3 ? 0 : 4);
    hal::FusedOutput o;
    REQUIRE(d.push(in, o));
    CHECK(testsupport::same_bits(in, o));
  }
}

TEST_CASE("fused decimation N: one output per N, the block mean, mean sigma, OR of the flags, the last stamp") {
  FusedDecimator d(4);
  hal::FusedOutput o;
  o.accel = -7.0;  // untouched until a block completes
  CHECK_FALSE(d.push(out_at(0, 1.0, 1e-4, 0), o));
  CHECK_FALSE(d.push(out_at(1, 2.0, 2e-4, 1), o));
  CHECK_FALSE(d.push(out_at(2, 4.0, 3e-4, 0), o));
  CHECK(o.accel == -7.0);
  CHECK(d.pending() == 3);
  REQUIRE(d.push(out_at(3, 9.0, 6e-4, 8), o));
  CHECK(o.accel == 4.0);                       // (1 + 2 + 4 + 9) / 4
  CHECK(o.accel_sigma == Approx(3e-4).epsilon(1e-15));
  CHECK(o.flags == 9);
  CHECK(o.seq == 3);
  CHECK(o.t == out_at(3, 0).t);
  CHECK(o.velocity == out_at(3, 0).velocity);
  CHECK(d.pending() == 0);
  // The next block starts afresh: no memory of the last one.
  for (std::uint32_t k = 4; k < 7; ++k) CHECK_FALSE(d.push(out_at(k, 100.0), o));
  REQUIRE(d.push(out_at(7, 100.0), o));
  CHECK(o.accel == 100.0);
  CHECK(o.flags == 0);
}

TEST_CASE("fused decimation: a non-finite output makes its block not available, the next block is clean") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto r = decimate(5, {1, 1, nan, 1, 1, 2, 2, 2, 2, 2});
  REQUIRE(r.size() == 2);
  CHECK(std::isnan(r[0].accel));
  CHECK(r[1].accel == 2.0);
}

TEST_CASE("fused decimation: the boxcar's response, DC gain 1, null at the output rate, group delay (N-1)/2") {
  const std::uint32_t n = 20;  // 4 kHz -> 200 Hz
  const double fs = 4000.0;
  const std::size_t len = 20 * 400;
  std::vector<double> dc(len, 9.80665), null(len), half(len), ramp(len);
  const double f_null = fs / n, f_half = fs / (2.0 * n);
  for (std::size_t k = 0; k < len; ++k) {
    null[k] = std::sin(2 * kPi * f_null * static_cast<double>(k) / fs + 0.3);
    half[k] = std::cos(2 * kPi * f_half * static_cast<double>(k) / fs);
    ramp[k] = 1e-3 * static_cast<double>(k);
  }
  for (const auto& o : decimate(n, dc)) CHECK(o.accel == Approx(9.80665).epsilon(1e-15));
  // A sinusoid at the output rate: one whole period per block, nulled
  // (rounding of 20 terms of size 1: well below 1e-12).
  for (const auto& o : decimate(n, null)) CHECK(std::fabs(o.accel) < 1e-12);
  // At half the output rate |H| = |sin(pi/2) / (N sin(pi/(2N)))|; blocks
  // alternate in sign, each the sinusoid's value at the block centre times |H|.
  const double h = 1.0 / (n * std::sin(kPi / (2.0 * n)));
  const auto rh = decimate(n, half);
  REQUIRE(rh.size() == len / n);
  for (std::size_t b = 0; b < rh.size(); ++b) {
    const double centre = static_cast<double>(b * n) + (n - 1) / 2.0;
    CHECK(rh[b].accel == Approx(h * std::cos(2 * kPi * f_half * centre / fs)).margin(1e-12));
  }
  // A ramp: the output lags its last sample by (N - 1) / 2 samples.
  const auto rr = decimate(n, ramp);
  for (const auto& o : rr) CHECK(o.accel == Approx(1e-3 * (o.seq - (n - 1) / 2.0)).margin(1e-12));
}

TEST_CASE("fused decimation: factors out of range are clamped to 1 .. kMaxFactor") {
  CHECK(FusedDecimator(0).factor() == 1);
  CHECK(FusedDecimator(7).factor() == 7);
  CHECK(FusedDecimator(1'000'000).factor() == FusedDecimator::kMaxFactor);
}

namespace {

namespace fs = std::filesystem;

struct Dir {
  fs::path path = fs::temp_directory_path() / ("qfusion-decim-test-" + std::to_string(::getpid()));
  Dir() { fs::create_directories(path); }
  ~Dir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const char* n) const { return (path / n).string(); }
};

sim::ScenarioConfig scenario() {
  sim::ScenarioConfig sc;
  sc.seed = 11;
  sc.duration_s = 20.0;
  sc.t_start_ns = 1'000'000'000;
  return sc;
}

protocol::TriggerConfig trigger_for(const sim::ScenarioConfig& sc) {
  protocol::TriggerConfig t;
  t.cycle_ns = static_cast<std::int64_t>(sc.atom.shot_period_s * 1e9);
  t.min_cycle_ns = 200'000'000;
  return t;
}

std::unique_ptr<LiveRun> live(const sim::ScenarioConfig& sc, std::uint32_t decimation, protocol::RecordingWriter* w) {
  pipeline::PipelineConfig pc{protocol::FrameIds{}, trigger_for(sc), sim::engine_config(sc)};
  pc.decimation = decimation;
  auto run = std::make_unique<LiveRun>(pc, w);
  sim::Scenario scen(sc);
  protocol::WireFeed feed(scen, protocol::FrameIds{}, "gpiochip0", 0);
  protocol::WireItem wi;
  while (feed.next(wi)) run->receive_item(wi);
  run->finish();
  run->stop_recording();
  return run;
}

bool same_frame(const protocol::CanFrame& a, const protocol::CanFrame& b) {
  return a.id == b.id && a.dlc == b.dlc && std::memcmp(a.data, b.data, sizeof a.data) == 0;
}

}  // namespace

TEST_CASE("decimated output: qfusion-replay's path gives qfusiond's frames bit for bit") {
  const sim::ScenarioConfig sc = scenario();
  const protocol::FrameIds ids{};
  for (std::uint32_t n : {1u, 7u, 20u}) {
    INFO("decimation " << n);
    Dir dir;
    protocol::RecordingWriter w;
    std::string err;
    REQUIRE(w.open(dir.file("can.log"), dir.file("gpio.log"), "", "vcan0", err));
    const auto run = live(sc, n, &w);
    REQUIRE(w.close(err));
    CHECK(run->pipe().decimation() == n);

    protocol::Recording rec;
    std::vector<std::string> errors;
    REQUIRE(protocol::load_recording(dir.file("can.log"), dir.file("gpio.log"), rec, errors));
    protocol::Replayer rp(sim::engine_config(sc), ids, trigger_for(sc));
    std::vector<TimedFrame> replayed;
    pipeline::ReplayDecimation rd(rp, ids, n, [&](hal::TimeNs t, const protocol::CanFrame& f) {
      replayed.push_back({t, f});
    }, nullptr);
    rp.run(rec);

    const std::uint64_t samples = run->pipe().engine().counters().classical_accepted;
    REQUIRE(samples > 3000);
    CHECK(run->pipe().fused_sent() == samples / n);
    CHECK(rd.fused_frames() == run->pipe().fused_sent());
    REQUIRE(replayed.size() == run->frames.size());
    std::size_t bad = 0, fused = 0, counter_steps = 0;
    std::uint32_t last_counter = 0;
    for (std::size_t i = 0; i < replayed.size(); ++i) {
      const bool same = same_frame(replayed[i].f, run->frames[i].f) && replayed[i].t == run->frames[i].t;
      bad += same ? 0 : 1;
      hal::FusedOutput o;
      if (protocol::decode_fused(run->frames[i].f, ids, o)) {
        // The 4-bit rolling counter steps by one per sent frame.
        if (fused > 0 && o.seq == ((last_counter + 1) & 0xF)) counter_steps++;
        last_counter = o.seq;
        fused++;
      }
    }
    CHECK(bad == 0);
    CHECK(fused == run->pipe().fused_sent());
    CHECK(counter_steps + 1 == fused);
  }
}

TEST_CASE("decimated output: each frame is the mean of its block of the undecimated run's outputs") {
  const sim::ScenarioConfig sc = scenario();
  const std::uint32_t n = 20;
  const auto full = live(sc, 1, nullptr);
  const auto dec = live(sc, n, nullptr);
  const auto& all = full->sink.fused;
  const auto& blocks = dec->sink.fused;
  REQUIRE(blocks.size() == all.size() / n);
  REQUIRE(blocks.size() > 100);
  std::size_t bad = 0;
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    double sa = 0, ss = 0;
    std::uint16_t fl = 0;
    for (std::size_t k = b * n; k < (b + 1) * n; ++k) {
      sa += all[k].accel;
      ss += all[k].accel_sigma;
      fl = static_cast<std::uint16_t>(fl | all[k].flags);
    }
    const hal::FusedOutput& o = blocks[b];
    const hal::FusedOutput& last = all[(b + 1) * n - 1];
    // Same sums in the same order: equal to the last bit.
    const bool ok = o.accel == sa / n && o.accel_sigma == ss / n && o.flags == fl && o.seq == last.seq && o.t == last.t;
    bad += ok ? 0 : 1;
  }
  CHECK(bad == 0);
}
