#include "qfusion/linux/latency_histogram.hpp"

#include <algorithm>

namespace qfusion::linux_backend {

std::size_t LatencyHistogram::bucket_of(std::int64_t ns) {
  if (ns < kSub) return static_cast<std::size_t>(ns < 0 ? 0 : ns);
  const std::uint64_t v = std::min<std::uint64_t>(static_cast<std::uint64_t>(ns), (std::uint64_t{1} << kMaxLog2) - 1);
  const int e = 63 - __builtin_clzll(v);  // v >= 64: e >= kSubBits
  const int shift = e - kSubBits;
  const std::uint64_t m = v >> shift;  // kSub .. 2 kSub - 1
  return static_cast<std::size_t>(shift + 1) * static_cast<std::size_t>(kSub) + static_cast<std::size_t>(m - kSub);
}

std::int64_t LatencyHistogram::bucket_low(std::size_t b) {
  const std::size_t sub = static_cast<std::size_t>(kSub);
  if (b < sub) return static_cast<std::int64_t>(b);
  const int shift = static_cast<int>(b / sub) - 1;
  return static_cast<std::int64_t>(b % sub + sub) << shift;
}

std::int64_t LatencyHistogram::bucket_width(std::size_t b) {
  const std::size_t sub = static_cast<std::size_t>(kSub);
  return b < sub ? 1 : std::int64_t{1} << (b / sub - 1);
}

void LatencyHistogram::add(std::int64_t ns) {
  if (ns < 0) ns = 0;
  const std::size_t b = bucket_of(ns);
  buckets_[b]++;
  min_ = n_ == 0 ? ns : std::min(min_, ns);
  max_ = n_ == 0 ? ns : std::max(max_, ns);
  sum_ += ns;
  n_++;
}

std::int64_t LatencyHistogram::quantile(std::uint64_t num, std::uint64_t den) const {
  if (n_ == 0 || den == 0) return 0;
  std::uint64_t rank = n_ / den * num + n_ % den * num / den;  // n * num / den without overflow for num <= den
  if (rank >= n_) rank = n_ - 1;
  if (rank == n_ - 1) return max_;  // the extremes are known exactly
  if (rank == 0) return min_;
  std::uint64_t seen = 0;
  for (std::size_t b = 0; b < kBuckets; ++b) {
    seen += buckets_[b];
    if (seen > rank) {
      const std::int64_t mid = bucket_low(b) + (bucket_width(b) - 1) / 2;
      return std::clamp(mid, min_, max_);
    }
  }
  return max_;
}

}  // namespace qfusion::linux_backend
