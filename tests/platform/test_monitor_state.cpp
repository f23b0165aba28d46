// qfusion-monitor's frame-to-state model (platform/monitor): frames made by
// the protocol's Encoder, as qfusiond sends them, and damaged copies.
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>

#include "qfusion/monitor/monitor_state.hpp"
#include "qfusion/monitor/playback_clock.hpp"
#include "qfusion/monitor/screen_layout.hpp"

using namespace qfusion;
using monitor::MonitorModel;

namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kStale = 1000 * kMs;

hal::FusedOutput fused(double accel) {
  hal::FusedOutput o{};
  o.accel = accel;
  o.accel_sigma = 1e-4;
  o.flags = hal::fused_flags::kBiasConverged;
  return o;
}

struct StatusSet {
  protocol::CanFrame f[protocol::Encoder::kStatusFrames];
};

StatusSet status(protocol::Encoder& enc, hal::ShotDecision d, double bias, std::uint16_t health = 0) {
  hal::ShotStatus st{};
  st.decision = d;
  st.fringe = 7;
  st.bias = bias;
  st.bias_sigma = 2e-6;
  core::EngineCounters c{};
  StatusSet s{};
  REQUIRE(enc.status(st, c, health, s.f) == protocol::Encoder::kStatusFrames);
  return s;
}

void feed(MonitorModel& m, const StatusSet& s, std::int64_t t) {
  for (const auto& f : s.f) m.on_frame(f, t);
}

}  // namespace

TEST_CASE("monitor model counts fused frames, status sets and decisions by reason") {
  const protocol::FrameIds ids{};
  protocol::Encoder enc(ids);
  MonitorModel m(ids, kStale);
  for (int i = 0; i < 30; ++i) m.on_frame(enc.fused(fused(0.001 * i)), i * 5 * kMs);
  feed(m, status(enc, hal::ShotDecision::Accepted, 1.5e-3), 150 * kMs);
  feed(m, status(enc, hal::ShotDecision::RejectedAmbiguous, 1.6e-3), 160 * kMs);
  feed(m, status(enc, hal::ShotDecision::RejectedAmbiguous, 1.7e-3, protocol::health_flags::kWatchdog), 170 * kMs);
  const auto& s = m.state();
  CHECK(s.counts.frames == 30 + 12);
  CHECK(s.counts.fused == 30);
  CHECK(s.counts.status_frames == 12);
  CHECK(s.counts.status_sets == 3);
  CHECK(s.counts.decisions[static_cast<int>(hal::ShotDecision::Accepted)] == 1);
  CHECK(s.counts.decisions[static_cast<int>(hal::ShotDecision::RejectedAmbiguous)] == 2);
  CHECK(s.counts.bad_total() == 0);
  CHECK(s.counts.fused_gaps == 0);
  // The last set's values, as the codec decodes them (bias LSB 1e-9 m/s^2).
  CHECK(s.last_status.bias == Approx(1.7e-3).margin(1e-9));
  CHECK(s.last_status.health_flags == protocol::health_flags::kWatchdog);
  CHECK(s.last_fused.accel == Approx(0.029).margin(1e-6));
  CHECK(s.last_fused.flags == hal::fused_flags::kBiasConverged);
  CHECK(s.shots.size() == 3);
  CHECK(s.shots.newest().decision == hal::ShotDecision::RejectedAmbiguous);
}

TEST_CASE("monitor model counts bad frames and does not take their values") {
  const protocol::FrameIds ids{};
  protocol::Encoder enc(ids);
  MonitorModel m(ids, kStale);
  m.on_frame(enc.fused(fused(1.0)), 0);
  auto bad = enc.fused(fused(2.0));
  bad.data[7] ^= 0x01;  // CRC
  m.on_frame(bad, kMs);
  auto short_frame = enc.fused(fused(3.0));
  short_frame.dlc = 6;
  m.on_frame(short_frame, 2 * kMs);
  CHECK(m.state().counts.bad_fused == 2);
  CHECK(m.state().counts.fused == 1);
  CHECK(m.state().last_fused.accel == Approx(1.0).margin(1e-6));

  // A status set with a damaged m1: the frame and the set are counted, no set decoded.
  auto s = status(enc, hal::ShotDecision::Accepted, 1e-3);
  s.f[1].data[2] ^= 0x40;
  feed(m, s, 3 * kMs);
  CHECK(m.state().counts.bad_status == 1);
  CHECK(m.state().counts.broken_sets == 1);  // once, not once per refused frame of the set
  CHECK(m.state().counts.status_sets == 0);
  CHECK_FALSE(m.state().have_status);
  // Frames on other ids are ignored, counted apart.
  protocol::CanFrame other{};
  other.id = 0x123;
  other.dlc = 8;
  m.on_frame(other, 4 * kMs);
  CHECK(m.state().counts.other_ids == 1);
  CHECK(m.state().counts.bad_total() == m.state().counts.bad_fused + 1 + m.state().counts.broken_sets);
}

