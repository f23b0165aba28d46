// candump log and GPIO edge log: writer/reader round trips, the formats
// can-utils produces, and hostile input (errors with line numbers, no crash).
#include <catch2/catch.hpp>

#include <random>
#include <sstream>
#include <string>

#include "candump_test_helpers.hpp"
#include "qfusion/protocol/candump.hpp"
#include "qfusion/protocol/gpio_log.hpp"

using namespace qfusion::protocol;
using qfusion::protocol::test::parse_err;
using qfusion::protocol::test::parse_ok;

TEST_CASE("candump -l lines") {
  CandumpRecord r = parse_ok("(1700000000.123456) vcan0 123#DEADBEEF");
  CHECK(r.has_time);
  CHECK(r.t == 1700000000123456000LL);
  CHECK(std::string(r.iface) == "vcan0");
  CHECK(r.frame.id == 0x123);
  CHECK(r.frame.dlc == 4);
  CHECK(r.frame.data[0] == 0xDE);
  CHECK(r.frame.data[3] == 0xEF);

  r = parse_ok("(0.000001) can0 12345678#0011223344556677");
  CHECK(r.t == 1000);
  CHECK(r.frame.id == (0x12345678u | kCanEffFlag));
  CHECK(r.frame.dlc == 8);
  CHECK(r.frame.data[7] == 0x77);

  r = parse_ok("(1.5) vcan0 7FF#");  // 1 fractional digit, no data
  CHECK(r.t == 1'500'000'000);
  CHECK(r.frame.dlc == 0);
  r = parse_ok("(1.123456789) vcan0 100#01.02.03");  // ns stamp, dotted data
  CHECK(r.t == 1'123'456'789);
  CHECK(r.frame.dlc == 3);
  CHECK(r.frame.data[2] == 3);
  r = parse_ok("(1.000000) vcan0 100#R");
  CHECK(r.frame.id == (0x100u | kCanRtrFlag));
  r = parse_ok("(1.000000) vcan0 100#R4");
  CHECK(r.frame.dlc == 4);
  r = parse_ok("(1.000000) vcan0 20000080#0000000000000000");  // error frame
  CHECK(r.frame.id == (kCanErrFlag | 0x80u));
  r = parse_ok("(1.000000) vcan0 100#1122334455667788_F");  // len8_dlc
  CHECK(r.frame.dlc == 8);
  r = parse_ok("(1.000000) vcan0 100#11 T");  // newer can-utils direction flag
  CHECK(r.frame.dlc == 1);
  r = parse_ok("  (1.000000)\tvcan0\t100#aabb\r");  // tabs, CR, lower-case hex
  CHECK(r.frame.data[1] == 0xBB);
  r = parse_ok("vcan0 100#00");  // no stamp
  CHECK_FALSE(r.has_time);
}

TEST_CASE("candump default (-ta) format lines") {
  CandumpRecord r = parse_ok("(1700000000.123456)  vcan0  123   [4]  DE AD BE EF");
  CHECK(r.t == 1700000000123456000LL);
  CHECK(r.frame.id == 0x123);
  CHECK(r.frame.dlc == 4);
  CHECK(r.frame.data[1] == 0xAD);
  r = parse_ok("  vcan0  12345678   [2]  01 02   '..'");
  CHECK(r.frame.id == (0x12345678u | kCanEffFlag));
  r = parse_ok("  vcan0  123   [0]  remote request");
  CHECK(r.frame.id == (0x123u | kCanRtrFlag));
  r = parse_ok("  vcan0  123   [0]");
  CHECK(r.frame.dlc == 0);
}

TEST_CASE("candump hostile lines give errors, never crash") {
  CandumpRecord r;
  CHECK(parse_candump_line("", r).skip);
  CHECK(parse_candump_line("   ", r).skip);
  CHECK(parse_candump_line("# comment", r).skip);
  parse_err("(1700000000.123456)");
  parse_err("(1700000000.123456) vcan0");
  parse_err("(1700000000) vcan0 123#00");             // no fraction
  parse_err("(17000x0000.123456) vcan0 123#00");
  parse_err("(1.1234567890) vcan0 123#00");           // 10 fractional digits
  parse_err("(99999999999.1) vcan0 123#00");          // too many second digits
  parse_err("(1.0 vcan0 123#00");
  parse_err("(1.0) vcan0 12#00");                     // 2-digit id
  parse_err("(1.0) vcan0 1234#00");
  parse_err("(1.0) vcan0 800#00");                    // 11-bit id > 0x7FF
  parse_err("(1.0) vcan0 G23#00");
  parse_err("(1.0) vcan0 123#0");                     // odd digits
  parse_err("(1.0) vcan0 123#GG");
  parse_err("(1.0) vcan0 123#001122334455667788");    // 9 bytes
  parse_err("(1.0) vcan0 123##8AABB");                // CAN FD flags digit with an unknown bit
  parse_err("(1.0) vcan0 123#R9");
  parse_err("(1.0) vcan0 123#00_F");                  // _ without 8 bytes
  parse_err("(1.0) vcan0 123#00 junk");
  parse_err("(1.0) thisinterfacenameistoolong 123#00");
  parse_err("(1.0) vcan0 123 [9] 00");
  parse_err("(1.0) vcan0 123 [2] 00");
  parse_err("(1.0) vcan0 123 [1] 00 junk");
  parse_err("(1.0) vcan0 FFFFFFFF#00");               // error-flag id with bits 30-31 set
  parse_err(std::string("(1.0) vc\x01n0 123#00"));
  std::string nul = "(1.0) vcan0 123#00";
  nul[8] = '\0';
  parse_err(nul);

  // Random garbage, and mutations of a good line, must be handled.
  std::mt19937_64 rng(99);
  const std::string good = "(1700000000.123456) vcan0 123#DEADBEEF";
  for (int i = 0; i < 20000; ++i) {
    std::string s;
    if (i % 2 == 0) {
      const auto n = static_cast<std::size_t>(rng() % 80);
      for (std::size_t k = 0; k < n; ++k) s.push_back(static_cast<char>(rng() & 0xFF));
    } else {
      s = good;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int e = 0; e < edits; ++e) {
        const std::size_t pos = static_cast<std::size_t>(rng() % (s.size() + 1));
        switch (rng() % 3) {
          case 0: if (pos < s.size()) s.erase(pos, 1); break;
          case 1: s.insert(pos, 1, static_cast<char>(rng() & 0xFF)); break;
          default: if (pos < s.size()) s[pos] = static_cast<char>(rng() & 0xFF); break;
        }
      }
    }
    CandumpRecord rec;
    const CandumpParseResult p = parse_candump_line(s, rec);
    if (p.ok) {
      CHECK(rec.frame.dlc <= 8);
    } else if (!p.skip) {
      CHECK_FALSE(p.error.empty());
    }
  }
}

TEST_CASE("candump reader reports line numbers and keeps good lines") {
  std::istringstream in(
      "(1.000000) vcan0 100#00\n"
      "garbage here\n"
      "\n"
      "# a comment\n"
      "(2.000000) vcan0 100#0102\n"
      "(3.0) vcan0 100#0\n");
  const CandumpLog log = read_candump(in);
  REQUIRE(log.records.size() == 2);
  CHECK(log.records[1].t == 2'000'000'000);
  REQUIRE(log.errors.size() == 2);
  CHECK(log.errors[0].rfind("line 2: ", 0) == 0);
  CHECK(log.errors[1].rfind("line 6: ", 0) == 0);
  CandumpLog none;
  std::string err;
  CHECK_FALSE(read_candump_file("/nonexistent/qfusion.log", none, err));
  CHECK(err.find("/nonexistent/qfusion.log") != std::string::npos);
}

TEST_CASE("candump writer: format and round trip") {
  char buf[128];
  CanFrame f{};
  f.id = 0x123;
  f.dlc = 4;
  f.data[0] = 0xDE;
  f.data[1] = 0xAD;
  f.data[2] = 0xBE;
  f.data[3] = 0xEF;
  int n = format_candump_line(buf, sizeof buf, 1700000000123456789LL, "vcan0", f);
  CHECK(std::string(buf, static_cast<std::size_t>(n)) == "(1700000000.123456) vcan0 123#DEADBEEF\n");
  f.id = 0x1ABCDEF0u | kCanEffFlag;
  f.dlc = 0;
  n = format_candump_line(buf, sizeof buf, 5, "can1", f);
  CHECK(std::string(buf) == "(0.000000) can1 1ABCDEF0#\n");
  f.id = 0x7FFu | kCanRtrFlag;
  f.dlc = 2;
  format_candump_line(buf, sizeof buf, 0, "can1", f);
  CHECK(std::string(buf) == "(0.000000) can1 7FF#R2\n");
  CHECK(format_candump_line(buf, 10, 0, "can1", f) == -1);  // does not fit
  CHECK(format_candump_line(buf, sizeof buf, -1, "can1", f) == -1);

  std::mt19937_64 rng(1);
  for (int i = 0; i < 5000; ++i) {
    CanFrame g{};
    const bool eff = (rng() & 1) != 0;
    g.id = eff ? (static_cast<std::uint32_t>(rng()) & kCanEffMask) | kCanEffFlag
               : static_cast<std::uint32_t>(rng()) & kCanSffMask;
    g.dlc = static_cast<std::uint8_t>(rng() % 9);
    for (int k = 0; k < g.dlc; ++k) g.data[k] = static_cast<std::uint8_t>(rng());
    const auto t = static_cast<qfusion::hal::TimeNs>(rng() % 4'000'000'000'000'000'000ULL);
    REQUIRE(format_candump_line(buf, sizeof buf, t, "vcan0", g) > 0);
    std::string line(buf);
    line.pop_back();
    const CandumpRecord r = parse_ok(line);
    CHECK(r.t == t - t % 1000);  // floored to microseconds
    CHECK(r.frame.id == g.id);
    CHECK(r.frame.dlc == g.dlc);
    for (int k = 0; k < g.dlc; ++k) CHECK(r.frame.data[k] == g.data[k]);
  }
}

TEST_CASE("GPIO edge log: format, parse, hostile lines") {
  GpioEdge e{};
  e.t = 1234567890123LL;
  e.seq = 7;
  e.line = 17;
  e.type = EdgeType::Rising;
  set_chip(e, "gpiochip0");
  char buf[128];
  REQUIRE(format_edge_line(buf, sizeof buf, e) > 0);
  CHECK(std::string(buf) == "1234567890123 gpiochip0 17 rising 7\n");
  e.has_frames_before = true;
  e.frames_before = 412;
  format_edge_line(buf, sizeof buf, e);
  CHECK(std::string(buf) == "1234567890123 gpiochip0 17 rising 7 412\n");
  GpioEdge back;
  std::string line(buf);
  line.pop_back();
  REQUIRE(parse_edge_line(line, back).ok);
  CHECK(back.t == e.t);
  CHECK(back.seq == 7);
  CHECK(back.line == 17);
  CHECK(back.type == EdgeType::Rising);
  CHECK(std::string(back.chip) == "gpiochip0");
  CHECK(back.has_frames_before);
  CHECK(back.frames_before == 412);

  const GpioEdge h = health_record(99, 0x0105, 3);
  format_edge_line(buf, sizeof buf, h);
  CHECK(std::string(buf) == "99 - 0 health 261 3\n");
  line = buf;
  line.pop_back();
  REQUIRE(parse_edge_line(line, back).ok);
  CHECK(back.type == EdgeType::Health);
  CHECK(back.seq == 0x0105);

  REQUIRE(parse_edge_line("5 chip 1 falling 0", back).ok);
  CHECK(back.type == EdgeType::Falling);
  CHECK_FALSE(back.has_frames_before);
  CHECK(parse_edge_line("# t_mono_ns chip line edge seq", back).skip);
  CHECK(parse_edge_line("", back).skip);
  for (const char* bad : {"x gpiochip0 1 rising 0", "-5 gpiochip0 1 rising 0", "5", "5 gpiochip0",
                          "5 gpiochip0 x rising 0", "5 gpiochip0 1 up 0", "5 gpiochip0 1 rising",
                          "5 gpiochip0 1 rising 4294967296", "5 gpiochip0 1 rising 0 x",
                          "5 gpiochip0 1 rising 0 1 extra", "99999999999999999999 c 1 rising 0",
                          "5 c 1 health 65536 0", "5 averyveryveryveryverylongchipname0 1 rising 0"}) {
    const EdgeParseResult p = parse_edge_line(bad, back);
    INFO(bad);
    CHECK_FALSE(p.ok);
    CHECK_FALSE(p.skip);
    CHECK_FALSE(p.error.empty());
  }
  std::istringstream in(std::string(kEdgeLogHeader) + "1 c 0 rising 0 0\nbad\n2 c 0 rising 1 5\n");
  const EdgeLog log = read_edge_log(in);
  REQUIRE(log.edges.size() == 2);
  REQUIRE(log.errors.size() == 1);
  CHECK(log.errors[0].rfind("line 4: ", 0) == 0);

  std::mt19937_64 rng(4);
  for (int i = 0; i < 10000; ++i) {
    std::string s;
    const auto n = static_cast<std::size_t>(rng() % 60);
    for (std::size_t k = 0; k < n; ++k) s.push_back(static_cast<char>(rng() & 0xFF));
    const EdgeParseResult p = parse_edge_line(s, back);
    if (!p.ok && !p.skip) CHECK_FALSE(p.error.empty());
  }
}
