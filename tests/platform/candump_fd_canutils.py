#!/usr/bin/env python3
"""qfusion's CAN FD candump lines against can-utils itself: a qfusion-sim-record
--fd session's can.log goes through can-utils' log2asc (its lib.c parser) to
Vector ASC and back through asc2log; every frame must come back with the same
id, FD flags (BRS, ESI), length and data, and the same time differences (us).
asc2log drops what it cannot read, so the frame count is checked too.

Exit 77 (ctest: skipped) when log2asc / asc2log are not installed (can-utils);
under CI=true that is a failure.
"""
import argparse
import os
import shutil
import subprocess
import sys
import tempfile


def frames(path):
    out = []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if len(parts) < 3 or not parts[0].startswith("("):
                continue
            sec, frac = parts[0].strip("()").split(".")
            t_us = int(sec) * 1_000_000 + int(frac.ljust(6, "0")[:6])
            ident, data = parts[2].split("#", 1)
            fd = data.startswith("#")
            flags = int(data[1], 16) & 0x3 if fd else None
            payload = bytes.fromhex(data[2:] if fd else data)
            out.append((t_us, int(ident, 16), fd, flags, payload))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sim-record", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--emulator", default="", help="'|'-separated runner for cross-built tools (qemu-user)")
    a = ap.parse_args()
    tools = [shutil.which(t) for t in ("log2asc", "asc2log")]
    if not all(tools):
        print("log2asc / asc2log not found (Debian package can-utils, scripts/bootstrap.sh)")
        sys.exit(1 if os.environ.get("CI") == "true" else 77)
    runner = [x for x in a.emulator.split("|") if x]
    with tempfile.TemporaryDirectory() as work:
        rec = os.path.join(work, "rec")
        subprocess.run(runner + [a.sim_record, "--config", a.config, "--out", rec, "--duration", "5", "--fd",
                                 "--batch", "8"], check=True, stdout=subprocess.DEVNULL)
        log = os.path.join(rec, "can.log")
        asc = os.path.join(work, "can.asc")
        back = os.path.join(work, "back.log")
        iface = open(log).readline().split()[1]
        subprocess.run([tools[0], "-I", log, "-O", asc, iface], check=True)
        subprocess.run([tools[1], "-I", asc, "-O", back], check=True, stderr=subprocess.DEVNULL)
        want, got = frames(log), frames(back)
    problems = 0
    nfd = sum(1 for f in want if f[2])
    if nfd == 0:
        print("the recording has no CAN FD frames")
        problems += 1
    if len(want) != len(got):
        print("%d frames written, %d came back through log2asc / asc2log" % (len(want), len(got)))
        problems += 1
    for k, (w, g) in enumerate(zip(want, got)):
        same_time = k == 0 or (w[0] - want[0][0]) == (g[0] - got[0][0])
        if w[1:] != g[1:] or not same_time:
            problems += 1
            if problems <= 20:
                print("frame %d: wrote %r, can-utils read %r" % (k, w, g))
    print("%d frames (%d CAN FD) through log2asc and asc2log, %d problems" % (len(want), nfd, problems))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
