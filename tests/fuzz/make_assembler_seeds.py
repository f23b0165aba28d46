#!/usr/bin/env python3
"""Writes the seed inputs of the fuzz_assembler target (tests/fuzz/corpus/fuzz_assembler):
a nominal 1 Hz interferometer cycle with 200 Hz classical frames and one
readout 20 ms after each trigger, and the same with one edge 577 ms late,
one edge missing and one doubled (the resync cases), and 4 kHz input in CAN FD
batch frames of 8 samples (fd-batch). Encoding: see
fuzz_assembler.cpp (an 8-byte header, then 8-byte operations).

    tests/fuzz/make_assembler_seeds.py
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "corpus", "fuzz_assembler")

# cycle 1 s, glitch 100 ms, missing factor 1.5, resync after 2,
# readout window 2 .. 100 ms after its trigger, hold 0, first seq 0.
HEADER = bytes([2, 1, 4, 2, 2, 98, 0, 0])


def op(code, *payload):
    b = bytes([code]) + bytes(payload)
    return b + bytes(8 - len(b))


def classical(step_tenth_ms, accel_mm, seq_step=1):
    lo, hi = struct.pack("<h", accel_mm)
    return op(0, step_tenth_ms, lo, hi, seq_step)


def batch(step_tenth_ms, accel_mm, n, age_10us=2):
    """An FD batch frame of n samples (p[5] bit 7), sent age_10us * 10 us after its last one."""
    lo, hi = struct.pack("<h", accel_mm)
    return op(0, step_tenth_ms, lo, hi, 1, 0x80 | (n - 1), age_10us)


def readout(dt_ms, channel, counter, signal):
    lo, hi = struct.pack("<h", signal)
    return op(1, dt_ms, channel, counter & 0xFF, lo, hi, 100)


def edge(dt_ms):
    return op(3, dt_ms & 0xFF, dt_ms >> 8)


def fd_session(cycles=3, per_batch=8):
    """4 kHz input in batches: a frame of per_batch samples every per_batch * 0.25 ms
    (op 0 steps in 0.1 ms), a readout 2 ms after each trigger."""
    step = int(per_batch * 0.25 / 0.1)
    frames = 1000 * 10 // step  # per 1 s cycle
    ops = []
    for k in range(cycles):
        ops.append(edge(0))
        ops.append(batch(step, 2000, per_batch))
        ops.append(readout(0, 0, k, 12000 - 300 * (k % 7)))
        ops += [batch(step, 2000 + (k % 5), per_batch)] * (frames - 1)
        ops.append(op(5))
    return HEADER + b"".join(ops)


def session(cycles=6, late=None, missing=None, double=None):
    ops = []
    for k in range(cycles):
        shift = 577 if k == late else 0
        if k != missing:
            if shift:
                ops += [classical(50, 2000)] * (shift // 5)
            ops.append(edge(0))
        if k == double:
            ops += [classical(50, 2000)] * 60
            ops.append(edge(0))
        ops += [classical(50, 2000)] * 4
        ops.append(readout(0, 0, k, 12000 - 300 * (k % 7)))
        n = 196 - (shift // 5) - (60 if k == double else 0)
        ops += [classical(50, 2000 + (k % 5))] * n
        ops.append(op(5))
    return HEADER + b"".join(ops)


def main():
    os.makedirs(OUT, exist_ok=True)
    seeds = {
        "nominal": session(),
        "late-edge": session(late=2),
        "missing-edge": session(missing=2),
        "double-edge": session(double=2),
        "fd-batch": fd_session(),
    }
    for name, data in seeds.items():
        with open(os.path.join(OUT, name), "wb") as f:
            f.write(data)
        print(f"{name}: {len(data)} bytes")


if __name__ == "__main__":
    main()
