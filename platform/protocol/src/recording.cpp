#include "qfusion/protocol/recording.hpp"

#include <cerrno>
#include <cstring>

#include "qfusion/protocol/wire_feed.hpp"

namespace qfusion::protocol {

void add_edge_log(Recording& rec, const EdgeLog& log) {
  for (const GpioEdge& e : log.edges) {
    if (e.type == EdgeType::Health) {
      rec.health.push_back(static_cast<std::uint16_t>(e.seq));
    } else {
      if (!e.has_frames_before) rec.ordered = false;
      rec.edges.push_back(e);
    }
  }
  // frames_before must not go backwards for the recorded order to be usable.
  for (std::size_t i = 1; i < rec.edges.size(); ++i) {
    if (rec.edges[i].frames_before < rec.edges[i - 1].frames_before) rec.ordered = false;
  }
}

bool load_recording(const std::string& candump_path, const std::string& edge_path, Recording& out,
                    std::vector<std::string>& errors) {
  out = Recording{};
  CandumpLog can;
  std::string err;
  if (!read_candump_file(candump_path, can, err)) {
    errors.push_back(err);
    return false;
  }
  for (const auto& e : can.errors) errors.push_back(candump_path + " " + e);
  out.frames = std::move(can.records);
  if (!edge_path.empty()) {
    EdgeLog edges;
    if (!read_edge_log_file(edge_path, edges, err)) {
      errors.push_back(err);
      return false;
    }
    for (const auto& e : edges.errors) errors.push_back(edge_path + " " + e);
    add_edge_log(out, edges);
  }
  return true;
}

RecordingWriter::~RecordingWriter() {
  std::string ignored;
  close(ignored);
}

bool RecordingWriter::open(const std::string& candump_path, const std::string& edge_path,
                           const std::string& out_path, const std::string& iface, std::string& error) {
  std::snprintf(iface_, sizeof iface_, "%s", iface.c_str());
  auto open_one = [&](const std::string& p, std::FILE*& f) {
    if (p.empty()) return true;
    f = std::fopen(p.c_str(), "w");
    if (f == nullptr) {
      error = "cannot create '" + p + "': " + std::strerror(errno);
      return false;
    }
    return true;
  };
  if (!open_one(candump_path, can_) || !open_one(edge_path, gpio_) || !open_one(out_path, out_)) return false;
  if (gpio_ != nullptr) std::fputs(kEdgeLogHeader, gpio_);
  return true;
}

void RecordingWriter::item(const AssembledItem& it) {
  char line[kCandumpLineMax];
  if (it.kind == AssembledItem::Kind::Frame) {
    if (can_ == nullptr) return;
    const int n = format_candump_line(line, sizeof line, it.t, iface_, it.frame);
    if (n < 0 || std::fwrite(line, 1, static_cast<std::size_t>(n), can_) != static_cast<std::size_t>(n)) failed_ = true;
  } else {
    if (gpio_ == nullptr) return;
    const int n = format_edge_line(line, sizeof line, it.edge);
    if (n < 0 || std::fwrite(line, 1, static_cast<std::size_t>(n), gpio_) != static_cast<std::size_t>(n)) failed_ = true;
  }
}

void RecordingWriter::health(hal::TimeNs t, std::uint16_t flags, std::uint64_t frames_before) {
  if (gpio_ == nullptr) return;
  char line[kCandumpLineMax];
  const int n = format_edge_line(line, sizeof line, health_record(t, flags, frames_before));
  if (n < 0 || std::fwrite(line, 1, static_cast<std::size_t>(n), gpio_) != static_cast<std::size_t>(n)) failed_ = true;
}

void RecordingWriter::output(hal::TimeNs t, const CanFrame& f) {
  if (out_ == nullptr) return;
  char line[kCandumpLineMax];
  const int n = format_candump_line(line, sizeof line, t, iface_, f);
  if (n < 0 || std::fwrite(line, 1, static_cast<std::size_t>(n), out_) != static_cast<std::size_t>(n)) failed_ = true;
}

bool RecordingWriter::close(std::string& error) {
  for (std::FILE** f : {&can_, &gpio_, &out_}) {
    if (*f != nullptr) {
      if (std::fclose(*f) != 0) failed_ = true;
      *f = nullptr;
    }
  }
  if (failed_) error = "write error while recording";
  return !failed_;
}

RecordStats record_events(hal::EventSource& src, const FrameIds& ids, const TriggerConfig& trigger,
                          RecordingWriter& w, const char* chip, std::uint32_t line, const WireOptions& wire) {
  RecordStats st;
  EventAssembler a(ids, trigger);
  WireFeed feed(src, ids, chip, line, wire);
  WireItem wi;
  while (feed.next(wi)) {
    receive(a, wi, [&](const AssembledItem& it) {
      w.item(it);
      if (it.kind == AssembledItem::Kind::Frame) {
        ++st.frames;
      } else {
        ++st.edges;
      }
    });
  }
  return st;
}

}  // namespace qfusion::protocol
