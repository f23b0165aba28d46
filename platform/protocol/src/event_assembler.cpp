#include "qfusion/protocol/event_assembler.hpp"

namespace qfusion::protocol {
// skeleton: implementation follows
hal::TimeNs quantise_can_time(hal::TimeNs t) { return t; }
EventAssembler::EventAssembler(const FrameIds& ids) : ids_(ids), decoder_(ids) {}
bool EventAssembler::push_frame(const CanFrame&, hal::TimeNs, hal::TimeSource) { return false; }
bool EventAssembler::push_edge(const GpioEdge&) { return false; }
bool EventAssembler::pop(hal::TimeNs, AssembledItem&) { return false; }
bool EventAssembler::pop_all(AssembledItem&) { return false; }
AssembledItem EventAssembler::process_frame(const CanFrame&, hal::TimeNs, hal::TimeSource) { return {}; }
AssembledItem EventAssembler::process_edge(const GpioEdge&) { return {}; }
bool EventAssembler::insert(const Slot&) { return false; }
bool EventAssembler::before(const Slot&, const Slot&) { return false; }
}  // namespace qfusion::protocol
