// qfusion-hil-check ratio: one MEASURE value over another (both from the
// measurements file of this boot), printed as a MEASURE line and, with
// --max, asserted.
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "hil_check.hpp"

namespace qfusion::hilcheck {

int ratio(const std::string& path, const std::string& num, const std::string& den, const std::string& name,
          double max) {
  std::map<std::string, double> m;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream is(line);
    std::string tag, k;
    double v = 0;
    if (is >> tag >> k >> v && tag == "MEASURE") m[k] = v;  // the last one of a name counts
  }
  const bool have = m.count(num) && m.count(den) && m.at(den) > 0 && m.at(num) >= 0;
  check(have, name + ": " + num + " and " + den + " (> 0) measured in this boot");
  if (!have) return 1;
  const double r = m.at(num) / m.at(den);
  measure(name, r, "");
  if (max > 0)
    check(r <= max, name + ": " + num + " " + fmt(m.at(num)) + " / " + den + " " + fmt(m.at(den)) + " = " + fmt(r) +
                        " <= " + fmt(max));
  return failures ? 1 : 0;
}

}  // namespace qfusion::hilcheck
