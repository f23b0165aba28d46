#!/usr/bin/python3
"""qfusion-replay --plot and scripts/plot_session.py.

A 30 s recording (qfusion-sim-record, the example configuration) replayed
with --plot and no --csv (temporary CSVs under TMPDIR, removed after) and
again with --csv:
  - exit 0, a PNG (signature, IHDR 1100 x 1000 pixels, > 30 kB: four
    panels drawn, not an empty canvas);
  - the script's summary line: samples = the CSV's rows, shots and the
    count of every decision = the shots CSV's (counted here);
  - nothing left in TMPDIR;
refusals: an unreadable script (QFUSION_PLOT_SESSION) exits 1 naming it;
the script on an empty or foreign CSV exits 2 with its message.

usage: replay_plot_test.py --replay BIN --record BIN --config TOML --script PY --work DIR
"""
import argparse
import collections
import csv
import os
import shutil
import struct
import subprocess
import sys

failures = []


def check(ok, msg):
    print(("ok   " if ok else "FAIL ") + msg)
    if not ok:
        failures.append(msg)


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def summary(stdout):
    for line in stdout.splitlines():
        if line.startswith("session: "):
            w = line.split()[1:]
            return dict(zip(w[0::2], w[1::2]))
    return None


def main():
    ap = argparse.ArgumentParser()
    for k in ("--replay", "--record", "--config", "--script", "--work"):
        ap.add_argument(k, required=True)
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    tmp = os.path.join(a.work, "tmp")
    os.makedirs(tmp)
    env = dict(os.environ, TMPDIR=tmp, QFUSION_PLOT_SESSION=a.script)
    rec = os.path.join(a.work, "rec")
    subprocess.run([a.record, "--config", a.config, "--out", rec, "--duration", "30", "--seed", "5"],
                   check=True, stdout=subprocess.DEVNULL)
    base = [a.replay, "--config", a.config, "--candump", os.path.join(rec, "can.log"),
            "--gpio", os.path.join(rec, "gpio.log")]

    # 1. --plot alone: temporary CSVs.
    png1 = os.path.join(a.work, "alone.png")
    r = subprocess.run(base + ["--plot", png1], env=env, capture_output=True, text=True)
    check(r.returncode == 0, "--plot alone exits 0 (%d: %s)" % (r.returncode, r.stderr.strip()[-300:]))
    check(os.listdir(tmp) == [], "temporary CSVs removed from TMPDIR (%s)" % os.listdir(tmp))
    check("plot: " + png1 in r.stdout, "reports the PNG")

    # 2. With --csv: the summary against the CSVs.
    png2 = os.path.join(a.work, "with_csv.png")
    fused = os.path.join(a.work, "session.csv")
    r = subprocess.run(base + ["--csv", fused, "--plot", png2], env=env, capture_output=True, text=True)
    check(r.returncode == 0, "--plot with --csv exits 0")
    for png in (png1, png2):
        size = png_size(png) if os.path.exists(png) else None
        check(size == (1100, 1000), "%s is a 1100 x 1000 PNG (%s)" % (os.path.basename(png), size))
        check(os.path.exists(png) and os.path.getsize(png) > 30000,
              "%s holds a drawing (%d bytes > 30000)" % (os.path.basename(png),
                                                         os.path.getsize(png) if os.path.exists(png) else 0))
    s = summary(r.stdout)
    check(s is not None, "summary line printed")
    if s:
        with open(fused) as f:
            rows = sum(1 for _ in f) - 1
        with open(fused + ".shots.csv") as f:
            decisions = collections.Counter(row["decision"] for row in csv.DictReader(f))
        check(int(s["samples"]) == rows, "samples %s == CSV rows %d" % (s["samples"], rows))
        check(int(s["shots"]) == sum(decisions.values()), "shots %s == %d" % (s["shots"], sum(decisions.values())))
        check(decisions["accepted"] > 10, "the session has accepted shots (%d)" % decisions["accepted"])
        for d, n in decisions.items():
            check(int(s.get(d, -1)) == n, "decision %s: %s == %d" % (d, s.get(d), n))

    # 3. Refusals.
    bad_env = dict(env, QFUSION_PLOT_SESSION=os.path.join(a.work, "no_such_script.py"))
    r = subprocess.run(base + ["--plot", os.path.join(a.work, "x.png")], env=bad_env, capture_output=True, text=True)
    check(r.returncode == 1 and "no_such_script.py" in r.stderr, "missing script: exit 1 naming it (%d: %s)"
          % (r.returncode, r.stderr.strip()))
    empty = os.path.join(a.work, "empty.csv")
    with open(empty, "w") as f:
        f.write("t_ns,seq,accel,accel_sigma,bias,scale_factor,velocity,position,fringe,flags\n")
    r = subprocess.run([sys.executable, a.script, empty, "-o", os.path.join(a.work, "e.png")],
                       capture_output=True, text=True)
    check(r.returncode == 2 and "no rows" in r.stderr, "empty CSV: exit 2, 'no rows' (%d)" % r.returncode)
    foreign = os.path.join(a.work, "foreign.csv")
    with open(foreign, "w") as f:
        f.write("a,b\n1,2\n")
    r = subprocess.run([sys.executable, a.script, foreign, "-o", os.path.join(a.work, "f.png")],
                       capture_output=True, text=True)
    check(r.returncode == 2 and "not a qfusion-replay CSV" in r.stderr, "foreign CSV: exit 2 (%d)" % r.returncode)
    print("%d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
