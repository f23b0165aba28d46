#include "qfusion/protocol/recording_stream.hpp"

namespace qfusion::protocol {

namespace {
constexpr const char* kCandumpWhat = "candump log";
constexpr const char* kEdgeWhat = "GPIO edge log";

int rank_class(const FrameIds& ids, const CanFrame& f) { return order_rank(ids, false, f) == 0 ? 0 : 1; }
}  // namespace

bool RecordingStream::open(const std::string& candump_path, const std::string& edge_path, const FrameIds& ids,
                           std::string& error) {
  can_path_ = candump_path;
  gpio_path_ = edge_path;
  ids_ = ids;
  if (!scan_edges(error)) return false;
  if (!ordered_ && !scan_frames(error)) return false;
  streamable_ = ordered_ || streamable_;
  return open_readers(error);
}

bool RecordingStream::scan_edges(std::string& error) {
  if (gpio_path_.empty()) return true;
  EdgeLogReader r;
  if (!r.open(gpio_path_, kEdgeWhat, error)) return false;
  GpioEdge e, last;
  bool first = true;
  while (r.next(e)) {
    if (e.type == EdgeType::Health) {
      ++health_;
      continue;
    }
    ++edges_;
    if (!e.has_frames_before) ordered_ = false;
    if (!first) {
      // add_edge_log: frames_before must not go backwards for the recorded order.
      if (e.frames_before < last.frames_before) ordered_ = false;
      if (e.t < last.t) edges_sorted_ = false;
    }
    last = e;
    first = false;
  }
  if (r.failed()) {
    error = "read error in " + gpio_path_;
    return false;
  }
  return true;
}

bool RecordingStream::scan_frames(std::string& error) {
  CandumpReader r;
  if (!r.open(can_path_, kCandumpWhat, error)) return false;
  CandumpRecord rec;
  bool seen[2] = {false, false};
  hal::TimeNs last[2] = {0, 0};
  bool sorted = edges_sorted_;
  while (sorted && r.next(rec)) {
    const int c = rank_class(ids_, rec.frame);
    const hal::TimeNs t = quantise_can_time(rec.t);
    if (seen[c] && t < last[c]) sorted = false;
    seen[c] = true;
    last[c] = t;
  }
  if (r.failed()) {
    error = "read error in " + can_path_;
    return false;
  }
  streamable_ = sorted;
  return true;
}

bool RecordingStream::open_readers(std::string& error) {
  if (!can_.open(can_path_, kCandumpWhat, error)) return false;
  can_.set_error_sink([this](const std::string& e) {
    if (on_error_) on_error_(can_path_ + " " + e);
  });
  if (!ordered_ && !other_.open(can_path_, kCandumpWhat, error)) return false;
  if (!gpio_path_.empty()) {
    if (!gpio_.open(gpio_path_, kEdgeWhat, error) || !health_reader_.open(gpio_path_, kEdgeWhat, error)) return false;
    gpio_.set_error_sink([this](const std::string& e) {
      if (on_error_) on_error_(gpio_path_ + " " + e);
    });
  }
  return true;
}

std::uint64_t RecordingStream::check_lines() {
  std::uint64_t n = 0;
  auto count = [&](auto& reader, const std::string& path, const char* what, auto record) {
    std::string err;
    if (path.empty() || !reader.open(path, what, err)) return;
    reader.set_error_sink([&](const std::string& e) {
      ++n;
      if (on_error_) on_error_(path + " " + e);
    });
    while (reader.next(record)) {
    }
  };
  CandumpReader c;
  EdgeLogReader g;
  count(c, can_path_, kCandumpWhat, CandumpRecord{});
  count(g, gpio_path_, kEdgeWhat, GpioEdge{});
  return n;
}

bool RecordingStream::next_edge(GpioEdge& e) {
  while (gpio_.next(e)) {
    if (e.type != EdgeType::Health) return true;
  }
  return false;
}

bool RecordingStream::next_frame(CandumpReader& r, int rank, CandumpRecord& out) {
  while (r.next(out)) {
    if (rank_class(ids_, out.frame) == rank) return true;
  }
  return false;
}

bool RecordingStream::next_health(std::uint16_t& flags) {
  GpioEdge e;
  while (health_reader_.next(e)) {
    if (e.type == EdgeType::Health) {
      flags = static_cast<std::uint16_t>(e.seq);
      return true;
    }
  }
  return false;
}

}  // namespace qfusion::protocol
