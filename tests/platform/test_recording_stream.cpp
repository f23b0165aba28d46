// The streamed recording (recording_stream.hpp, log_reader.hpp) against the
// loaded one: the same lines, the same bad-line reports, the same items in
// the same order (recorded order, and the merge by time with its ties), the
// same health records.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "qfusion/protocol/log_reader.hpp"
#include "qfusion/protocol/recording.hpp"
#include "qfusion/protocol/recording_stream.hpp"
#include "rng.hpp"

using namespace qfusion::protocol;
namespace fs = std::filesystem;
namespace hal = qfusion::hal;
using qfusion::testsupport::Rng;

namespace {

const FrameIds kIds{};

struct StreamDir {
  fs::path path;
  StreamDir() {
    static int n = 0;
    path = fs::temp_directory_path() / ("qfusion-stream-test-" + std::to_string(::getpid()) + "-" + std::to_string(n++));
    fs::create_directories(path);
  }
  ~StreamDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string write(const char* name, const std::string& text) const {
    const std::string p = (path / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
};

// What the engine side can tell apart of an item.
struct ItemKey {
  int kind;
  hal::TimeNs t;
  std::uint32_t id;
  std::uint8_t d0;
  std::uint32_t seq;
  int edge_type;
  bool operator==(const ItemKey& o) const {
    return kind == o.kind && t == o.t && id == o.id && d0 == o.d0 && seq == o.seq && edge_type == o.edge_type;
  }
};

ItemKey key_of(const AssembledItem& it) {
  if (it.kind == AssembledItem::Kind::Frame) return {0, it.t, it.frame.id, it.frame.data[0], 0, -1};
  return {1, it.t, 0, 0, it.edge.seq, static_cast<int>(it.edge.type)};
}

std::vector<ItemKey> loaded_items(const std::string& can, const std::string& gpio, bool* ordered = nullptr) {
  Recording rec;
  std::vector<std::string> errors;
  REQUIRE(load_recording(can, gpio, rec, errors));
  if (ordered != nullptr) *ordered = rec.ordered;
  EventAssembler a(kIds, TriggerConfig{});
  std::vector<ItemKey> out;
  replay_recording(rec, a, [&](const AssembledItem& it) { out.push_back(key_of(it)); });
  return out;
}

std::vector<ItemKey> streamed_items(RecordingStream& s) {
  EventAssembler a(kIds, TriggerConfig{});
  std::vector<ItemKey> out;
  REQUIRE(s.replay(a, [&](const AssembledItem& it) { out.push_back(key_of(it)); }));
  return out;
}

std::string candump_line(hal::TimeNs t_us, std::uint32_t id, std::uint8_t d0) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%lld.%06lld) vcan0 %03X#%02X00000000000000\n", static_cast<long long>(t_us / 1000000),
                static_cast<long long>(t_us % 1000000), static_cast<unsigned>(id), static_cast<unsigned>(d0));
  return buf;
}

// A hand-made pair of logs without frames_before, in time order, where many
// frames and edges share a microsecond: classical frames (rank 0), readout
// and unknown frames (rank 2), edges (rank 1), a few bad lines and comments.
struct TiedLogs {
  std::string can, gpio;
  int three_way_ties = 0;  // microseconds with a rank-0 frame, an edge and a rank-2 frame
};

