// qfusion-replay --expect: the replayed output frames compared, in order,
// with an expected candump log (stamps ignored) read alongside the replay, a
// frame at a time, so the comparison takes the same memory for any length.
#pragma once

#include <cstdint>
#include <string>

#include "qfusion/protocol/log_reader.hpp"

namespace qfusion::app {

class ExpectCompare {
 public:
  // false (with error) when the file cannot be opened. Bad lines of the
  // expected log go to on_error as "<path> line N: reason" and are skipped.
  bool open(const std::string& path, protocol::CandumpReader::ErrorFn on_error, std::string& error);
  void on_frame(const protocol::CanFrame& replayed);  // the next replayed frame
  // After the last frame: reads the rest of the expected log (its count).
  // false when a read error cut it short.
  bool finish();

  bool same() const { return !mismatch_ && expected_ == replayed_; }
  std::uint64_t expected() const { return expected_; }
  std::uint64_t replayed() const { return replayed_; }
  // The first frame that differs (both logs have it), when there is one.
  bool has_difference() const { return mismatch_; }
  std::uint64_t first_difference() const { return first_bad_; }
  const protocol::CanFrame& expected_frame() const { return bad_expected_; }
  const protocol::CanFrame& replayed_frame() const { return bad_replayed_; }

 private:
  protocol::CandumpReader reader_;
  bool exhausted_ = false;  // the expected log has no more frames
  bool mismatch_ = false;
  std::uint64_t expected_ = 0, replayed_ = 0, first_bad_ = 0;
  protocol::CanFrame bad_expected_{}, bad_replayed_{};
};

bool same_frame(const protocol::CanFrame& a, const protocol::CanFrame& b);

}  // namespace qfusion::app
