// candump log, CAN FD lines (can-utils lib.c: "ID##<flags digit><data>"):
// parsing, writing, hostile FD lines, and the round trip of every FD length.
#include <catch2/catch.hpp>

#include <cstdint>
#include <random>
#include <string>

#include "qfusion/protocol/can_codec.hpp"
#include "candump_test_helpers.hpp"
#include "qfusion/protocol/candump.hpp"

using namespace qfusion::protocol;
using qfusion::protocol::test::parse_err;
using qfusion::protocol::test::parse_ok;

namespace {

std::string hex_bytes(int n, int first = 0) {
  static const char* kHex = "0123456789ABCDEF";
  std::string s;
  for (int i = 0; i < n; ++i) {
    const int b = (first + i) & 0xFF;
    s.push_back(kHex[b >> 4]);
    s.push_back(kHex[b & 15]);
  }
  return s;
}

}  // namespace

TEST_CASE("candump FD lines parse with their flags and length") {
  CandumpRecord r = parse_ok("(1700000000.000100) vcan0 101##1" + hex_bytes(48));
  CHECK(r.frame.id == 0x101);
  CHECK(r.frame.dlc == 48);
  CHECK(r.frame.flags == (kCanFdFdf | kCanFdBrs));
  CHECK(is_fd(r.frame));
  for (int i = 0; i < 48; ++i) CHECK(r.frame.data[i] == i);
  r = parse_ok("(1.000000) can0 12345678##0");  // 29-bit id, no data, no BRS
  CHECK(r.frame.id == (0x12345678u | kCanEffFlag));
  CHECK(r.frame.dlc == 0);
  CHECK(r.frame.flags == kCanFdFdf);
  r = parse_ok("(1.000000) can0 101##5" + hex_bytes(12));  // FDF written by newer tools
  CHECK(r.frame.flags == (kCanFdFdf | kCanFdBrs));
  r = parse_ok("(1.000000) can0 101##3" + hex_bytes(8));  // BRS + ESI, FD frame of 8 bytes
  CHECK(r.frame.flags == (kCanFdFdf | kCanFdBrs | kCanFdEsi));
  CHECK(r.frame.dlc == 8);
  r = parse_ok("(1.000000) can0 101##1.00.11.22.33.44.55.66.77.88.99.AA.BB");  // '.' separators
  CHECK(r.frame.dlc == 12);
  CHECK(r.frame.data[11] == 0xBB);
  r = parse_ok("(1.000000) can0 101##1" + hex_bytes(64) + " R");  // direction token of newer candump
  CHECK(r.frame.dlc == 64);
  // A classic line keeps flags 0.
  CHECK(parse_ok("(1.000000) can0 100#0011").frame.flags == 0);
}

TEST_CASE("candump hostile FD lines give errors") {
  parse_err("(1.0) vcan0 101##");                         // no flags digit
  parse_err("(1.0) vcan0 101##G00");                      // flags not hex
  parse_err("(1.0) vcan0 101##8" + hex_bytes(12));        // unknown flag bit
  parse_err("(1.0) vcan0 101##F" + hex_bytes(12));
  parse_err("(1.0) vcan0 101##1" + hex_bytes(9));         // 9 bytes: no FD length
  parse_err("(1.0) vcan0 101##1" + hex_bytes(47));        // 47: no FD length
  parse_err("(1.0) vcan0 101##1" + hex_bytes(65));        // beyond 64
  parse_err("(1.0) vcan0 101##1" + hex_bytes(64) + "00");
  parse_err("(1.0) vcan0 101##1" + hex_bytes(12) + "0");  // odd digits
  parse_err("(1.0) vcan0 101##1" + hex_bytes(8) + "_9");  // raw DLC suffix is classic only
  parse_err("(1.0) vcan0 101##R");                        // no remote frames in FD
  parse_err("(1.0) vcan0 20000001##1" + hex_bytes(12));   // error-frame id
  parse_err("(1.0) vcan0 101###1" + hex_bytes(12));
  parse_err("(1.0) vcan0 101##1" + hex_bytes(12) + " X");
  // Every truncation and single-byte mutation of a full FD line is handled.
  const std::string good = "(1700000000.000100) vcan0 101##1" + hex_bytes(64);
  std::mt19937_64 rng(5);
  for (std::size_t cut = 0; cut <= good.size(); ++cut) {
    CandumpRecord r;
    const CandumpParseResult p = parse_candump_line(good.substr(0, cut), r);
    if (p.ok && is_fd(r.frame)) CHECK(is_fd_length(r.frame.dlc));
  }
  for (int i = 0; i < 20000; ++i) {
    std::string s = good;
    s[static_cast<std::size_t>(rng() % s.size())] = static_cast<char>(rng() & 0xFF);
    CandumpRecord r;
    const CandumpParseResult p = parse_candump_line(s, r);
    if (p.ok) {
      CHECK(r.frame.dlc <= (is_fd(r.frame) ? kCanFdMaxLen : kCanMaxLen));
      if (is_fd(r.frame)) CHECK(is_fd_length(r.frame.dlc));
    } else if (!p.skip) {  // a '#' or blank first character makes a comment line
      CHECK_FALSE(p.error.empty());
    }
  }
}

