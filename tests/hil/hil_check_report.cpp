// qfusion-hil-check: the check and MEASURE lines, and the statistics they print.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "hil_check.hpp"

namespace qfusion::hilcheck {

int failures = 0;

void check(bool ok, const std::string& what) {
  std::printf("check: %s %s\n", ok ? "ok  " : "FAIL", what.c_str());
  if (!ok) failures++;
}

void measure(const std::string& name, double v, const char* unit) {
  std::printf("MEASURE %s %.6g %s\n", name.c_str(), v, unit);
}

std::string fmt(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}
double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0 : std::sqrt(s / static_cast<double>(v.size()));
}

}  // namespace qfusion::hilcheck
