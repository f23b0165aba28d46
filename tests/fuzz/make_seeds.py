#!/usr/bin/env python3
"""Builds the binary seed inputs of tests/fuzz/corpus from a session recording.

    qfusion-sim-record --config platform/examples/qfusiond.toml --out REC --duration 12 --expect
    tests/fuzz/make_seeds.py --rec REC --name sim12 [--config-byte 0]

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
        cid, data = frame.split("#")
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


def engine_seed(frames, edges, config_byte):
    events = []
    for t, cid, d in frames:
        if cid == 0x100:
            raw = struct.unpack("<i", d[0:4])[0]
            events.append((t, 0, raw / 1e6, d[6]))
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
        sel = IDS.get(cid, 5)
        out += bytes([sel]) + struct.pack("<I", cid) + bytes([len(d)]) + d.ljust(8, b"\0") + struct.pack("<I", 0)
    return bytes(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rec", required=True, help="recording dir (can.log, gpio.log, out.log)")
    ap.add_argument("--name", required=True)
    ap.add_argument("--config-byte", type=int, default=0, help="fuzz_engine configuration selector")
    a = ap.parse_args()
    frames = read_candump(os.path.join(a.rec, "can.log"))
    edges = read_edges(os.path.join(a.rec, "gpio.log"))
    with open(os.path.join(HERE, "corpus", "fuzz_engine", a.name), "wb") as f:
        f.write(engine_seed(frames, edges, a.config_byte))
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
