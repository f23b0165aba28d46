#!/usr/bin/env python3
"""Reads platform/dbc/qfusion.dbc with canmatrix (Debian: python3-canmatrix), an
independent DBC reader, and decodes the frames qfusion's own codec produced in
qfusion-sim-record sessions (one with one interferometer, one with two, one
with the classical samples in CAN FD batch frames, --fd).

For every frame:
- the CRC is recomputed (CRC-8 SAE J1850 over the little-endian id and bytes
  0..6; batch frames: every byte before the last) and equals the last byte and
  canmatrix's Crc signal;
- the batch frame is an FD frame in the DBC (VFrameFormat StandardCAN_FD) of
  48 bytes, the 8-sample layout; batches of another count (the last of a
  session) are checked against the layout only;
- canmatrix decodes exactly the signals the documented layout
  (docs/can-protocol.md, written out below without the DBC) has for that frame
  and multiplexor value, each with the same raw value and physical value;
- the values are the codec's: the output frames against the engine outputs
  qfusion-replay writes as CSV (quantised as the encoder does: round half away,
  saturate), the classical frames against the fused output they produced.

Exit 77 (ctest: skipped) only when canmatrix cannot be imported; under CI=true
that is a failure.
"""
import argparse
import csv
import logging
import math
import os
import subprocess
import sys
import tempfile

logging.getLogger("canmatrix").setLevel(logging.ERROR)  # optional formats (ldf, xls) it cannot load
try:
    import canmatrix
    import canmatrix.formats
except ImportError as e:
    print("python3 %s: canmatrix not importable (%s); install python3-canmatrix (scripts/bootstrap.sh)"
          % (sys.executable, e))
    if os.environ.get("CI") == "true":
        sys.exit(1)
    print("SKIPPED: the DBC is still read by platform_dbc_tests (C++ reader).")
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
            ident, data = frame.split("#", 1)
            if data.startswith("#"):  # CAN FD: '##', the flags digit, the data
                data = data[2:]
            frames.append((int(ident, 16), bytes.fromhex(data)))
    return frames


# The documented layout: name -> (start bit, length, signed, factor), per frame
# id and (for 0x210) multiplexor value. Little-endian throughout.
BITS = lambda prefix, names, start: {prefix + n: (start + i, 1, False, 1) for i, n in enumerate(names)}
CRC = {"Crc": (56, 8, False, 1)}
CLASSICAL = dict({"Accel": (0, 32, True, 1e-6), "SampleCounter": (32, 16, False, 1)},
                 **BITS("Status", ["Saturated", "SelfTestFail", "OverTemp"], 48), **CRC)
READOUT = dict({"Signal": (0, 24, True, 2.0 ** -22), "Atoms": (24, 16, False, 1), "ShotCounter": (40, 8, False, 1),
                "Channel": (48, 2, False, 1)}, **CRC)
FUSED = dict({"FusedAccel": (0, 32, True, 1e-6), "FusedAccelSigma": (32, 12, False, 1e-6),
              "FusedCounter": (44, 4, False, 1)},
             **BITS("Flag", ["BiasConverged", "NoQuantumAiding", "ClassicalSaturated", "ClassicalGap", "Held",
                             "ScaleFactorEstimated", "Reacquiring", "ClassicalSuspect"], 48), **CRC)
BATCH_N = 8  # the DBC's QF_ClassicalBatch layout
BATCH = dict({"SampleCounter": (0, 16, False, 1), "Count": (16, 4, False, 1), "LastSampleAge": (32, 16, False, 1),
              "Crc": (8 * (48 - 1), 8, False, 1)},  # 6 + 5 * 8 = 46 bytes, 1 padding byte, the CRC
             **{"Accel%d" % i: (8 * (6 + 5 * i), 32, True, 1e-6) for i in range(BATCH_N)},
             **{k: v for i in range(BATCH_N)
                for k, v in BITS("Status%d" % i, ["Saturated", "SelfTestFail", "OverTemp"], 8 * (10 + 5 * i)).items()})
