// qfusion-hil-check same: two logs carry the same id#data sequence.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "hil_check.hpp"

namespace qfusion::hilcheck {

int same(const std::string& ids_csv, const std::string& a, const std::string& b) {
  std::vector<std::uint32_t> ids;
  std::stringstream ss(ids_csv);
  std::string tok;
  while (std::getline(ss, tok, ',')) ids.push_back(static_cast<std::uint32_t>(std::stoul(tok, nullptr, 0)));
  auto keep = [&](const proto::CandumpRecord& r) {
    return std::find(ids.begin(), ids.end(), r.frame.id) != ids.end();
  };
  std::vector<proto::CandumpRecord> A, B;
  if (!load_capture(a, A) || !load_capture(b, B)) return 2;
  std::vector<proto::CanFrame> fa, fb;
  for (auto& r : A)
    if (keep(r)) fa.push_back(r.frame);
  for (auto& r : B)
    if (keep(r)) fb.push_back(r.frame);
  std::size_t first_diff = std::min(fa.size(), fb.size());
  for (std::size_t i = 0; i < std::min(fa.size(), fb.size()); ++i) {
    const auto& x = fa[i];
    const auto& y = fb[i];
    if (x.id != y.id || x.dlc != y.dlc || std::memcmp(x.data, y.data, 8) != 0) {
      first_diff = i;
      break;
    }
  }
  const bool ok = fa.size() == fb.size() && first_diff == fa.size() && !fa.empty();
  measure("replay_frames_compared", static_cast<double>(fa.size()), "frames");
  check(ok, "bit-identical output frames: " + std::to_string(fa.size()) + " vs " + std::to_string(fb.size()) +
                (first_diff < std::min(fa.size(), fb.size()) ? ", first difference at frame " + std::to_string(first_diff)
                                                              : std::string()));
  return failures ? 1 : 0;
}

}  // namespace qfusion::hilcheck