TEST_CASE("monitor model does not count the partial set it joins in as broken") {
  const protocol::FrameIds ids{};
  protocol::Encoder enc(ids);
  MonitorModel m(ids, kStale);
  const auto first = status(enc, hal::ShotDecision::Accepted, 1e-3);
  m.on_frame(first.f[2], 0);  // joined after m0, m1
  m.on_frame(first.f[3], 0);
  feed(m, status(enc, hal::ShotDecision::Accepted, 1e-3), kMs);
  CHECK(m.state().counts.broken_sets == 0);
  CHECK(m.state().counts.status_sets == 1);
  // Once joined, a set missing its m2 is broken.
  const auto s = status(enc, hal::ShotDecision::Accepted, 1e-3);
  m.on_frame(s.f[0], 2 * kMs);
  m.on_frame(s.f[1], 2 * kMs);
  m.on_frame(s.f[3], 2 * kMs);
  CHECK(m.state().counts.broken_sets == 1);
  CHECK(m.state().counts.status_sets == 1);
}

TEST_CASE("monitor model counts fused frames missing by the rolling counter") {
  const protocol::FrameIds ids{};
  protocol::Encoder enc(ids);
  MonitorModel m(ids, kStale);
  m.on_frame(enc.fused(fused(0.0)), 0);
  for (int i = 0; i < 3; ++i) (void)enc.fused(fused(0.0));  // sent, never received
  m.on_frame(enc.fused(fused(0.0)), kMs);
  m.on_frame(enc.fused(fused(0.0)), 2 * kMs);
  CHECK(m.state().counts.fused_gaps == 3);
}

TEST_CASE("monitor model is stale before any frame and after stale_after without one") {
  const protocol::FrameIds ids{};
  protocol::Encoder enc(ids);
  MonitorModel m(ids, kStale);
  CHECK(m.stale(0));
  CHECK(m.age_ns(5 * kStale) == 0);
  m.on_frame(enc.fused(fused(0.0)), 10 * kMs);
  CHECK_FALSE(m.stale(10 * kMs));
  CHECK_FALSE(m.stale(10 * kMs + kStale));  // exactly stale_after: not yet
  CHECK(m.stale(10 * kMs + kStale + 1));
  CHECK(m.age_ns(510 * kMs) == 500 * kMs);
  CHECK(m.age_ns(0) == 0);  // a clock behind the last frame: never negative
  // A bad frame is not a sign of life.
  auto bad = enc.fused(fused(0.0));
  bad.data[7] ^= 0xFF;
  m.on_frame(bad, 2 * kStale);
  CHECK(m.stale(2 * kStale));
}

TEST_CASE("monitor trace and shot rings keep the newest values when they wrap") {
  const protocol::FrameIds ids{};
  protocol::Encoder enc(ids);
  MonitorModel m(ids, kStale);
  const int n = static_cast<int>(monitor::kTraceLength) + 5;
  for (int i = 0; i < n; ++i) m.on_frame(enc.fused(fused(1e-3 * i)), i * kMs);
  const auto& tr = m.state().trace;
  REQUIRE(tr.size() == monitor::kTraceLength);
  CHECK(tr.at(0).accel == Approx(1e-3 * 5).margin(1e-6));  // the 5 oldest were overwritten
  CHECK(tr.at(0).t_ns == 5 * kMs);
  CHECK(tr.newest().accel == Approx(1e-3 * (n - 1)).margin(1e-6));
  for (int i = 0; i < static_cast<int>(monitor::kShotHistory) + 2; ++i)
    feed(m, status(enc, hal::ShotDecision::Accepted, 1e-6 * i), 0);
  REQUIRE(m.state().shots.size() == monitor::kShotHistory);
  CHECK(m.state().shots.at(0).bias == Approx(2e-6).margin(1e-9));
}

TEST_CASE("playback clock plays the log at its speed and holds it while paused") {
  monitor::PlaybackClock c(100 * kMs, 0, 2.0);
  CHECK(c.log_now(0) == 100 * kMs);
  CHECK(c.log_now(1000 * kMs) == 2100 * kMs);
  CHECK(c.wall_at(2100 * kMs) == 1000 * kMs);
  c.toggle_pause(1000 * kMs);
  CHECK(c.paused());
  CHECK(c.log_now(5000 * kMs) == 2100 * kMs);
  c.toggle_pause(5000 * kMs);
  CHECK(c.log_now(5500 * kMs) == 3100 * kMs);  // resumed where it stopped
  monitor::PlaybackClock bad(0, 0, -1.0);
  CHECK(bad.speed() == 1.0);
}

TEST_CASE("monitor screen fits the terminal and asks for a larger one when small") {
  const protocol::FrameIds ids{};
  protocol::Encoder enc(ids);
  MonitorModel m(ids, kStale);
  for (int i = 0; i < 3; ++i) m.on_frame(enc.fused(fused(0.5)), i * kMs);
  monitor::ScreenInfo info;
  info.source = "vcan0";
  for (const auto& [cols, rows] : {std::pair{40, 10}, std::pair{80, 24}, std::pair{120, 40}, std::pair{0, 0}}) {
    const auto lines = monitor::screen_lines(m.state(), info, cols, rows);
    REQUIRE(static_cast<int>(lines.size()) == rows);
    for (const auto& l : lines) CHECK(static_cast<int>(l.size()) <= cols);
    if (rows > 0 && (cols < monitor::kMinColumns || rows < monitor::kMinRows))
      CHECK(lines[0].find("too small") != std::string::npos);
  }
  const auto lines = monitor::screen_lines(m.state(), info, 120, 40);
  CHECK(lines[1].find("fused 3 ") != std::string::npos);
  CHECK(lines.back().find("q quit") != std::string::npos);
}