STATUS_COMMON = dict({"StatusMux": (0, 2, False, 1), "StatusCounter": (2, 6, False, 1)}, **CRC)
STATUS = {
    0: {"Fringe": (8, 24, True, 1), "Decision": (32, 4, False, 1), "Branch": (36, 2, True, 1),
        "ChannelMask": (38, 2, False, 1), "PWrongNegLog10": (40, 8, False, 0.25), "Margin": (48, 8, False, 0.5)},
    1: {"Bias": (8, 32, True, 1e-9), "ClassicalFaults": (40, 16, False, 1)},
    2: {"ScaleFactor": (8, 24, True, 1e-8), "BiasSigma": (32, 24, False, 1e-9)},
    3: dict(BITS("Health", ["CanErrorWarning", "CanErrorPassive", "CanBusOff", "CanRestarted", "CanRxOverflow",
                            "GpioOverflow", "DecodeRejects", "ClockDegraded", "RealtimeDegraded", "LogOverflow",
                            "Watchdog", "EngineUnconfigured"], 8),
            **{"ShotsRejected": (24, 16, False, 1), "TriggerFaults": (40, 8, False, 1),
               "ReadoutFaults": (48, 8, False, 1)}),
}
# The engine's decision names (core::to_string, in the shots CSV) -> the DBC's value names.
DECISIONS = {"accepted": "Accepted", "ambiguous": "RejectedAmbiguous", "residual": "RejectedResidual",
             "innovation-gate": "RejectedInnovation", "low-slope": "RejectedLowSlope",
             "prior-too-wide": "RejectedPriorTooWide", "bad-readout": "RejectedBadReadout",
             "no-classical": "RejectedNoClassical", "inconsistent": "RejectedInconsistent",
             "missing-readout": "MissingReadout"}
INT32_MAX, INT24_MAX = 2 ** 31 - 1, 2 ** 23 - 1


def layout(ident, data):
    if ident == 0x100:
        return CLASSICAL
    if ident == 0x101:
        return BATCH
    if ident in (0x110, 0x111):
        return READOUT
    if ident == 0x200:
        return FUSED
    if ident == 0x210:
        return dict(STATUS_COMMON, **STATUS[data[0] & 3])
    raise ValueError("unexpected id 0x%X" % ident)


def field(data, start, length, signed):
    v = (int.from_bytes(data, "little") >> start) & ((1 << length) - 1)
    if signed and v & (1 << (length - 1)):
        v -= 1 << length
    return v


def quantise(x, scale, lo, hi, na):
    """The encoder's rule: round x * scale half away from zero, saturate; NaN -> na."""
    if x != x:
        return na
    q = x * scale
    q = math.floor(abs(q) + 0.5) * (1 if q >= 0 else -1)
    return lo if q <= lo else (hi if q >= hi else int(q))


class Checker:
    def __init__(self, db):
        self.db = db
        self.problems = 0
        self.frames = 0
        self.seen = set()

    def fail(self, msg):
        self.problems += 1
        if self.problems <= 40:
            print(msg)

    def decode(self, ident, data):
        """canmatrix's decoding, checked against the layout and the CRC; returns {name: (raw, phys)}."""
        self.frames += 1
        tag = "%03X#%s" % (ident, data.hex().upper())
        frame = self.db.frame_by_id(canmatrix.ArbitrationId(ident))
        if frame is None:
            self.fail("%s: id not in the DBC" % tag)
            return {}
        if frame.is_fd != (ident == 0x101) or frame.size != len(data):
            self.fail("%s: the DBC has %s, %d bytes" % (tag, "CAN FD" if frame.is_fd else "classic CAN", frame.size))
            return {}
        dec = {k: (int(v.raw_value), float(v.phys_value)) for k, v in frame.decode(bytearray(data)).items()}
        crc = crc8(ident.to_bytes(4, "little") + data[:-1])
        if crc != data[-1] or dec.get("Crc", (None,))[0] != crc:
            self.fail("%s: CRC 0x%02X, last byte 0x%02X, canmatrix Crc %r" % (tag, crc, data[-1], dec.get("Crc")))
        want = layout(ident, data)
        if set(dec) != set(want):
            self.fail("%s: canmatrix decodes %s, the layout has %s" % (tag, sorted(dec), sorted(want)))
        for name, (start, length, signed, factor) in want.items():
            if name not in dec:
                continue
            raw = field(data, start, length, signed)
            got_raw, got_phys = dec[name]
            if got_raw != raw or not math.isclose(got_phys, raw * factor, rel_tol=1e-12, abs_tol=1e-15):
                self.fail("%s %s.%s: canmatrix raw %d phys %r, layout raw %d phys %r"
                          % (tag, frame.name, name, got_raw, got_phys, raw, raw * factor))
        self.seen.add(ident if ident != 0x210 else (ident, data[0] & 3))
        return dec

    def same(self, what, got_raw, want_raw, slack=0):
        if abs(got_raw - want_raw) > slack:
            self.fail("%s: DBC raw %d, codec value quantised %d" % (what, got_raw, want_raw))

    def value(self, what, dec, x, scale, lo, hi, na, slack=0):
        """dec = (raw, phys) from canmatrix for the codec's value x: the raw value is the
        encoder's quantisation, and unless saturated the DBC's physical value is within
        half an LSB of x (so a wrong DBC factor shows even where the raw bits agree)."""
        want = quantise(x, scale, lo, hi, na)
        self.same(what, dec[0], want, slack)
        if lo < want < hi and abs(dec[1] - x) > (0.5 + slack) / scale * (1 + 1e-9) + 1e-15:
            self.fail("%s: DBC value %r, codec value %r (LSB %g)" % (what, dec[1], x, 1 / scale))


