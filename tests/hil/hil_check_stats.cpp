// qfusion-hil-check stats: --expect KEY>=N (also <=, ==, >, <) on a stats file.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "hil_check.hpp"

namespace qfusion::hilcheck {

namespace {

bool parse_expect(const std::string& e, std::string& key, std::string& op, double& v) {
  for (const char* o : {">=", "<=", "==", ">", "<"}) {
    const auto p = e.find(o);
    if (p != std::string::npos) {
      key = e.substr(0, p);
      op = o;
      v = std::stod(e.substr(p + std::string(o).size()));
      return true;
    }
  }
  return false;
}

}  // namespace

int stats_check(const std::string& path, const std::vector<std::string>& expects) {
  const auto stats = load_stats(path);
  if (stats.empty()) {
    std::fprintf(stderr, "hil-check: no stats in %s\n", path.c_str());
    return 2;
  }
  for (const auto& e : expects) {
    std::string key, op;
    double v = 0;
    if (!parse_expect(e, key, op, v)) {
      std::fprintf(stderr, "hil-check: bad --expect %s\n", e.c_str());
      return 2;
    }
    auto it = stats.find(key);
    const bool have = it != stats.end();
    const double x = have ? it->second : std::nan("");
    bool ok = have;
    if (have) {
      if (op == ">=") ok = x >= v;
      else if (op == "<=") ok = x <= v;
      else if (op == "==") ok = x == v;
      else if (op == ">") ok = x > v;
      else ok = x < v;
    }
    check(ok, key + " = " + (have ? fmt(x) : std::string("missing")) + ", expected " + op + " " + fmt(v));
  }
  return failures ? 1 : 0;
}

}  // namespace qfusion::hilcheck
