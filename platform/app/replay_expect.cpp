#include "replay_expect.hpp"

namespace qfusion::app {

bool same_frame(const protocol::CanFrame& a, const protocol::CanFrame& b) {
  bool same = a.id == b.id && a.dlc == b.dlc && a.flags == b.flags;
  for (int k = 0; same && k < a.dlc && k < protocol::kCanFdMaxLen; ++k) same = a.data[k] == b.data[k];
  return same;
}

bool ExpectCompare::open(const std::string& path, protocol::CandumpReader::ErrorFn on_error, std::string& error) {
  if (!reader_.open(path, "candump log", error)) return false;
  reader_.set_error_sink([path, on_error](const std::string& e) {
    if (on_error) on_error(path + " " + e);
  });
  return true;
}

void ExpectCompare::on_frame(const protocol::CanFrame& replayed) {
  ++replayed_;
  if (exhausted_) return;
  protocol::CandumpRecord rec;
  if (!reader_.next(rec)) {
    exhausted_ = true;
    return;
  }
  ++expected_;
  if (!mismatch_ && !same_frame(rec.frame, replayed)) {
    mismatch_ = true;
    first_bad_ = replayed_ - 1;
    bad_expected_ = rec.frame;
    bad_replayed_ = replayed;
  }
}

bool ExpectCompare::finish() {
  protocol::CandumpRecord rec;
  while (!exhausted_ && reader_.next(rec)) ++expected_;
  exhausted_ = true;
  return !reader_.failed();
}

}  // namespace qfusion::app