def run(cmd):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        sys.exit("%s failed (exit %d):\n%s" % (" ".join(cmd), r.returncode, r.stdout))


def batch_samples(chk, name, ident, data):
    """A batch frame's samples as {"SampleCounter", "Accel"} dicts of (raw, phys): canmatrix for the
    DBC's 8-sample layout, the documented layout for other counts (not in the DBC)."""
    n = data[2] & 0x0F
    want_len = next(x for x in (12, 16, 20, 24, 32, 48, 64) if x >= 7 + 5 * n)
    if len(data) != want_len:
        chk.fail("%s batch %s: %d bytes for %d samples" % (name, data.hex(), len(data), n))
    if n == BATCH_N:
        dec = chk.decode(ident, data)
        if not dec:
            return []
        chk.same("%s batch Count" % name, dec["Count"][0], n)
        return [{"SampleCounter": ((dec["SampleCounter"][0] + i) & 0xFFFF,), "Accel": dec["Accel%d" % i]}
                for i in range(n)]
    if crc8(ident.to_bytes(4, "little") + data[:-1]) != data[-1]:
        chk.fail("%s batch %s: bad CRC" % (name, data.hex()))
    c0 = field(data, 0, 16, False)
    out = []
    for i in range(n):
        raw = field(data, 8 * (6 + 5 * i), 32, True)
        out.append({"SampleCounter": ((c0 + i) & 0xFFFF,), "Accel": (raw, raw * 1e-6)})
    return out


