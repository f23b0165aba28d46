// Output sinks for tests: one that records everything, one that never allocates.
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

#include "qfusion/hal/interfaces.hpp"

namespace qfusion::testsupport {

class RecordingSink : public hal::OutputSink {
 public:
  void on_fused(const hal::FusedOutput& out) override { fused.push_back(out); }
  void on_shot(const hal::ShotStatus& status) override { shots.push_back(status); }
  std::vector<hal::FusedOutput> fused;
  std::vector<hal::ShotStatus> shots;
};

// FNV-1a over the bits of every field (field by field: no struct padding).
class Fnv1a {
 public:
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h_ ^= b[i];
      h_ *= 1099511628211ull;
    }
  }
  template <class T>
  void value(const T& v) {
    unsigned char buf[sizeof(T)];
    std::memcpy(buf, &v, sizeof(T));
    bytes(buf, sizeof(T));
  }
  std::uint64_t digest() const { return h_; }

 private:
  std::uint64_t h_ = 1469598103934665603ull;
};

inline void hash_fused(Fnv1a& h, const hal::FusedOutput& o) {
  h.value(o.t);
  h.value(o.seq);
  h.value(o.accel);
  h.value(o.accel_sigma);
  h.value(o.bias);
  h.value(o.scale_factor);
  h.value(o.velocity);
  h.value(o.position);
  h.value(o.fringe);
  h.value(o.flags);
}

inline void hash_shot(Fnv1a& h, const hal::ShotStatus& s) {
  h.value(s.t_trigger);
  h.value(s.seq);
  h.value(s.decision);
  h.value(s.channel_mask);
  h.value(s.branch);
  h.value(s.fringe);
  h.value(s.a_prior);
  h.value(s.a_prior_sigma);
  h.value(s.a_quantum);
  h.value(s.a_quantum_sigma);
  h.value(s.p_wrong);
  h.value(s.margin);
  h.value(s.innovation);
  h.value(s.bias);
  h.value(s.bias_sigma);
  h.value(s.scale_factor);
}

// Never allocates after construction: running hashes and counts only.
class HashingSink : public hal::OutputSink {
 public:
  void on_fused(const hal::FusedOutput& out) override {
    hash_fused(fused_hash, out);
    ++fused_count;
    if (out.flags & hal::fused_flags::kHeld) ++held_count;
  }
  void on_shot(const hal::ShotStatus& status) override {
    hash_shot(shot_hash, status);
    ++shot_count;
  }
  Fnv1a fused_hash;
  Fnv1a shot_hash;
  std::uint64_t fused_count = 0;
  std::uint64_t shot_count = 0;
  std::uint64_t held_count = 0;
};

}  // namespace qfusion::testsupport
