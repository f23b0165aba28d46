#include <catch2/catch.hpp>
#include <cstdint>
#include <thread>

#include "qfusion/linux/spsc_queue.hpp"

using qfusion::linux_backend::SpscQueue;

TEST_CASE("spsc: fills to capacity, drops and counts when full, FIFO order") {
  SpscQueue<int, 8> q;
  for (int i = 0; i < 8; ++i) CHECK(q.push(i));
  CHECK_FALSE(q.push(99));
  CHECK(q.dropped() == 1);
  CHECK(q.size_approx() == 8);
  int v = -1;
  for (int i = 0; i < 8; ++i) {
    REQUIRE(q.pop(v));
    CHECK(v == i);
  }
  CHECK_FALSE(q.pop(v));
  // Wraps around.
  for (int r = 0; r < 100; ++r) {
    CHECK(q.push(r));
    REQUIRE(q.pop(v));
    CHECK(v == r);
  }
}

TEST_CASE("spsc: two threads, every record arrives once and in order") {
  struct Rec {
    std::uint64_t seq;
    std::uint64_t check;
  };
  static SpscQueue<Rec, 1024> q;
  constexpr std::uint64_t kN = 300000;
  std::thread producer([] {
    for (std::uint64_t i = 0; i < kN; ++i) {
      while (!q.push(Rec{i, i * 2654435761u})) std::this_thread::yield();
    }
  });
  std::uint64_t expect = 0;
  Rec r{};
  while (expect < kN) {
    if (q.pop(r)) {
      REQUIRE(r.seq == expect);
      REQUIRE(r.check == expect * 2654435761u);
      ++expect;
    }
  }
  producer.join();
  CHECK_FALSE(q.pop(r));
}