def session(chk, args, runner, work, name, config_text, duration, extra=()):
    d = os.path.join(work, name)
    cfg = os.path.join(work, name + ".toml")
    with open(cfg, "w") as f:
        f.write(config_text)
    run(runner + [args.sim_record, "--config", cfg, "--out", d, "--duration", str(duration), "--expect"] + list(extra))
    fused_csv = os.path.join(d, "fused.csv")
    run(runner + [args.replay, "--config", cfg, "--candump", os.path.join(d, "can.log"), "--gpio",
                  os.path.join(d, "gpio.log"), "--expect", os.path.join(d, "out.log"), "--csv", fused_csv, "-q"])
    with open(fused_csv) as f:
        fused_rows = list(csv.DictReader(f))
    with open(fused_csv + ".shots.csv") as f:
        shot_rows = list(csv.DictReader(f))
    inputs = read_candump(os.path.join(d, "can.log"))
    outputs = read_candump(os.path.join(d, "out.log"))

    decision_names = {}
    status_frame = chk.db.frame_by_id(canmatrix.ArbitrationId(0x210))
    for s in status_frame.signals:
        if s.name == "Decision":
            decision_names = {int(k): v for k, v in s.values.items()}

    # Classical inputs: one fused output each (clean sessions), whose accel is
    # (a_c - b) / (1 + s) of the value the codec decoded.
    classical = []
    for i, dat in inputs:
        if i == 0x100:
            classical.append(chk.decode(i, dat))
        elif i == 0x101:
            classical += batch_samples(chk, name, i, dat)
    shot_seqs = {int(r["seq"]) & 0xFF for r in shot_rows}
    for i, dat in inputs:
        if i in (0x110, 0x111):
            dec = chk.decode(i, dat)
            chk.same("%s readout %03X channel" % (name, i), dec["Channel"][0], i - 0x110)
            if dec["ShotCounter"][0] not in shot_seqs:
                chk.fail("%s readout %03X#%s: ShotCounter %d is no shot's" % (name, i, dat.hex(), dec["ShotCounter"][0]))
    if len(classical) != len(fused_rows):
        chk.fail("%s: %d classical frames, %d fused outputs" % (name, len(classical), len(fused_rows)))
    for dec, row in zip(classical, fused_rows):
        chk.same("%s classical SampleCounter" % name, dec["SampleCounter"][0], int(row["seq"]) & 0xFFFF)
        if int(row["flags"]) & (1 << 4):  # held: the output is not this reading
            continue
        a_c = dec["Accel"][1]
        want = (a_c - float(row["bias"])) / (1.0 + float(row["scale_factor"]))
        if not math.isclose(want, float(row["accel"]), rel_tol=1e-12, abs_tol=1e-12):
            chk.fail("%s classical Accel %r: the engine's output %r is not (a - b) / (1 + s) = %r"
                     % (name, a_c, float(row["accel"]), want))

    fused = [(i, d) for i, d in outputs if i == 0x200]
    status = [(i, d) for i, d in outputs if i == 0x210]
    if len(fused) != len(fused_rows) or len(status) != 4 * len(shot_rows):
        chk.fail("%s: %d fused / %d status frames for %d outputs / %d shots"
                 % (name, len(fused), len(status), len(fused_rows), len(shot_rows)))
    for (i, dat), row in zip(fused, fused_rows):
        dec = chk.decode(i, dat)
        w = "%s fused seq %s" % (name, row["seq"])
        chk.value(w + " FusedAccel", dec["FusedAccel"], float(row["accel"]), 1e6, -INT32_MAX, INT32_MAX, -2 ** 31)
        chk.value(w + " FusedAccelSigma", dec["FusedAccelSigma"], float(row["accel_sigma"]), 1e6, 0, 4095, 4095)
        flags = sum(dec[n][0] << (b - 48) for n, (b, _, _, _) in FUSED.items() if n.startswith("Flag"))
        chk.same(w + " flags", flags, int(row["flags"]) & 0xFF)
    rejected = 0
    for k, row in enumerate(shot_rows):
        m = [chk.decode(i, dat) for i, dat in status[4 * k:4 * k + 4]]
        if len(m) != 4 or [x["StatusMux"][0] for x in m] != [0, 1, 2, 3]:
            chk.fail("%s shot %s: status set not m0..m3" % (name, row["seq"]))
            continue
        w = "%s shot seq %s" % (name, row["seq"])
        name_of = decision_names.get(m[0]["Decision"][0])
        if name_of != DECISIONS.get(row["decision"]):
            chk.fail("%s Decision: DBC %r, engine %r" % (w, name_of, row["decision"]))
        chk.value(w + " Fringe", m[0]["Fringe"], float(row["fringe"]), 1, -INT24_MAX, INT24_MAX, 0)
        chk.same(w + " Branch", m[0]["Branch"][0], int(row["branch"]))
        chk.same(w + " ChannelMask", m[0]["ChannelMask"][0], int(row["channel_mask"]))
        p = float(row["p_wrong"])
        if p <= 0 or p >= 1:
            chk.same(w + " PWrongNegLog10", m[0]["PWrongNegLog10"][0], 255 if p <= 0 else 0)
        else:  # log() may differ from the engine's in the last ulp: one LSB of slack
            chk.value(w + " PWrongNegLog10", m[0]["PWrongNegLog10"], -math.log10(p), 4, 0, 255, 0, slack=1)
        chk.value(w + " Margin", m[0]["Margin"], float(row["margin"]), 2, 0, 255, 0)
        chk.value(w + " Bias", m[1]["Bias"], float(row["bias"]), 1e9, -INT32_MAX, INT32_MAX, -2 ** 31)
        chk.value(w + " ScaleFactor", m[2]["ScaleFactor"], float(row["scale_factor"]), 1e8, -INT24_MAX, INT24_MAX,
                  -2 ** 23)
        chk.value(w + " BiasSigma", m[2]["BiasSigma"], float(row["bias_sigma"]), 1e9, 0, 2 ** 24 - 1, 2 ** 24 - 1)
        rejected += row["decision"] != "accepted"
        chk.same(w + " ShotsRejected", m[3]["ShotsRejected"][0], rejected & 0xFFFF)
        if len({x["StatusCounter"][0] for x in m}) != 1:
            chk.fail("%s: StatusCounter differs within the set" % w)
    return len(shot_rows)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dbc", required=True)
    ap.add_argument("--sim-record", required=True)
    ap.add_argument("--replay", required=True)
    ap.add_argument("--config", required=True, help="qfusiond.toml of the sessions (one channel)")
    ap.add_argument("--emulator", default="", help="'|'-separated runner for cross-built tools (qemu-user)")
    a = ap.parse_args()
    runner = [x for x in a.emulator.split("|") if x]
    chk = Checker(canmatrix.formats.loadp_flat(a.dbc))
    with open(a.config) as f:
        one = f.read()
    # The same configuration with a quadrature pair (0x111 and ChannelMask 3 on the wire).
    two = one.replace("\nchannels = 1 ", "\nchannels = 2 ").replace("\nestimate_scale_factor = false",
                                                                      "\nestimate_scale_factor = true")
    if two == one:
        sys.exit("%s: cannot derive the two-channel configuration (no 'channels = 1' line)" % a.config)
    with tempfile.TemporaryDirectory() as work:
        shots = session(chk, a, runner, work, "one-channel", one, 10)
        shots += session(chk, a, runner, work, "two-channel", two, 10)
        shots += session(chk, a, runner, work, "fd-batch", one, 10, ["--fd", "--batch", str(BATCH_N)])
    need = {0x100, 0x101, 0x110, 0x111, 0x200, (0x210, 0), (0x210, 1), (0x210, 2), (0x210, 3)}
    if need - chk.seen:
        chk.fail("frames not seen: %s" % sorted(map(str, need - chk.seen)))
    print("%d frames (%d shots) decoded with canmatrix, %d problems" % (chk.frames, shots, chk.problems))
    return 1 if chk.problems else 0


if __name__ == "__main__":
    sys.exit(main())
