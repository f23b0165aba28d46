#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::protocol {
// skeleton: implementation follows
const char* to_string(Reject) { return "?"; }
Decoder::Decoder(const FrameIds& ids) : ids_(ids) {}
void Decoder::reset() {}
Reject Decoder::decode(const CanFrame&, hal::TimeNs, hal::TimeSource, std::uint32_t, hal::InputEvent&) {
  return Reject::UnknownId;
}
Encoder::Encoder(const FrameIds& ids) : ids_(ids) {}
CanFrame Encoder::classical(const hal::ClassicalSample&) { return {}; }
CanFrame Encoder::readout(const hal::ShotReadout&) { return {}; }
CanFrame Encoder::fused(const hal::FusedOutput&) { return {}; }
int Encoder::status(const hal::ShotStatus&, const core::EngineCounters&, std::uint16_t, CanFrame*) { return 0; }
std::uint8_t crc8(const std::uint8_t*, std::size_t, std::uint8_t init) { return init; }
std::uint8_t frame_crc(std::uint32_t, const std::uint8_t*) { return 0; }
bool decode_fused(const CanFrame&, const FrameIds&, hal::FusedOutput&) { return false; }
bool decode_status(const CanFrame*, const FrameIds&, StatusReadback&) { return false; }
bool StatusAssembler::push(const CanFrame&, StatusReadback&) { return false; }
}  // namespace qfusion::protocol
