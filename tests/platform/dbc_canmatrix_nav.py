#!/usr/bin/env python3
"""The navigation frames (0x220) and the navigation reset command (0x120)
read with canmatrix (python3-canmatrix) from platform/dbc/qfusion.dbc, an
independent DBC reader, against qfusion's own codec.

A qfusion-sim-record session with [output] navigation_rate_hz = 10 and
[can] nav_reset_enabled = true gets one reset command inserted into its
can.log at 40 % of the session; qfusion-replay replays it (--out-candump,
--csv: FILE is the engine's per-sample outputs, FILE.nav.csv every
navigation set as the codec decodes it). Then, for every navigation frame:
the CRC and the DBC's Crc signal, canmatrix decodes exactly the documented
signals for its multiplexor value (same raw and physical values); every set
equals the codec's readback (FILE.nav.csv) and its Velocity / Position are
the engine's values at the set's SampleCounter quantised as the encoder does;
NavResets steps 0 -> 1 once and the first set after it is within one
navigation period of motion of the new origin. The inserted command frame
decodes with canmatrix to Command 1 and its counter.

Exit 77 only when canmatrix cannot be imported (CI=true: 1).
"""
import argparse
import csv
import logging
import math
import os
import re
import subprocess
import sys
import tempfile

logging.getLogger("canmatrix").setLevel(logging.ERROR)
try:
    import canmatrix
    import canmatrix.formats
except ImportError as e:
    print("canmatrix not importable (%s); install python3-canmatrix" % e)
    sys.exit(1 if os.environ.get("CI") == "true" else 77)


def crc8(data, init=0xFF):
    c = init
    for b in data:
        c ^= b
        for _ in range(8):
            c = ((c << 1) ^ 0x1D) & 0xFF if c & 0x80 else (c << 1) & 0xFF
    return c ^ 0xFF


def field(data, start, length, signed):
    v = (int.from_bytes(data, "little") >> start) & ((1 << length) - 1)
    if signed and v & (1 << (length - 1)):
        v -= 1 << length
    return v


def quantise(x, scale, lo, hi):
    q = x * scale
    q = math.floor(abs(q) + 0.5) * (1 if q >= 0 else -1)
    return lo if q <= lo else (hi if q >= hi else int(q))


# The documented layout (docs/navigation-frames.md), written out without the DBC.
COMMON = {"NavMux": (0, 2, False, 1), "NavCounter": (2, 6, False, 1), "Crc": (56, 8, False, 1)}
NAV = {
    0: {"Velocity": (8, 24, True, 1e-4), "VelocitySigma": (32, 16, False, 1e-4),
        "NavFlagVelocitySaturated": (48, 1, False, 1), "NavFlagPositionSaturated": (49, 1, False, 1),
        "NavFlagVelocitySigmaSaturated": (50, 1, False, 1), "NavFlagPositionSigmaSaturated": (51, 1, False, 1)},
    1: {"Position": (8, 32, True, 1e-4), "PositionSigma": (40, 16, False, 1e-2)},
    2: {"SampleCounter": (8, 16, False, 1), "NavResets": (24, 8, False, 1)},
}
RESET = {"Command": (0, 8, False, 1), "ResetCounter": (8, 8, False, 1), "Crc": (56, 8, False, 1)}

problems = 0


def fail(msg):
    global problems
    problems += 1
    if problems <= 40:
        print(msg)


def decode(db, ident, data, want):
    frame = db.frame_by_id(canmatrix.ArbitrationId(ident))
    tag = "%03X#%s" % (ident, data.hex().upper())
    if frame is None or frame.is_fd or frame.size != 8:
        fail("%s: not a classic 8-byte message in the DBC" % tag)
        return {}
    dec = {k: (int(v.raw_value), float(v.phys_value)) for k, v in frame.decode(bytearray(data)).items()}
    crc = crc8(ident.to_bytes(4, "little") + data[:7])
    if crc != data[7] or dec.get("Crc", (None,))[0] != crc:
        fail("%s: CRC 0x%02X, canmatrix Crc %r" % (tag, crc, dec.get("Crc")))
    if set(dec) != set(want):
        fail("%s: canmatrix decodes %s, the layout has %s" % (tag, sorted(dec), sorted(want)))
    for name, (start, length, signed, factor) in want.items():
        raw = field(data, start, length, signed)
        if name in dec and (dec[name][0] != raw or not math.isclose(dec[name][1], raw * factor, rel_tol=1e-12,
                                                                     abs_tol=1e-15)):
            fail("%s %s: canmatrix %r, layout raw %d" % (tag, name, dec[name], raw))
    return dec


def read_candump(path):
    out = []
    with open(path) as f:
        for line in f:
            p = line.split()
            if len(p) == 3 and "#" in p[2] and not line.startswith("#"):
                ident, data = p[2].split("#", 1)
                out.append((int(ident, 16), bytes.fromhex(data)))
    return out


