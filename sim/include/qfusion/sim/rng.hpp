// Seeded, portable random numbers for the simulator.
//
// Every bit is specified here, so a seed gives the same numbers with GCC or
// Clang, on x86-64, aarch64 or armhf:
//   - xoshiro256++ (Blackman & Vigna 2019), its state filled by splitmix64;
//   - uniform doubles from the top 53 bits;
//   - Gaussians by a 256-layer ziggurat (Marsaglia & Tsang 2000, with one
//     64-bit word per try: layer from the low 8 bits, the sign from bit 8, a
//     52-bit uniform from the top), its tables computed once at start-up with
//     qfusion::core::dm, whose exp/log/sqrt give the same bits everywhere
//     (libm's are not bit-reproducible, and the std:: distributions are
//     implementation-defined, so neither is used). About 99 % of the draws
//     take one 64-bit word, an integer compare and a multiply; the wedges use
//     dm::exp and the tail beyond r = 3.654 Marsaglia's exponential method
//     with dm::log. Marsaglia's polar method stays available (gaussian_polar).
//
// Independent streams: each consumer (truth, classical noise, classical bias,
// atom noise) gets its own generator seeded with derive_seed(campaign, run,
// stream). A Monte Carlo run's numbers then depend only on (campaign seed,
// run index), never on which thread ran it or in what order.
#pragma once

#include <cstddef>
#include <cstdint>

#include "qfusion/core/dmath.hpp"

namespace qfusion::sim {

// Tables of the 256-layer normal ziggurat: x[0] = v / f(r) (the base strip's
// pseudo-width), x[1] = r, x[i+1] = f^{-1}(f(x[i]) + v / x[i]), x[256] = 0,
// f[i] = exp(-x[i]^2 / 2); every layer has area v.
//
// A draw takes one 64-bit word w: layer i = w & 0xFF, sign = bit 8, and the
// magnitude uniform u = j 2^-52 with j = w >> 12. The point x = u x[i] is
// inside the layer's core (accepted at once) when j < k[i] =
// floor(2^52 x[i+1] / x[i]): one integer compare, then x = j * xs[i | sign]
// with xs = +-x[i] 2^-52 (exact scaling, so x is the same double as u x[i]).
struct ZigguratTables {
  static constexpr int kLayers = 256;
  static constexpr double kR = 3.6541528853610088;    // start of the tail
  static constexpr double kV = 0.00492867323399;       // area of each layer
  double x[kLayers + 1];
  double f[kLayers + 1];
  std::uint64_t k[2 * kLayers];  // acceptance thresholds, indexed by (sign << 8) | layer
  double xs[2 * kLayers];        // +-x[layer] 2^-52, the same index
};
// Computed on first use (thread-safe), identical on every platform.
const ZigguratTables& ziggurat_tables();

// splitmix64 finaliser (Stafford's Mix13): a bijection on 64-bit words.
constexpr std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// splitmix64 (Vigna): advances state by the golden gamma, returns the mixed value.
constexpr std::uint64_t splitmix64(std::uint64_t& state) {
  state += 0x9E3779B97F4A7C15ull;
  return mix64(state);
}

// The random streams of one simulated run.
enum class Stream : std::uint64_t {
  Truth = 1,           // truth specific-force profile
  ClassicalNoise = 2,  // white noise of the classical sensor
  ClassicalBias = 3,   // constant (if drawn) and Gauss-Markov bias
  AtomNoise = 4,       // quantum noise of the atom interferometer(s)
  ClassicalTiming = 5, // timestamp jitter of the classical sensor
  TruthExtra = 6,      // random parameters of added truth components (vibration, sled)
};

// Seed of one stream of one run of one campaign. Each step is a bijection of
// the previous word xor the next input, so distinct (run, stream) pairs of a
// campaign give distinct seeds except with probability ~2^-64.
constexpr std::uint64_t derive_seed(std::uint64_t campaign, std::uint64_t run, std::uint64_t stream) {
  std::uint64_t h = mix64(campaign + 0x9E3779B97F4A7C15ull);
  h = mix64(h ^ (run + 0xD1B54A32D192ED03ull));
  h = mix64(h ^ (stream + 0x8CB92BA72F3D8DD7ull));
  return h;
}
constexpr std::uint64_t derive_seed(std::uint64_t campaign, std::uint64_t run, Stream stream) {
  return derive_seed(campaign, run, static_cast<std::uint64_t>(stream));
}

class Xoshiro256pp {
 public:
  using result_type = std::uint64_t;

  explicit Xoshiro256pp(std::uint64_t seed = 0) { reseed(seed); }

