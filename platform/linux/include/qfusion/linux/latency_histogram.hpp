// Latency distribution in fixed memory, for a session of any length.
//
// Log-linear buckets: values below 64 ns exactly, above that 64 buckets per
// power of two, so a bucket spans at most 1/64 of its lower edge and its
// mid-point is within 1/128 of any value in it. 0 .. 2^31 ns (2.1 s; larger
// values land in the last bucket, the exact maximum is kept apart): 1664
// buckets of 8 bytes, 13 KiB, where a sample array grows with the session
// (1 MiB held 22 min at 200 Hz, 65 s at 4 kHz). count, min, max and mean
// are exact; the quantiles are the mid-point of the bucket holding the
// sorted sample of that rank (median: rank n/2, p99: rank n*99/100, as a
// sorted array would give), clamped to [min, max].
#pragma once

#include <cstddef>
#include <cstdint>

namespace qfusion::linux_backend {

class LatencyHistogram {
 public:
  static constexpr int kSubBits = 6;
  static constexpr std::int64_t kSub = std::int64_t{1} << kSubBits;
  static constexpr int kMaxLog2 = 31;
  static constexpr std::size_t kBuckets = static_cast<std::size_t>((kMaxLog2 - kSubBits + 1) * kSub);

  // Records one value in ns (negative values count as 0).
  void add(std::int64_t ns);

  std::uint64_t count() const { return n_; }
  std::int64_t min() const { return n_ ? min_ : 0; }
  std::int64_t max() const { return n_ ? max_ : 0; }
  double mean() const { return n_ ? static_cast<double>(sum_) / static_cast<double>(n_) : 0.0; }
  // The value of rank n * num / den (0-based, integer division, clamped to
  // n - 1); 0 when empty. Median: (1, 2); p99: (99, 100).
  std::int64_t quantile(std::uint64_t num, std::uint64_t den) const;

  // Bucket arithmetic (exposed for the tests).
  static std::size_t bucket_of(std::int64_t ns);
  static std::int64_t bucket_low(std::size_t b);
  static std::int64_t bucket_width(std::size_t b);

 private:
  std::uint64_t buckets_[kBuckets] = {};
  std::uint64_t n_ = 0;
  std::int64_t min_ = 0, max_ = 0;
  std::int64_t sum_ = 0;
};

}  // namespace qfusion::linux_backend
