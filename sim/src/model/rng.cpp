#include "qfusion/sim/rng.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

namespace {

ZigguratTables make_tables() {
  ZigguratTables t{};
  constexpr int n = ZigguratTables::kLayers;
  const double r = ZigguratTables::kR;
  const double v = ZigguratTables::kV;
  auto f = [](double x) { return dm::exp(-0.5 * x * x); };
  t.x[0] = v / f(r);
  t.x[1] = r;
  for (int i = 1; i < n - 1; ++i) {
    // f(x[i+1]) = f(x[i]) + v / x[i]: the layer between them has area v.
    const double y = f(t.x[i]) + v / t.x[i];
    t.x[i + 1] = y < 1.0 ? dm::sqrt(-2.0 * dm::log(y)) : 0.0;
  }
  t.x[n] = 0.0;
  for (int i = 0; i <= n; ++i) t.f[i] = f(t.x[i]);
  for (int i = 0; i < n; ++i) {
    // floor(2^52 x[i+1] / x[i]) < 2^52 (x decreases strictly).
    const auto k = static_cast<std::uint64_t>(0x1.0p52 * (t.x[i + 1] / t.x[i]));
    t.k[i] = k;
    t.k[i + n] = k;
    t.xs[i] = t.x[i] * 0x1.0p-52;
    t.xs[i + n] = -t.x[i] * 0x1.0p-52;
  }
  return t;
}

}  // namespace

const ZigguratTables& ziggurat_tables() {
  static const ZigguratTables t = make_tables();
  return t;
}

bool Xoshiro256pp::gaussian_slow(const ZigguratTables& zt, unsigned idx, std::uint64_t j, double& out) {
  const unsigned i = idx & 0xFFu;
  const bool negative = (idx & 0x100u) != 0;
  if (i == 0) {
    // Tail beyond r (Marsaglia 1964): x = -ln(U1)/r, y = -ln(U2), accept
    // when 2y > x^2; the result is r + x with the draw's sign.
    const double r = ZigguratTables::kR;
    for (;;) {
      const double xt = -dm::log(uniform_pos()) / r;
      const double yt = -dm::log(uniform_pos());
      if (2.0 * yt > xt * xt) {
        out = negative ? -(r + xt) : r + xt;
        return true;
      }
    }
  }
  // Wedge: accept when a uniform height under the layer falls below the pdf.
  const double x = static_cast<double>(static_cast<std::int64_t>(j)) * zt.xs[idx];
  const double y = zt.f[i + 1] + (zt.f[i] - zt.f[i + 1]) * uniform();
  out = x;
  return y < dm::exp(-0.5 * x * x);
}

}  // namespace qfusion::sim