def run(cmd):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        sys.exit("%s failed (exit %d):\n%s" % (" ".join(cmd), r.returncode, r.stdout))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dbc", required=True)
    ap.add_argument("--sim-record", required=True)
    ap.add_argument("--replay", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--emulator", default="")
    a = ap.parse_args()
    runner = [x for x in a.emulator.split("|") if x]
    db = canmatrix.formats.loadp_flat(a.dbc)
    with open(a.config) as f:
        text = f.read()
    cfg_text, n1 = re.subn(r"(?m)^\[output\]\n", "[output]\nnavigation_rate_hz = 10.0\n", text)
    cfg_text, n2 = re.subn(r"(?m)^\[can\]\n", "[can]\nnav_reset_enabled = true\n", cfg_text)
    if n1 != 1 or n2 != 1:
        sys.exit("%s: no [output] / [can] table to extend" % a.config)
    with tempfile.TemporaryDirectory() as work:
        cfg = os.path.join(work, "nav.toml")
        with open(cfg, "w") as f:
            f.write(cfg_text)
        d = os.path.join(work, "rec")
        run(runner + [a.sim_record, "--config", cfg, "--out", d, "--duration", "10"])
        # One reset command, stamped as the frame at 40 % of the log.
        can_log = os.path.join(d, "can.log")
        with open(can_log) as f:
            lines = f.readlines()
        body = [i for i, l in enumerate(lines) if l.startswith("(")]
        at = body[int(0.4 * len(body))]
        stamp, iface, _ = lines[at].split()
        cmd = bytes([1, 42, 0, 0, 0, 0, 0])
        cmd += bytes([crc8((0x120).to_bytes(4, "little") + cmd)])
        lines.insert(at + 1, "%s %s 120#%s\n" % (stamp, iface, cmd.hex().upper()))
        with open(can_log, "w") as f:
            f.writelines(lines)
        out = os.path.join(work, "out.log")
        csv_path = os.path.join(work, "fused.csv")
        run(runner + [a.replay, "--config", cfg, "--candump", can_log, "--gpio", os.path.join(d, "gpio.log"),
                      "--out-candump", out, "--csv", csv_path, "-q"])
        with open(csv_path) as f:
            fused = {int(r["seq"]) & 0xFFFF: r for r in csv.DictReader(f)}
        with open(csv_path + ".nav.csv") as f:
            codec_sets = list(csv.DictReader(f))
        frames = [(i, x) for i, x in read_candump(out) if i == 0x220]
        dec_cmd = decode(db, 0x120, cmd, RESET)
        if dec_cmd.get("Command", (0,))[0] != 1 or dec_cmd.get("ResetCounter", (0,))[0] != 42:
            fail("command frame: canmatrix %r" % dec_cmd)
    if len(frames) != 3 * len(codec_sets) or not codec_sets:
        fail("%d navigation frames for %d sets" % (len(frames), len(codec_sets)))
    resets_seen = []
    for k, row in enumerate(codec_sets):
        m = [decode(db, i, x, dict(COMMON, **NAV[x[0] & 3])) for i, x in frames[3 * k:3 * k + 3]]
        if len(m) != 3 or [x.get("NavMux", (9,))[0] for x in m] != [0, 1, 2]:
            fail("set %d: not m0..m2" % k)
            continue
        w = "set %d (SampleCounter %s)" % (k, row["sample_counter"])
        for name, i, col in (("Velocity", 0, "velocity"), ("VelocitySigma", 0, "velocity_sigma"),
                             ("Position", 1, "position"), ("PositionSigma", 1, "position_sigma"),
                             ("SampleCounter", 2, "sample_counter"), ("NavResets", 2, "resets")):
            if not math.isclose(m[i][name][1], float(row[col]), rel_tol=1e-12, abs_tol=1e-12):
                fail("%s %s: canmatrix %r, codec %s" % (w, name, m[i][name][1], row[col]))
        if len({x["NavCounter"][0] for x in m}) != 1 or m[0]["NavCounter"][0] != k % 64:
            fail("%s: NavCounter %r" % (w, [x["NavCounter"][0] for x in m]))
        r = fused.get(m[2]["SampleCounter"][0])
        if r is None:
            fail("%s: no engine output with that SampleCounter" % w)
        else:
            if m[0]["Velocity"][0] != quantise(float(r["velocity"]), 1e4, -(2 ** 23 - 1), 2 ** 23 - 1):
                fail("%s Velocity raw %d, engine %s" % (w, m[0]["Velocity"][0], r["velocity"]))
            if m[1]["Position"][0] != quantise(float(r["position"]), 1e4, -(2 ** 31 - 1), 2 ** 31 - 1):
                fail("%s Position raw %d, engine %s" % (w, m[1]["Position"][0], r["position"]))
        if not resets_seen or resets_seen[-1][0] != m[2]["NavResets"][0]:
            resets_seen.append((m[2]["NavResets"][0], m[1]["Position"][1], m[0]["Velocity"][1]))
    if [x[0] for x in resets_seen] != [0, 1]:
        fail("NavResets over the session: %r (want 0 then 1)" % [x[0] for x in resets_seen])
    elif abs(resets_seen[1][1]) > (abs(resets_seen[1][2]) + 1.0) * 0.1:
        fail("first set after the reset: position %r, not within one period of the origin" % resets_seen[1][1])
    print("%d navigation sets (%d frames) decoded with canmatrix, resets %r, %d problems"
          % (len(codec_sets), len(frames), [x[0] for x in resets_seen], problems))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
