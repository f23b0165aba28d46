// The CAN codec tests' fixtures: the default frame ids, a classical sample and
// a readout with fixed times, one decode at a fixed receive time, and re-sealing
// a frame's CRC after editing its bytes.
#pragma once

#include <cstdint>

#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::protocol::codec_test {

inline const FrameIds kIds{};

inline hal::ClassicalSample classical(double a, std::uint32_t seq, std::uint8_t status = 0) {
  hal::ClassicalSample s;
  s.t = 1000;
  s.accel = a;
  s.seq = seq;
  s.status = status;
  return s;
}

inline hal::ShotReadout readout(double signal, double atoms, std::uint32_t seq, std::uint8_t ch = 0) {
  hal::ShotReadout r;
  r.t_rx = 2000;
  r.seq = seq;
  r.channel = ch;
  r.signal = signal;
  r.atoms = atoms;
  return r;
}

inline Reject decode1(Decoder& d, const CanFrame& f, hal::InputEvent& ev, std::uint32_t latest = 0) {
  return d.decode(f, 5000, hal::TimeSource::Kernel, latest, ev);
}

inline void reseal(CanFrame& f) { f.data[7] = frame_crc(f.id, f.data); }

}  // namespace qfusion::protocol::codec_test
