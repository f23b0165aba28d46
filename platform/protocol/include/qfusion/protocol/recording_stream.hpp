// A session recording replayed from its files in bounded memory: the
// candump and edge logs are read a line at a time, in the order
// replay_recording (recording.hpp) gives the loaded recording, so the
// assembler sees the same items and replay stays bit-identical.
//
//   recorded order (every edge has frames_before, never decreasing):
//     one reader per file, edges put before frame frames_before
//   merged by time (the other logs): the stable sort's key (quantised time,
//     rank, file order) as a three-way merge of the rank-0 frames (classical,
//     batch), the edges (rank 1) and the other frames (rank 2) -- two
//     readers on the candump log, each taking one rank. Equal to the sort
//     only when each of the three is in time order, which open() checks
//     (streamable()); a log that is not must be loaded and sorted instead.
//   health records: a third reader on the edge log, one per status set.
//
// open() reads the edge log once (its order) and, for a log merged by time,
// the candump log once (its time order); replay() then reads each once more.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "qfusion/protocol/event_assembler.hpp"
#include "qfusion/protocol/log_reader.hpp"

namespace qfusion::protocol {

class RecordingStream {
 public:
  using ErrorFn = std::function<void(const std::string&)>;

  // edge_path may be empty (no edges). ids: the frames' tie ranks. false
  // (with error) when a file cannot be opened or read.
  bool open(const std::string& candump_path, const std::string& edge_path, const FrameIds& ids,
            std::string& error);
  // Bad lines of both files during replay(), as load_recording words them
  // ("<path> line N: reason").
  void set_error_sink(ErrorFn fn) { on_error_ = std::move(fn); }

  bool ordered() const { return ordered_; }        // the recorded order (frames_before)
  bool streamable() const { return streamable_; }  // replay() equals replay_recording()
  std::uint64_t edges() const { return edges_; }   // rising / falling edges in the edge log
  std::uint64_t health_records() const { return health_; }

  // Every bad line of both files to the sink, without replaying; their count.
  // (--strict: a recording with any is refused before anything is written.)
  std::uint64_t check_lines();

  // As replay_recording(rec, a, fn, src) on the loaded files. Once.
  template <class Fn>
  bool replay(EventAssembler& a, Fn&& fn, hal::TimeSource src = hal::TimeSource::Kernel);

  // The next health record, in file order (the n-th status set takes the
  // n-th); false when there is none left.
  bool next_health(std::uint16_t& flags);

  std::uint64_t frames() const { return can_.records(); }  // read by replay() so far
  std::uint64_t bad_lines() const { return can_.errors() + gpio_.errors(); }
  // A read error cut a file short during replay() (error()).
  bool failed() const { return can_.failed() || other_.failed() || gpio_.failed() || health_reader_.failed(); }
  const std::string& error() const { return error_; }

 private:
  bool next_edge(GpioEdge& e);                 // rising / falling only
  bool next_frame(CandumpReader& r, int rank_class, CandumpRecord& out);  // rank_class 0: rank 0, 1: the rest
  bool open_readers(std::string& error);
  bool scan_edges(std::string& error);         // ordered_, edge / health counts, edge time order
  bool scan_frames(std::string& error);        // candump time order per rank

  std::string can_path_, gpio_path_;
  FrameIds ids_{};
  CandumpReader can_, other_;
  EdgeLogReader gpio_, health_reader_;
  ErrorFn on_error_;
  bool ordered_ = true, streamable_ = true, edges_sorted_ = true;
  std::uint64_t edges_ = 0, health_ = 0;
  std::string error_;
};

template <class Fn>
bool RecordingStream::replay(EventAssembler& a, Fn&& fn, hal::TimeSource src) {
  CandumpRecord r;
  GpioEdge e;
  bool have_e = next_edge(e);
  if (ordered_) {
    std::uint64_t i = 0;
    while (can_.next(r)) {
      while (have_e && e.frames_before <= i) {
        fn(a.process_edge(e));
        have_e = next_edge(e);
      }
      fn(a.process_frame(r.frame, r.t, src));
      ++i;
    }
    while (have_e) {
      fn(a.process_edge(e));
      have_e = next_edge(e);
    }
    return !failed();
  }
  // Three heads; their ranks differ, so (time, rank) alone orders them.
  CandumpRecord r2;
  bool have_0 = next_frame(can_, 0, r);
  bool have_2 = next_frame(other_, 1, r2);
  while (have_0 || have_2 || have_e) {
    const hal::TimeNs t0 = have_0 ? quantise_can_time(r.t) : 0;
    const hal::TimeNs t2 = have_2 ? quantise_can_time(r2.t) : 0;
    // The head with the least (t, rank): 0 rank-0 frame, 1 edge, 2 other frame.
    // Ties go to the lower rank: a later head must be strictly earlier.
    int pick = -1;
    hal::TimeNs best = 0;
    if (have_0) {
      pick = 0;
      best = t0;
    }
    if (have_e && (pick < 0 || e.t < best)) {
      pick = 1;
      best = e.t;
    }
    if (have_2 && (pick < 0 || t2 < best)) pick = 2;
    if (pick == 0) {
      fn(a.process_frame(r.frame, r.t, src));
      have_0 = next_frame(can_, 0, r);
    } else if (pick == 1) {
      fn(a.process_edge(e));
      have_e = next_edge(e);
    } else {
      fn(a.process_frame(r2.frame, r2.t, src));
      have_2 = next_frame(other_, 1, r2);
    }
  }
  return !failed();
}

}  // namespace qfusion::protocol