  void reseed(std::uint64_t seed) {
    std::uint64_t sm = seed;
    for (auto& w : s_) w = splitmix64(sm);
    has_spare_ = false;
    spare_ = 0.0;
  }

  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return ~result_type{0}; }

  result_type operator()() { return next(); }

  result_type next() {
    const std::uint64_t result = rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  // Uniform on [0, 1): the top 53 bits times 2^-53 (every value exact).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

  // Uniform on (0, 1]: never zero, for logarithms.
  double uniform_pos() { return static_cast<double>((next() >> 11) + 1) * 0x1.0p-53; }

  // Uniform on [-1, 1) from the top 52 bits (every value exact; mean -2^-52).
  double signed_uniform() { return static_cast<double>(static_cast<std::int64_t>(next() >> 12)) * 0x1.0p-51 - 1.0; }
  // n of them, exactly the sequence n calls of signed_uniform() give.
  void signed_uniforms(double* out, std::size_t n) {
    std::uint64_t s0 = s_[0], s1 = s_[1], s2 = s_[2], s3 = s_[3];
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint64_t bits = rotl(s0 + s3, 23) + s0;
      const std::uint64_t t = s1 << 17;
      s2 ^= s0;
      s3 ^= s1;
      s1 ^= s2;
      s0 ^= s3;
      s2 ^= t;
      s3 = rotl(s3, 45);
      out[k] = static_cast<double>(static_cast<std::int64_t>(bits >> 12)) * 0x1.0p-51 - 1.0;
    }
    s_[0] = s0, s_[1] = s1, s_[2] = s2, s_[3] = s3;
  }

  // Standard normal deviate (ziggurat).
  double gaussian() { return gaussian(tables()); }
  // The same, with the tables passed in (hot loops fetch them once).
  double gaussian(const ZigguratTables& zt) {
    for (;;) {
      const std::uint64_t bits = next();
      const auto idx = static_cast<unsigned>(bits & 0x1FFu);
      const std::uint64_t j = bits >> 12;
      if (j < zt.k[idx]) return static_cast<double>(static_cast<std::int64_t>(j)) * zt.xs[idx];
      double r = 0.0;
      if (gaussian_slow(zt, idx, j, r)) return r;  // else rejected: draw again
    }
  }

  // n deviates, exactly the sequence n calls of gaussian() give (the state
  // is kept in registers over the loop).
  void gaussians(double* out, std::size_t n) {
    const ZigguratTables& zt = tables();
    std::uint64_t s0 = s_[0], s1 = s_[1], s2 = s_[2], s3 = s_[3];
    std::size_t k = 0;
    while (k < n) {
      const std::uint64_t bits = rotl(s0 + s3, 23) + s0;
      const std::uint64_t t = s1 << 17;
      s2 ^= s0;
      s3 ^= s1;
      s1 ^= s2;
      s0 ^= s3;
      s2 ^= t;
      s3 = rotl(s3, 45);
      const auto idx = static_cast<unsigned>(bits & 0x1FFu);
      const std::uint64_t j = bits >> 12;
      if (j < zt.k[idx]) {
        out[k++] = static_cast<double>(static_cast<std::int64_t>(j)) * zt.xs[idx];
        continue;
      }
      s_[0] = s0, s_[1] = s1, s_[2] = s2, s_[3] = s3;
      double r = 0.0;
      if (gaussian_slow(zt, idx, j, r)) out[k++] = r;
      s0 = s_[0], s1 = s_[1], s2 = s_[2], s3 = s_[3];
    }
    s_[0] = s0, s_[1] = s1, s_[2] = s2, s_[3] = s3;
  }

  // Standard normal deviate, Marsaglia polar method. Each accepted pair gives
  // two deviates; the second is kept for the next call.
  double gaussian_polar() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = 0.0;
    double v = 0.0;
    double s = 0.0;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = core::dm::sqrt(-2.0 * core::dm::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }

  double gaussian(double sigma) { return sigma * gaussian(); }

  const std::uint64_t* state() const { return s_; }

 private:
  static const ZigguratTables& tables() {
    static const ZigguratTables& t = ziggurat_tables();
    return t;
  }
  // The rare paths of gaussian() for a point outside the layer's core: the
  // tail (layer 0) and the wedge test; false when the point is rejected.
  bool gaussian_slow(const ZigguratTables& zt, unsigned idx, std::uint64_t j, double& out);

  static constexpr std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

  std::uint64_t s_[4] = {};
  bool has_spare_ = false;
  double spare_ = 0.0;
};

// A generator for one stream of one run.
inline Xoshiro256pp make_stream(std::uint64_t campaign, std::uint64_t run, Stream stream) {
  return Xoshiro256pp(derive_seed(campaign, run, stream));
}

}  // namespace qfusion::sim
