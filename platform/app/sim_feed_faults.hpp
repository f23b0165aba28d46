// Faults (--fault, repeatable), K = classical sample seq, N = shot seq:
//   bad-crc@K          sample K with its CRC byte inverted
//   wrong-dlc@K        sample K sent with DLC 6
//   unknown-id@K       an extra, well-formed frame on id 0x555 after sample K
//   counter-gap@K      sample K not sent (the counter jumps)
//   missing-trigger@N  shot N not run at all (no edge, no readout): a lost cycle
//   orphan-readout@N   shot N's edge lost, its readout still sent (readout
//                      without a trigger)
//   double-trigger@N   a second edge 3 ms after shot N's edge (a glitch)
//   late-edge@N:MS     shot N ran MS ms late: its edge and its readout(s)
//                      are sent MS ms after their time
//   early-edge@N:MS    shot N's edge MS ms early (its readout on time)
//   extra-edge@N:MS    an extra edge MS ms after shot N's edge (beyond the
//                      glitch filter when MS > gpio.min_cycle_s)
//   burst@K:COUNT      after sample K, COUNT frames back to back at SCHED_FIFO
//                      to overflow the receiver's socket queue: id readout[0],
//                      valid CRC, reserved channel bits set (byte 6 = 0xFC), so
//                      each one that is received is rejected OutOfRange, a
//                      reason no other fault produces: the bad-CRC, DLC and
//                      unknown-id counts stay exactly the injected ones
#pragma once

#include <cstdint>
#include <map>
#include <string>

namespace qfusion::sim_feed {

struct Faults {
  std::map<std::uint32_t, int> bad_crc, wrong_dlc, unknown_id, counter_gap;
  std::map<std::uint32_t, int> missing_trigger, orphan_readout, double_trigger;
  std::map<std::uint32_t, int> late_edge, early_edge, extra_edge;  // N -> ms
  std::map<std::uint32_t, int> burst;  // K -> count
};

// Adds one --fault spec to f; false with a message naming the spec for an
// unknown kind or an index or value that is not a number in range.
bool parse_fault(const std::string& spec, Faults& f, std::string& err);

}  // namespace qfusion::sim_feed