TEST_CASE("candump FD writer: format and round trip of every FD length") {
  char buf[kCandumpLineMax];
  CanFrame f{};
  f.id = 0x101;
  f.flags = kCanFdFdf | kCanFdBrs;
  f.dlc = 12;
  for (int i = 0; i < 12; ++i) f.data[i] = static_cast<std::uint8_t>(0xA0 + i);
  int n = format_candump_line(buf, sizeof buf, 1700000000123456789LL, "vcan0", f);
  CHECK(std::string(buf, static_cast<std::size_t>(n)) ==
        "(1700000000.123456) vcan0 101##1A0A1A2A3A4A5A6A7A8A9AAAB\n");
  f.flags = kCanFdFdf;  // no BRS: flags digit 0
  format_candump_line(buf, sizeof buf, 0, "vcan0", f);
  CHECK(std::string(buf).find("101##0A0") != std::string::npos);
  // Frames the format cannot carry are refused, not truncated.
  f.dlc = 47;
  CHECK(format_candump_line(buf, sizeof buf, 0, "vcan0", f) == -1);
  f.dlc = 65;
  CHECK(format_candump_line(buf, sizeof buf, 0, "vcan0", f) == -1);
  f.dlc = 12;
  f.id = 0x101 | kCanRtrFlag;
  CHECK(format_candump_line(buf, sizeof buf, 0, "vcan0", f) == -1);
  // The longest line fits kCandumpLineMax: largest stamp, 15-character
  // interface, 29-bit id, 64 bytes.
  f.id = 0x1FFFFFFFu | kCanEffFlag;
  f.dlc = 64;
  n = format_candump_line(buf, sizeof buf, INT64_MAX, "abcdefghijklmno", f);
  REQUIRE(n > 0);
  CHECK(static_cast<std::size_t>(n) < kCandumpLineMax);

  std::mt19937_64 rng(3);
  const int lengths[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  for (int i = 0; i < 4000; ++i) {
    CanFrame g{};
    const bool eff = (rng() & 1) != 0;
    g.id = eff ? (static_cast<std::uint32_t>(rng()) & kCanEffMask) | kCanEffFlag
               : static_cast<std::uint32_t>(rng()) & kCanSffMask;
    g.flags = static_cast<std::uint8_t>(kCanFdFdf | (rng() & (kCanFdBrs | kCanFdEsi)));
    g.dlc = static_cast<std::uint8_t>(lengths[rng() % 16]);
    for (int k = 0; k < g.dlc; ++k) g.data[k] = static_cast<std::uint8_t>(rng());
    const auto t = static_cast<qfusion::hal::TimeNs>(rng() % 4'000'000'000'000'000'000ULL);
    REQUIRE(format_candump_line(buf, sizeof buf, t, "vcan0", g) > 0);
    std::string line(buf);
    line.pop_back();
    const CandumpRecord r = parse_ok(line);
    CHECK(r.t == t - t % 1000);
    CHECK(r.frame.id == g.id);
    CHECK(r.frame.flags == g.flags);
    CHECK(r.frame.dlc == g.dlc);
    for (int k = 0; k < kCanFdMaxLen; ++k) CHECK(r.frame.data[k] == g.data[k]);
  }
}
