// Fuzz target: the candump log parser (candump.hpp).
//
// Input: arbitrary text, read as a whole log (read_candump) and line by line
// (parse_candump_line). Checked:
//   * the parser never crashes, bad lines get a non-empty error, and the
//     reader reports exactly the lines the line parser refuses;
//   * accepted records are well formed (DLC <= 8, FD frames: an FD length
//     <= 64 and flags of BRS / ESI / FDF only, id within its 11/29-bit
//     mask, interface name 1-15 printable characters, time >= 0);
//   * round trip: format_candump_line(record) parses back to the same record
//     (time floored to microseconds, as the writer documents).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <string_view>

#include "fuzz_check.hpp"
#include "qfusion/protocol/candump.hpp"

namespace {

using namespace qfusion;
using protocol::CandumpRecord;

void check_record(const CandumpRecord& r) {
  const protocol::CanFrame& f = r.frame;
  const bool fd = protocol::is_fd(f);
  QF_FUZZ_CHECK(fd ? protocol::is_fd_length(f.dlc) : f.dlc <= 8, "length above 8 (classic) or no FD length");
  QF_FUZZ_CHECK((f.flags & ~protocol::kCanFdFlagsMask) == 0 && (fd || f.flags == 0), "stray frame flags");
  QF_FUZZ_CHECK(!fd || (f.id & (protocol::kCanRtrFlag | protocol::kCanErrFlag)) == 0, "FD remote or error frame");
  QF_FUZZ_CHECK(r.t >= 0, "negative time");
  const std::size_t len = strnlen(r.iface, sizeof r.iface);
  QF_FUZZ_CHECK(len >= 1 && len < sizeof r.iface, "interface name not 1-15 characters");
  if ((f.id & protocol::kCanErrFlag) != 0) {
    QF_FUZZ_CHECK((f.id & ~(protocol::kCanErrFlag | protocol::kCanEffMask | protocol::kCanRtrFlag)) == 0,
                  "error-frame id with stray bits");
  } else if ((f.id & protocol::kCanEffFlag) != 0) {
    QF_FUZZ_CHECK((f.id & ~(protocol::kCanEffFlag | protocol::kCanEffMask | protocol::kCanRtrFlag)) == 0,
                  "29-bit id above its mask");
  } else {
    QF_FUZZ_CHECK((f.id & ~(protocol::kCanSffMask | protocol::kCanRtrFlag)) == 0, "11-bit id above 0x7FF");
  }
  if ((f.id & protocol::kCanRtrFlag) != 0) {
    for (std::uint8_t b : f.data) QF_FUZZ_CHECK(b == 0, "remote frame with data");
  } else {
    for (int i = f.dlc; i < protocol::kCanFdMaxLen; ++i) QF_FUZZ_CHECK(f.data[i] == 0, "data beyond the DLC");
  }

  char buf[protocol::kCandumpLineMax];
  const int n = protocol::format_candump_line(buf, sizeof buf, r.t, r.iface, f);
  QF_FUZZ_CHECK(n > 0 && buf[n - 1] == '\n', "format_candump_line failed on a parsed record");
  CandumpRecord back{};
  const auto res = protocol::parse_candump_line(std::string_view(buf, static_cast<std::size_t>(n - 1)), back);
  QF_FUZZ_CHECK(res.ok, "a formatted line does not parse back");
  QF_FUZZ_CHECK(back.has_time && back.t == r.t / 1000 * 1000, "time changed in the round trip");
  QF_FUZZ_CHECK(std::strcmp(back.iface, r.iface) == 0, "interface changed in the round trip");
  QF_FUZZ_CHECK(back.frame.id == f.id && back.frame.dlc == f.dlc && back.frame.flags == f.flags &&
                    std::memcmp(back.frame.data, f.data, sizeof f.data) == 0,
                "frame changed in the round trip");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::istringstream in(text);
  const protocol::CandumpLog log = protocol::read_candump(in);

  // The same lines one by one.
  std::size_t ok = 0, bad = 0, start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    CandumpRecord rec{};
    const auto r = protocol::parse_candump_line(std::string_view(text).substr(start, end - start), rec);
    QF_FUZZ_CHECK(!(r.ok && r.skip), "a line both ok and skipped");
    if (r.ok) {
      ++ok;
      check_record(rec);
    } else if (!r.skip) {
      ++bad;
      QF_FUZZ_CHECK(!r.error.empty(), "a refused line without an error message");
    }
    start = end + 1;
  }
  QF_FUZZ_CHECK(log.records.size() == ok, "read_candump kept a different number of records");
  QF_FUZZ_CHECK(log.errors.size() == bad, "read_candump reported a different number of errors");
  return 0;
}
