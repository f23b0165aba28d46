#!/usr/bin/env python3
"""Validates platform/dbc/qfusion.dbc with cantools against frames the
encoder produced (a qfusion-sim-record session: inputs and expected outputs).

Every frame must decode; each decoded signal is compared with an independent
decoding of the documented layout (docs/can-protocol.md), and each CRC is
recomputed (CRC-8 SAE J1850 over the little-endian id and bytes 0..6).

Exit 77 (ctest: skipped) when cantools is not installed: Debian 12 has no
python3-cantools package. The C++ test platform_dbc_tests checks the same
DBC with its own reader either way.
"""
import argparse
import os
import subprocess
import sys
import tempfile

try:
    import cantools  # noqa: F401
except ImportError:
    print("*" * 72)
    print("SKIPPED: python3 cantools is not installed (Debian 12 does not package it).")
    print("The DBC is still checked by platform_dbc_tests (C++ reader).")
    print("*" * 72)
    sys.exit(77)


def crc8(data, init=0xFF):
    c = init
    for b in data:
        c ^= b
        for _ in range(8):
            c = ((c << 1) ^ 0x1D) & 0xFF if c & 0x80 else (c << 1) & 0xFF
    return c ^ 0xFF


def read_candump(path):
    frames = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            _, _, frame = line.split()
            ident, data = frame.split("#")
            frames.append((int(ident, 16), bytes.fromhex(data)))
    return frames


def field(data, start, length, signed):
    word = int.from_bytes(data, "little")
    v = (word >> start) & ((1 << length) - 1)
    if signed and v & (1 << (length - 1)):
        v -= 1 << length
    return v


def expected(ident, data):
    """The documented layout, decoded without the DBC."""
    if ident == 0x100:
        return {"Accel": field(data, 0, 32, True) * 1e-6, "SampleCounter": field(data, 32, 16, False),
                "StatusSaturated": field(data, 48, 1, False)}
    if ident in (0x110, 0x111):
        return {"Signal": field(data, 0, 24, True) * 2.0 ** -22, "Atoms": field(data, 24, 16, False),
                "ShotCounter": field(data, 40, 8, False), "Channel": field(data, 48, 2, False)}
    if ident == 0x200:
        return {"FusedAccel": field(data, 0, 32, True) * 1e-6, "FusedAccelSigma": field(data, 32, 12, False) * 1e-6,
                "FusedCounter": field(data, 44, 4, False), "FlagBiasConverged": field(data, 48, 1, False)}
    if ident == 0x210:
        mux = field(data, 0, 2, False)
        out = {"StatusMux": mux, "StatusCounter": field(data, 2, 6, False)}
        if mux == 0:
            out.update({"Fringe": field(data, 8, 24, True), "Decision": field(data, 32, 4, False),
                        "Branch": field(data, 36, 2, True), "PWrongNegLog10": field(data, 40, 8, False) * 0.25,
                        "Margin": field(data, 48, 8, False) * 0.5})
        elif mux == 1:
            out.update({"Bias": field(data, 8, 32, True) * 1e-9, "ClassicalFaults": field(data, 40, 16, False)})
        elif mux == 2:
            out.update({"ScaleFactor": field(data, 8, 24, True) * 1e-8, "BiasSigma": field(data, 32, 24, False) * 1e-9})
        else:
            out.update({"HealthCanErrorWarning": field(data, 8, 1, False), "ShotsRejected": field(data, 24, 16, False),
                        "TriggerFaults": field(data, 40, 8, False), "ReadoutFaults": field(data, 48, 8, False)})
        return out
    raise ValueError("unexpected id 0x%X" % ident)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dbc", required=True)
    ap.add_argument("--sim-record", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--emulator", default="", help="'|'-separated runner for a cross-built --sim-record (qemu-user)")
    a = ap.parse_args()
    runner = [x for x in a.emulator.split("|") if x]
    db = cantools.database.load_file(a.dbc, strict=True)
    with tempfile.TemporaryDirectory() as d:
        subprocess.run(runner + [a.sim_record, "--config", a.config, "--out", d, "--duration", "5", "--expect"], check=True,
                       stdout=subprocess.DEVNULL)
        frames = read_candump(os.path.join(d, "can.log")) + read_candump(os.path.join(d, "out.log"))
    bad = 0
    seen = set()
    for ident, data in frames:
        if crc8(ident.to_bytes(4, "little") + data[:7]) != data[7]:
            print("bad CRC: %03X#%s" % (ident, data.hex()))
            bad += 1
        msg = db.get_message_by_frame_id(ident)
        dec = msg.decode(data, decode_choices=False, scaling=True)
        for k, v in expected(ident, data).items():
            if abs(dec[k] - v) > 1e-9 * max(1.0, abs(v)):
                print("%s.%s: cantools %r, layout %r (frame %03X#%s)" % (msg.name, k, dec[k], v, ident, data.hex()))
                bad += 1
        seen.add(ident if ident != 0x210 else (ident, data[0] & 3))
    need = {0x100, 0x110, 0x200, (0x210, 0), (0x210, 1), (0x210, 2), (0x210, 3)}
    missing = need - seen
    if missing:
        print("frames not seen:", missing)
        bad += 1
    print("%d frames decoded with cantools, %d problems" % (len(frames), bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
