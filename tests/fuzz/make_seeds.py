#!/usr/bin/env python3
"""Builds the binary seed inputs of tests/fuzz/corpus from a session recording.

    qfusion-sim-record --config platform/examples/qfusiond.toml --out REC --duration 12 --expect
    tests/fuzz/make_seeds.py --rec REC --name sim12 [--config-byte 0]

A recording made with --fd (classical samples in CAN FD batch frames, 0x101)
gives FD codec records (74 bytes, selector bit 6) and the batch samples, at
their receive stamps (period --period-ns), as engine events.

writes corpus/fuzz_engine/<name> (the recording as the engine target's event
encoding, see fuzz_engine.cpp) and corpus/fuzz_can_codec/<name>-* (input and
output frames as the codec target's 18-byte records, see fuzz_can_codec.cpp).
The text seeds (candump, GPIO and TOML excerpts) are plain copies.
"""
import argparse
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))

IDS = {0x100: 0, 0x110: 1, 0x111: 2, 0x200: 3, 0x210: 4}


def read_candump(path):
    frames = []
    for line in open(path):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        stamp, _iface, frame = line.split()[:3]
        sec, frac = stamp.strip("()").split(".")
        t = int(sec) * 1_000_000_000 + int(frac.ljust(9, "0"))
        cid, data = frame.split("#", 1)
        if data.startswith("#"):  # CAN FD: '##', the flags digit, the data
            data = data[2:]
        frames.append((t, int(cid, 16), bytes.fromhex(data)))
    return frames


def read_edges(path):
    edges = []
    for line in open(path):
        f = line.split()
        if not f or f[0].startswith("#") or f[3] != "rising":
            continue
        edges.append((int(f[0]), int(f[4])))
    return edges


def engine_seed(frames, edges, config_byte, period_ns=5_000_000):
    events = []
    for t, cid, d in frames:
        if cid == 0x100:
            raw = struct.unpack("<i", d[0:4])[0]
            events.append((t, 0, raw / 1e6, d[6]))
        elif cid == 0x101:  # batch: sample i at t - age - (n - 1 - i) * period
            n, age_us = d[2] & 0x0F, struct.unpack("<H", d[4:6])[0]
            for i in range(n):
                raw = struct.unpack("<i", d[6 + 5 * i:10 + 5 * i])[0]
                events.append((t - age_us * 1000 - (n - 1 - i) * period_ns, 0, raw / 1e6, d[10 + 5 * i]))
        elif cid in (0x110, 0x111):
            raw = int.from_bytes(d[0:3], "little", signed=True)
            atoms = int.from_bytes(d[3:5], "little")
            events.append((t, 2, raw / 4194304.0, (atoms, d[6] & 3)))
    for t, seq in edges:
        events.append((t, 1, seq, None))
    events.sort(key=lambda e: (e[0], e[1]))
    out = bytearray([config_byte])
    now = 1_000_000_000
    for t, kind, v, extra in events:
        delta = t - now
        absolute = delta % 100_000 != 0 or not -32768 <= delta // 100_000 <= 32767
        op = kind | (0x04 if absolute else 0)
        if kind != 1:
            op |= 0x08  # raw double value: the recorded value exactly
        body = struct.pack("<q", t) if absolute else struct.pack("<h", delta // 100_000)
        if kind == 0:
            body += struct.pack("<d", v) + struct.pack("<B", 1) + struct.pack("<B", extra)
        elif kind == 1:
            body += struct.pack("<h", 0) + struct.pack("<B", 1 if v > 0 else 0)
        else:
            atoms, ch = extra
            body += struct.pack("<d", v) + struct.pack("<H", atoms) + struct.pack("<B", 0) + struct.pack("<B", ch)
        out += bytes([op]) + body
        now = t
    return bytes(out)


def codec_seed(frames, limit):
    out = bytearray()
    for _t, cid, d in frames[:limit]:
        if cid == 0x101:  # FD record: selector 0 with bit 6 (FD) and bit 7 (BRS), 56 more data bytes
            out += (bytes([0xC0]) + struct.pack("<I", cid) + bytes([len(d)]) + d[:8].ljust(8, b"\0") +
                    struct.pack("<I", 0) + d[8:].ljust(56, b"\0"))
            continue
        sel = IDS.get(cid, 5)
        out += bytes([sel]) + struct.pack("<I", cid) + bytes([len(d)]) + d.ljust(8, b"\0") + struct.pack("<I", 0)
    return bytes(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rec", required=True, help="recording dir (can.log, gpio.log, out.log)")
    ap.add_argument("--name", required=True)
    ap.add_argument("--config-byte", type=int, default=0, help="fuzz_engine configuration selector")
    ap.add_argument("--period-ns", type=int, default=5_000_000, help="classical period of batch frames")
    a = ap.parse_args()
    frames = read_candump(os.path.join(a.rec, "can.log"))
    edges = read_edges(os.path.join(a.rec, "gpio.log"))
    with open(os.path.join(HERE, "corpus", "fuzz_engine", a.name), "wb") as f:
        f.write(engine_seed(frames, edges, a.config_byte, a.period_ns))
    with open(os.path.join(HERE, "corpus", "fuzz_can_codec", a.name + "-in"), "wb") as f:
        f.write(codec_seed(frames, 40))
    out_log = os.path.join(a.rec, "out.log")
    if os.path.exists(out_log):
        outs = read_candump(out_log)
        # A status set and the fused frames around it.
        first_status = next((i for i, fr in enumerate(outs) if fr[1] == 0x210), 0)
        with open(os.path.join(HERE, "corpus", "fuzz_can_codec", a.name + "-out"), "wb") as f:
            f.write(codec_seed(outs[max(0, first_status - 4):first_status + 8], 12))


if __name__ == "__main__":
    main()
