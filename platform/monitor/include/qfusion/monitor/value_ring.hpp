// A fixed-capacity ring of the most recent values (oldest overwritten), for
// the monitor's acceleration trace and its last shots. Allocation-free.
#pragma once

#include <cstddef>

namespace qfusion::monitor {

template <typename T, std::size_t N>
class ValueRing {
 public:
  static_assert(N > 0, "a ring holds at least one value");
  void push(const T& v) {
    items_[head_] = v;
    head_ = (head_ + 1) % N;
    if (size_ < N) ++size_;
  }
  std::size_t size() const { return size_; }
  static constexpr std::size_t capacity() { return N; }
  // i = 0 is the oldest value held, size() - 1 the newest.
  const T& at(std::size_t i) const { return items_[(head_ + N - size_ + i) % N]; }
  const T& newest() const { return at(size_ - 1); }
  void clear() { size_ = head_ = 0; }

 private:
  T items_[N]{};
  std::size_t head_ = 0;  // where the next value goes
  std::size_t size_ = 0;
};

}  // namespace qfusion::monitor
