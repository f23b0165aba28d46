#include "sim_feed_faults.hpp"

#include <charconv>

namespace qfusion::sim_feed {
namespace {

template <typename T>
bool whole_number(const std::string& s, T& out) {
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, out);
  return !s.empty() && r.ec == std::errc{} && r.ptr == end;
}

}  // namespace

bool parse_fault(const std::string& spec, Faults& f, std::string& err) {
  const auto at = spec.find('@');
  if (at == std::string::npos) {
    err = "--fault " + spec + ": expected KIND@INDEX";
    return false;
  }
  const std::string kind = spec.substr(0, at);
  std::string rest = spec.substr(at + 1);
  int count = 1;
  const auto colon = rest.find(':');
  if (colon != std::string::npos) {
    if (!whole_number(rest.substr(colon + 1), count) || count < 0) {
      err = "--fault " + spec + ": the value after ':' must be a whole number >= 0";
      return false;
    }
    rest = rest.substr(0, colon);
  }
  std::uint32_t idx = 0;
  if (!whole_number(rest, idx)) {
    err = "--fault " + spec + ": the index after '@' must be a whole number 0 .. 4294967295";
    return false;
  }
  const std::map<std::string, std::map<std::uint32_t, int>*> kinds = {
      {"bad-crc", &f.bad_crc},           {"wrong-dlc", &f.wrong_dlc},
      {"unknown-id", &f.unknown_id},     {"counter-gap", &f.counter_gap},
      {"missing-trigger", &f.missing_trigger}, {"orphan-readout", &f.orphan_readout},
      {"double-trigger", &f.double_trigger},   {"burst", &f.burst},
      {"late-edge", &f.late_edge},             {"early-edge", &f.early_edge},
      {"extra-edge", &f.extra_edge}};
  const auto it = kinds.find(kind);
  if (it == kinds.end()) {
    err = "--fault " + spec + ": unknown kind '" + kind + "'";
    return false;
  }
  (*it->second)[idx] = count;
  return true;
}

}  // namespace qfusion::sim_feed
