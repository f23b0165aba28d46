// Fuzz target: the GPIO edge log parser (gpio_log.hpp).
//
// Input: arbitrary text, read as a whole log (read_edge_log) and line by line
// (parse_edge_line). Checked: never a crash; refused lines carry a message;
// the reader agrees with the line parser; accepted edges are well formed
// (t >= 0, chip 1-31 printable characters, health flags < 2^16) and
// format_edge_line(edge) parses back to the same edge.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <string_view>

#include "fuzz_check.hpp"
#include "qfusion/protocol/gpio_log.hpp"

namespace {

using namespace qfusion;
using protocol::GpioEdge;

void check_edge(const GpioEdge& e) {
  QF_FUZZ_CHECK(e.t >= 0, "negative edge time");
  const std::size_t len = strnlen(e.chip, sizeof e.chip);
  QF_FUZZ_CHECK(len >= 1 && len < sizeof e.chip, "chip name not 1-31 characters");
  QF_FUZZ_CHECK(e.type != protocol::EdgeType::Health || e.seq <= 0xFFFFu, "health flags above 16 bits");

  char buf[160];
  const int n = protocol::format_edge_line(buf, sizeof buf, e);
  QF_FUZZ_CHECK(n > 0 && buf[n - 1] == '\n', "format_edge_line failed on a parsed edge");
  GpioEdge back{};
  const auto r = protocol::parse_edge_line(std::string_view(buf, static_cast<std::size_t>(n - 1)), back);
  QF_FUZZ_CHECK(r.ok, "a formatted edge line does not parse back");
  QF_FUZZ_CHECK(back.t == e.t && back.seq == e.seq && back.line == e.line && back.type == e.type &&
                    std::strcmp(back.chip, e.chip) == 0 && back.has_frames_before == e.has_frames_before &&
                    back.frames_before == e.frames_before,
                "edge changed in the round trip");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::istringstream in(text);
  const protocol::EdgeLog log = protocol::read_edge_log(in);

  std::size_t ok = 0, bad = 0, start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    GpioEdge e{};
    const auto r = protocol::parse_edge_line(std::string_view(text).substr(start, end - start), e);
    QF_FUZZ_CHECK(!(r.ok && r.skip), "a line both ok and skipped");
    if (r.ok) {
      ++ok;
      check_edge(e);
    } else if (!r.skip) {
      ++bad;
      QF_FUZZ_CHECK(!r.error.empty(), "a refused line without an error message");
    }
    start = end + 1;
  }
  QF_FUZZ_CHECK(log.edges.size() == ok, "read_edge_log kept a different number of edges");
  QF_FUZZ_CHECK(log.errors.size() == bad, "read_edge_log reported a different number of errors");
  return 0;
}
