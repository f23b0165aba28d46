// The fixed-memory parts of the daemon's footprint: the sized helper
// threads and the latency histogram (docs/linux-backend.md, "Footprint").
#include <pthread.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "qfusion/linux/latency_histogram.hpp"
#include "qfusion/linux/sized_thread.hpp"

using namespace qfusion::linux_backend;

namespace {
struct Seen {
  std::size_t stack = 0;
  char name[16] = {};
};
void observe(void* p) {
  Seen& s = *static_cast<Seen*>(p);
  pthread_attr_t a;
  if (pthread_getattr_np(pthread_self(), &a) == 0) {
    pthread_attr_getstacksize(&a, &s.stack);
    pthread_attr_destroy(&a);
  }
  pthread_getname_np(pthread_self(), s.name, sizeof s.name);
}
}  // namespace

TEST_CASE("sized thread: runs with the stack size and name it was given") {
  Seen seen;
  SizedThread t;
  std::string err;
  REQUIRE(t.start(64 * 1024, "qf-test", observe, &seen, err));
  t.join();
  // The size asked for, raised to the platform's minimum and rounded up to
  // a page: 64 KiB on x86-64 (minimum 16 KiB), 128 KiB on aarch64, whose
  // glibc minimum is 128 KiB (pages of up to 64 KiB).
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  const auto min = static_cast<std::size_t>(sysconf(_SC_THREAD_STACK_MIN));
  const auto expected = [&](std::size_t r) { return (std::max(r, min) + page - 1) / page * page; };
  CHECK(t.stack_bytes() == expected(64 * 1024));
  CHECK(seen.stack == t.stack_bytes());          // the thread runs on it
  CHECK(seen.stack <= 256 * 1024);               // not the 8 MiB default a std::thread gets
  CHECK(std::string(seen.name) == "qf-test");
  CHECK(thread_stack_size(1) == expected(1));    // below the minimum: raised to it
  CHECK(thread_stack_size(64 * 1024 + 1) == expected(64 * 1024 + 1));  // page-rounded
}

TEST_CASE("latency histogram: every value lies in its bucket, buckets within 1/64 of their value") {
  std::mt19937_64 rng(20261218);
  for (int i = 0; i < 200000; ++i) {
    const std::int64_t v = static_cast<std::int64_t>(rng() % (std::uint64_t{1} << (1 + rng() % 31)));
    const std::size_t b = LatencyHistogram::bucket_of(v);
    REQUIRE(b < LatencyHistogram::kBuckets);
    const std::int64_t lo = LatencyHistogram::bucket_low(b), w = LatencyHistogram::bucket_width(b);
    REQUIRE(lo <= v);
    REQUIRE(v < lo + w);
    REQUIRE(w <= std::max<std::int64_t>(1, lo / 64));
  }
  CHECK(LatencyHistogram::bucket_of(-5) == 0);
  CHECK(LatencyHistogram::bucket_of(INT64_MAX) == LatencyHistogram::kBuckets - 1);
}

TEST_CASE("latency histogram: median and p99 within 1/128 of the sorted samples, count min max mean exact") {
  // Latency-like values: log-normal around 200 us with a tail to ~50 ms,
  // and one stall beyond the 2.1 s range (kept exactly as the max).
  std::mt19937_64 rng(7);
  std::lognormal_distribution<double> d(std::log(200e3), 0.8);
  LatencyHistogram h;
  std::vector<std::int64_t> v;
  for (int i = 0; i < 100001; ++i) {
    const std::int64_t x = static_cast<std::int64_t>(d(rng));
    v.push_back(x);
    h.add(x);
  }
  v.push_back(5'000'000'000);
  h.add(5'000'000'000);
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  CHECK(h.count() == n);
  CHECK(h.min() == v.front());
  CHECK(h.max() == v.back());
  double sum = 0;
  for (auto x : v) sum += static_cast<double>(x);
  CHECK(h.mean() == Approx(sum / static_cast<double>(n)).epsilon(1e-12));
  // The mid-point of a bucket of width <= lo/64 is within lo/128 of any value in it.
  const std::int64_t med = v[n / 2], p99 = v[n * 99 / 100];
  CHECK(std::abs(h.quantile(1, 2) - med) <= med / 128 + 1);
  CHECK(std::abs(h.quantile(99, 100) - p99) <= p99 / 128 + 1);
  CHECK(h.quantile(1, 1) == v.back());
  CHECK(LatencyHistogram().quantile(1, 2) == 0);
}
