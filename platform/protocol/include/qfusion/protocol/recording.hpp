// A session recording and its replay order (docs/can-protocol.md, "Recording").
//
//   can.log   candump log (-l format) of every input frame the daemon
//             processed, in processing order, stamped with the frame's mapped
//             CLOCK_MONOTONIC receive time floored to 1 us (what the engine saw)
//   gpio.log  edge log (gpio_log.hpp): every GPIO edge in processing order,
//             with frames_before, plus one health record per status set
//
// Replay walks the two files through EventAssembler's processing stage in the
// recorded interleaving (frames_before), so it reproduces the live run.
// Logs without frames_before (hand-made, or from another tool) are merged by
// time with the assembler's ordering rule instead.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "qfusion/protocol/candump.hpp"
#include "qfusion/protocol/event_assembler.hpp"
#include "qfusion/protocol/gpio_log.hpp"
#include "qfusion/protocol/wire_feed.hpp"

namespace qfusion::protocol {

struct Recording {
  std::vector<CandumpRecord> frames;
  std::vector<GpioEdge> edges;          // rising / falling edges, file order
  std::vector<std::uint16_t> health;    // health records, file order
  bool ordered = true;                  // every edge has frames_before
};

// Splits an edge log into edges and health records.
void add_edge_log(Recording& rec, const EdgeLog& log);

// Loads both files. Parse errors ("can.log line N: ...") go to `errors` and
// the bad lines are skipped; false only when a file cannot be read.
bool load_recording(const std::string& candump_path, const std::string& edge_path, Recording& out,
                    std::vector<std::string>& errors);

// Calls fn(const AssembledItem&) for every frame and edge of the recording, as
// the assembler processes them, in the live order. Frames without a stamp get
// time 0. src: the time source given to frame events (not in candump logs).
template <class Fn>
void replay_recording(const Recording& rec, EventAssembler& a, Fn&& fn,
                      hal::TimeSource src = hal::TimeSource::Kernel) {
  const std::size_t nf = rec.frames.size();
  const std::size_t ne = rec.edges.size();
  if (rec.ordered) {
    std::size_t e = 0;
    for (std::size_t i = 0; i < nf; ++i) {
      while (e < ne && rec.edges[e].frames_before <= i) fn(a.process_edge(rec.edges[e++]));
      fn(a.process_frame(rec.frames[i].frame, rec.frames[i].t, src));
    }
    while (e < ne) fn(a.process_edge(rec.edges[e++]));
    return;
  }
  // Time merge: (quantised time, rank, file order), as EventAssembler::pop.
  struct Key {
    hal::TimeNs t;
    int rank;
    std::size_t index;  // < nf: frame, else edge index + nf
  };
  std::vector<Key> keys;
  keys.reserve(nf + ne);
  for (std::size_t i = 0; i < nf; ++i) {
    keys.push_back({quantise_can_time(rec.frames[i].t), order_rank(a.decoder().ids(), false, rec.frames[i].frame), i});
  }
  for (std::size_t i = 0; i < ne; ++i) keys.push_back({rec.edges[i].t, 1, nf + i});
  std::stable_sort(keys.begin(), keys.end(), [](const Key& x, const Key& y) {
    if (x.t != y.t) return x.t < y.t;
    if (x.rank != y.rank) return x.rank < y.rank;
    return x.index < y.index;
  });
  for (const Key& k : keys) {
    if (k.index < nf) {
      fn(a.process_frame(rec.frames[k.index].frame, rec.frames[k.index].t, src));
    } else {
      fn(a.process_edge(rec.edges[k.index - nf]));
    }
  }
}

// Writes a recording (and optionally the transmitted frames) with stdio; not
// for the real-time thread (qfusiond has its own queue-fed recorder that
// writes the same lines).
class RecordingWriter {
 public:
  RecordingWriter() = default;
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  // Any path may be empty (that part is not written).
  bool open(const std::string& candump_path, const std::string& edge_path, const std::string& out_path,
            const std::string& iface, std::string& error);
  void item(const AssembledItem& it);                  // frame -> candump, edge -> edge log
  void health(hal::TimeNs t, std::uint16_t flags, std::uint64_t frames_before);
  void output(hal::TimeNs t, const CanFrame& f);       // transmitted frame -> out log
  bool close(std::string& error);                      // flushes; false on a write error

 private:
  std::FILE* can_ = nullptr;
  std::FILE* gpio_ = nullptr;
  std::FILE* out_ = nullptr;
  char iface_[16] = {};
  bool failed_ = false;
};

// Records an event stream (a simulator scenario) as qfusiond would record it
// receiving the same input over CAN and GPIO: every event goes through
// WireFeed (Encoder) and an EventAssembler (hold 0), and each processed item
// is written. No engine runs, so no health records are written (replay then
// uses 0, as a live run with a healthy bus does).
struct RecordStats {
  std::uint64_t frames = 0;
  std::uint64_t edges = 0;
};
// wire: classical frames or FD batch frames (WireFeed).
RecordStats record_events(hal::EventSource& src, const FrameIds& ids, const TriggerConfig& trigger,
                          RecordingWriter& w, const char* chip = "gpiochip0", std::uint32_t line = 0,
                          const WireOptions& wire = {});

}  // namespace qfusion::protocol