TiedLogs tied_logs(std::uint64_t seed, int n) {
  Rng rng(seed);
  TiedLogs L;
  L.gpio = kEdgeLogHeader;
  hal::TimeNs t_us = 1'000'000;
  std::uint32_t seq = 0;
  hal::TimeNs last_edge = 0;
  const std::uint32_t ids[] = {kIds.classical, kIds.classical_batch, kIds.readout[0], kIds.readout[1], 0x123};
  for (int i = 0; i < n; ++i) {
    t_us += rng.integer(0, 2) == 0 ? 1 : 0;  // two of three lines share the previous microsecond
    bool rank0 = false, rank2 = false, edge = false;
    const int k = static_cast<int>(rng.integer(1, 4));
    for (int j = 0; j < k; ++j) {
      const std::uint32_t id = ids[rng.integer(0, 4)];
      (id == kIds.classical || id == kIds.classical_batch ? rank0 : rank2) = true;
      L.can += candump_line(t_us, id, static_cast<std::uint8_t>(i * 4 + j));
    }
    if (rng.integer(0, 3) == 0) {
      // An edge on the microsecond (tied with the frames) or just after it.
      hal::TimeNs t_ns = t_us * 1000 + (rng.integer(0, 1) == 0 ? 0 : 500);
      if (t_ns < last_edge) t_ns = last_edge;  // the edge log in time order too
      last_edge = t_ns;
      edge = t_ns == t_us * 1000;
      char buf[96];
      std::snprintf(buf, sizeof buf, "%lld gpiochip0 0 %s %u\n", static_cast<long long>(t_ns),
                    seq % 2 == 0 ? "rising" : "falling", seq / 2);
      L.gpio += buf;
      ++seq;
    }
    if (i % 97 == 50) L.can += "garbage line\n";
    if (i % 131 == 7) L.gpio += "# a comment\nnot an edge\n";
    if (rank0 && rank2 && edge) ++L.three_way_ties;
  }
  return L;
}

}  // namespace

TEST_CASE("LineReader splits a file as std::getline does") {
  StreamDir dir;
  Rng rng(20261218);
  std::string text;
  for (int i = 0; i < 20000; ++i) {
    const int len = static_cast<int>(rng.integer(0, 300));
    for (int j = 0; j < len; ++j) text.push_back(static_cast<char>(rng.integer(0, 255) == 10 ? 'x' : rng.integer(0, 255)));
    if (rng.integer(0, 9) == 0) text += "\r";
    text += "\n";
  }
  text += "last line without a newline";
  const std::string path = dir.write("lines.txt", text);
  std::vector<std::string> expected;
  {
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) expected.push_back(line);
  }
  LineReader r;
  std::string err;
  REQUIRE(r.open(path, "test log", err));
  std::string_view line;
  bool cut = false;
  std::size_t n = 0, bad = 0;
  while (r.next(line, cut)) {
    REQUIRE(n < expected.size());
    bad += (line == expected[n] && !cut) ? 0 : 1;
    ++n;
  }
  CHECK(n == expected.size());
  CHECK(bad == 0);
  CHECK(r.line_number() == expected.size());
  CHECK_FALSE(r.failed());
  CHECK(text.size() > 2 * 64 * 1024);  // the buffer refilled many times
}

TEST_CASE("an overlong log line is cut, reported by number and the rest of it dropped") {
  StreamDir dir;
  const std::string good = "(1.000001) vcan0 100#0000000000000000";
  std::string text = good + "\n";
  text += std::string(kMaxLogLine, ' ') + "\n";  // exactly the limit: blank, skipped
  text += good + std::string(kMaxLogLine, ' ') + "\n";  // a frame, but too long
  text += "#" + std::string(200000, 'c') + "\n";        // a comment over several buffers: skipped
  text += std::string(100000, 'z') + "\n";              // garbage over several buffers
  text += good;                                          // line 6, no newline
  const std::string path = dir.write("long.log", text);
  CandumpReader r;
  std::vector<std::string> errors;
  r.set_error_sink([&](const std::string& e) { errors.push_back(e); });
  std::string err;
  REQUIRE(r.open(path, "candump log", err));
  CandumpRecord rec;
  int frames = 0;
  while (r.next(rec)) {
    ++frames;
    CHECK(rec.frame.id == 0x100);
    CHECK(rec.t == 1'000'001'000);
  }
  CHECK(frames == 2);
  REQUIRE(errors.size() == 2);
  CHECK(errors[0] == "line 3: longer than 4096 characters");
  CHECK(errors[1] == "line 5: longer than 4096 characters");
  CHECK(r.errors() == 2);
  CHECK(r.records() == 2);
}

TEST_CASE("the streamed readers report the loaded readers' records and bad lines") {
  StreamDir dir;
  const TiedLogs L = tied_logs(11, 3000);
  const std::string can = dir.write("can.log", L.can);
  const std::string gpio = dir.write("gpio.log", L.gpio);
  CandumpLog loaded;
  std::string err;
  REQUIRE(read_candump_file(can, loaded, err));
  CandumpReader r;
  std::vector<std::string> errors;
  r.set_error_sink([&](const std::string& e) { errors.push_back(e); });
  REQUIRE(r.open(can, "candump log", err));
  CandumpRecord rec;
  std::size_t n = 0, bad = 0;
  while (r.next(rec)) {
    REQUIRE(n < loaded.records.size());
    const CandumpRecord& x = loaded.records[n++];
    bad += (x.t == rec.t && x.frame.id == rec.frame.id && std::memcmp(x.frame.data, rec.frame.data, 8) == 0) ? 0 : 1;
  }
  CHECK(n == loaded.records.size());
  CHECK(bad == 0);
  CHECK(errors == loaded.errors);
  CHECK(loaded.errors.size() > 10);

  EdgeLog edges;
  REQUIRE(read_edge_log_file(gpio, edges, err));
  EdgeLogReader g;
  std::vector<std::string> gerrors;
  g.set_error_sink([&](const std::string& e) { gerrors.push_back(e); });
  REQUIRE(g.open(gpio, "GPIO edge log", err));
  GpioEdge e;
  n = 0;
  bad = 0;
  while (g.next(e)) {
    REQUIRE(n < edges.edges.size());
    const GpioEdge& x = edges.edges[n++];
    bad += (x.t == e.t && x.seq == e.seq && x.type == e.type) ? 0 : 1;
  }
  CHECK(n == edges.edges.size());
  CHECK(bad == 0);
  CHECK(gerrors == edges.errors);
  CHECK(edges.errors.size() > 5);
}

TEST_CASE("a log merged by time streams in the loaded sort's order, ties by rank and file order") {
  StreamDir dir;
  const TiedLogs L = tied_logs(5, 6000);
  REQUIRE(L.three_way_ties > 100);  // the rule for ties is exercised, not only the times
  const std::string can = dir.write("can.log", L.can);
  const std::string gpio = dir.write("gpio.log", L.gpio);
  bool ordered = true;
  const std::vector<ItemKey> want = loaded_items(can, gpio, &ordered);
  REQUIRE_FALSE(ordered);

  RecordingStream s;
  std::vector<std::string> errors;
  s.set_error_sink([&](const std::string& e) { errors.push_back(e); });
  std::string err;
  REQUIRE(s.open(can, gpio, kIds, err));
  CHECK_FALSE(s.ordered());
  REQUIRE(s.streamable());
  const std::vector<ItemKey> got = streamed_items(s);
  REQUIRE(got.size() == want.size());
  std::size_t first_bad = got.size();
  for (std::size_t i = 0; i < got.size() && first_bad == got.size(); ++i) {
    if (!(got[i] == want[i])) first_bad = i;
  }
  CHECK(first_bad == got.size());
  CHECK(s.frames() + s.edges() == got.size());
  // Each bad line once, with its file's name, as load_recording words it.
  Recording rec;
  std::vector<std::string> loaded_errors;
  REQUIRE(load_recording(can, gpio, rec, loaded_errors));
  std::sort(errors.begin(), errors.end());
  std::sort(loaded_errors.begin(), loaded_errors.end());
  CHECK(errors == loaded_errors);
  CHECK(s.bad_lines() == loaded_errors.size());
}

TEST_CASE("a log merged by time that is out of time order is not streamable") {
  StreamDir dir;
  const TiedLogs L = tied_logs(9, 500);
  SECTION("a frame back in time") {
    const std::string can = dir.write("can.log", L.can + candump_line(999'999, kIds.readout[0], 1));
    const std::string gpio = dir.write("gpio.log", L.gpio);
    RecordingStream s;
    std::string err;
    REQUIRE(s.open(can, gpio, kIds, err));
    CHECK_FALSE(s.streamable());
  }
  SECTION("an edge back in time") {
    const std::string can = dir.write("can.log", L.can);
    const std::string gpio = dir.write("gpio.log", L.gpio + "5 gpiochip0 0 rising 99\n");
    RecordingStream s;
    std::string err;
    REQUIRE(s.open(can, gpio, kIds, err));
    CHECK_FALSE(s.streamable());
  }
  SECTION("in time order") {
    RecordingStream s;
    std::string err;
    REQUIRE(s.open(dir.write("can.log", L.can), dir.write("gpio.log", L.gpio), kIds, err));
    CHECK(s.streamable());
  }
}

TEST_CASE("a recorded order (frames_before) streams as loaded, health records in file order") {
  StreamDir dir;
  // Edges before frames 0, 2, 2 and after the last; health records between.
  std::string can;
  for (int i = 0; i < 5; ++i) can += candump_line(1'000'000 + 10 * i, i % 2 == 0 ? kIds.classical : kIds.readout[0], static_cast<std::uint8_t>(i));
  std::string gpio = kEdgeLogHeader;
  gpio += "1000000000 gpiochip0 0 rising 0 0\n";
  gpio += "900000000 gpiochip0 0 health 3 0\n";  // a health record's time is not an order
  gpio += "1000015000 gpiochip0 0 falling 0 2\n";
  gpio += "1000016000 gpiochip0 0 rising 1 2\n";
  gpio += "1000017000 gpiochip0 0 health 16 3\n";
  gpio += "1000090000 gpiochip0 0 falling 1 5\n";
  gpio += "1000091000 gpiochip0 0 health 1 5\n";
  const std::string c = dir.write("can.log", can);
  const std::string g = dir.write("gpio.log", gpio);
  bool ordered = false;
  const std::vector<ItemKey> want = loaded_items(c, g, &ordered);
  REQUIRE(ordered);
  RecordingStream s;
  std::string err;
  REQUIRE(s.open(c, g, kIds, err));
  CHECK(s.ordered());
  CHECK(s.edges() == 4);
  CHECK(s.health_records() == 3);
  const std::vector<ItemKey> got = streamed_items(s);
  CHECK(got == want);
  REQUIRE(got.size() == 9);
  CHECK(got[0].kind == 1);
  CHECK(got[3].kind == 1);
  CHECK(got[4].kind == 1);
  CHECK(got[8].kind == 1);
  std::uint16_t h = 0;
  std::vector<std::uint16_t> health;
  while (s.next_health(h)) health.push_back(h);
  CHECK(health == std::vector<std::uint16_t>{3, 16, 1});
  CHECK_FALSE(s.next_health(h));

  SECTION("frames_before going backwards: merged by time, as loaded") {
    const std::string g2 = dir.write("gpio2.log", std::string(kEdgeLogHeader) + "1000000000 gpiochip0 0 rising 0 3\n" +
                                                      "1000015000 gpiochip0 0 falling 0 1\n");
    bool o = true;
    const std::vector<ItemKey> w2 = loaded_items(c, g2, &o);
    CHECK_FALSE(o);
    RecordingStream s2;
    REQUIRE(s2.open(c, g2, kIds, err));
    CHECK_FALSE(s2.ordered());
    CHECK(streamed_items(s2) == w2);
  }
}

TEST_CASE("the strict check reports every bad line of both logs") {
  StreamDir dir;
  const TiedLogs L = tied_logs(3, 1000);
  const std::string can = dir.write("can.log", L.can);
  const std::string gpio = dir.write("gpio.log", L.gpio);
  Recording rec;
  std::vector<std::string> loaded_errors;
  REQUIRE(load_recording(can, gpio, rec, loaded_errors));
  RecordingStream s;
  std::vector<std::string> errors;
  s.set_error_sink([&](const std::string& e) { errors.push_back(e); });
  std::string err;
  REQUIRE(s.open(can, gpio, kIds, err));
  CHECK(s.check_lines() == loaded_errors.size());
  CHECK(errors == loaded_errors);
  CHECK(loaded_errors.size() > 10);
}
