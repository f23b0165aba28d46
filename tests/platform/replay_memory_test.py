#!/usr/bin/env python3
"""qfusion-replay in bounded memory (docs/replay.md, "Memory").

1. Byte-identical: the streamed replay writes what the loaded path
   (the hidden --in-memory, the replay before streaming) writes -- out.log,
   --csv, --smooth, the summary -- for a recording in recorded order, for the
   same logs merged by time (no frames_before) with bad lines, and for a log
   merged by time that is out of time order (streamed replay falls back to
   loading, with a warning).
2. Bounded: a 10 min and a 2 h recording replayed with --expect,
   --out-candump and --smooth under a 32 MiB address-space limit
   (RLIMIT_AS): both pass --expect, and the peak RSS of the 2 h one is within
   1 MiB of the 10 min one. The margin: the loaded path holds ~80 bytes per
   input frame and ~80 per expected frame, ~190 MiB more for the 1 h 50 min
   difference; a leak of a byte per frame (1.3 MB) already exceeds 1 MiB.
   The loaded path under the same limit must fail (the limit bites).

Under ASan (--sanitized 1) the shadow memory needs terabytes of address
space and inflates the RSS: part 2 is skipped and counted on stdout.

usage: replay_memory_test.py --replay BIN --record BIN --config TOML --work DIR --sanitized 0|1
"""
import argparse
import os
import shutil
import subprocess
import sys

TIME = "/usr/bin/time"  # GNU time (package time, scripts/bootstrap.sh)
LIMIT_BYTES = 32 << 20
RSS_MARGIN_KB = 1024


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def run(cmd, cwd, limit=None):
    """Runs cmd (under RLIMIT_AS = limit bytes when set); returns (rc, stdout,
    stderr, peak RSS of cmd in KiB). GNU time reports it: a child's peak RSS
    includes what it had before exec, so the launcher must be small (time,
    then prlimit, ~2 MiB) -- a fork of this python would count ~10 MiB."""
    rss_file = os.path.join(cwd, ".maxrss")
    wrap = [TIME, "-f", "%M", "-o", rss_file]
    if limit is not None:
        wrap += ["prlimit", "--as=%d" % limit, "--"]
    p = subprocess.run(wrap + cmd, cwd=cwd, capture_output=True, text=True)
    with open(rss_file) as f:
        last = f.read().split()
    if not last or not last[-1].isdigit():
        fail("no peak RSS reported for %s: %r" % (" ".join(cmd), last))
    # time exits with cmd's status (128 + N after signal N) and writes a
    # "Command exited ..." line before %M when it is not 0.
    return p.returncode, p.stdout, p.stderr, int(last[-1])


def record(args, out, duration):
    cmd = [args.record, "--config", args.config, "--out", out, "--duration", str(duration), "--seed", "5", "--expect"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        fail("qfusion-sim-record failed (%d): %s" % (p.returncode, p.stderr))


def same_files(a, b, names):
    for n in names:
        with open(os.path.join(a, n), "rb") as fa, open(os.path.join(b, n), "rb") as fb:
            da, db = fa.read(), fb.read()
        if len(da) == 0:
            fail("%s is empty: nothing compared" % n)
        if da != db:
            fail("%s differs between the streamed and the loaded replay (%d / %d bytes)" % (n, len(db), len(da)))


def identical(args, name, can, gpio, extra, files, expect_warning=False):
    """Streamed and --in-memory replays of the same logs, in two directories."""
    base = os.path.join(args.work, name)
    outs = {}
    for mode in ("streamed", "loaded"):
        d = os.path.join(base, mode)
        os.makedirs(d)
        cmd = [args.replay, "--config", args.config, "--candump", can, "--gpio", gpio] + extra
        if mode == "loaded":
            cmd.append("--in-memory")
        rc, out, err, _ = run(cmd, d)
        if rc != 0:
            fail("%s %s replay exited %d:\n%s" % (name, mode, rc, err))
        outs[mode] = (out, err)
    same_files(os.path.join(base, "streamed"), os.path.join(base, "loaded"), files)
    (s_out, s_err), (l_out, l_err) = outs["streamed"], outs["loaded"]
    if s_out != l_out:
        fail("%s: the summaries differ:\n--- streamed\n%s--- loaded\n%s" % (name, s_out, l_out))
    warned = "not in time order" in s_err
    if warned != expect_warning:
        fail("%s: the out-of-order warning was %s:\n%s" % (name, "given" if warned else "missing", s_err))
    # Bad lines are reported as they are read: the same lines, another order.
    s_lines = sorted(l for l in s_err.splitlines() if "skipped:" in l)
    l_lines = sorted(l for l in l_err.splitlines() if "skipped:" in l)
    if s_lines != l_lines:
        fail("%s: the bad-line reports differ:\n%s\n---\n%s" % (name, s_lines, l_lines))
    print("identical: %s (%s; %d bad lines reported)" % (name, ", ".join(files), len(s_lines)))
    return s_out


def main():
    ap = argparse.ArgumentParser()
    for a in ("--replay", "--record", "--config", "--work"):
        ap.add_argument(a, required=True)
    ap.add_argument("--sanitized", type=int, choices=(0, 1), required=True)
    args = ap.parse_args()
    args.work = os.path.abspath(args.work)
    if not os.access(TIME, os.X_OK) or shutil.which("prlimit") is None:
        fail("needs %s (package time) and prlimit (util-linux): run scripts/bootstrap.sh" % TIME)
    shutil.rmtree(args.work, ignore_errors=True)
    os.makedirs(args.work)

    short = os.path.join(args.work, "rec10min")
    record(args, short, 600)
    can, gpio, expect = (os.path.join(short, f) for f in ("can.log", "gpio.log", "out.log"))

    # 1. Byte-identical to the loaded path.
    out = identical(args, "recorded", can, gpio,
                    ["--expect", expect, "--out-candump", "out.log", "--csv", "fused.csv", "--smooth", "smooth.csv"],
                    ["out.log", "fused.csv", "fused.csv.shots.csv", "smooth.csv"])
    if "order recorded" not in out or "frames identical" not in out:
        fail("the recorded replay did not replay in recorded order or pass --expect:\n" + out)

    # The same logs without frames_before, with bad lines in both.
    by_time = os.path.join(args.work, "by_time")
    os.makedirs(by_time)
    with open(can) as f:
        can_lines = f.readlines()
    b_can = os.path.join(by_time, "can.log")
    with open(b_can, "w") as f:
        f.write("garbage line\n")
        f.writelines(can_lines[:1000] + ["(12.5) vcan0 100#XYZ\n"] + can_lines[1000:])
    b_gpio = os.path.join(by_time, "gpio.log")
    with open(gpio) as fi, open(b_gpio, "w") as fo:
        for i, line in enumerate(fi):
            fo.write(line if line.startswith("#") else " ".join(line.split()[:5]) + "\n")
            if i == 20:
                fo.write("not an edge\n")
    out = identical(args, "by_time", b_can, b_gpio,
                    ["--expect", expect, "--out-candump", "out.log", "--csv", "fused.csv"],
                    ["out.log", "fused.csv", "fused.csv.shots.csv"])
    if "order by time" not in out or "3 bad lines" not in out:
        fail("the by-time logs were not merged by time with their 3 bad lines:\n" + out)

    # Out of time order: a readout moved 2000 lines back; streaming must load.
    u_can = os.path.join(by_time, "can_unsorted.log")
    moved = can_lines[:]
    j = next(i for i in range(5000, len(moved)) if " 110#" in moved[i])
    moved.insert(j - 2000, moved.pop(j))
    with open(u_can, "w") as f:
        f.writelines(moved)
    identical(args, "unsorted", u_can, b_gpio, ["--out-candump", "out.log", "--csv", "fused.csv"],
              ["out.log", "fused.csv", "fused.csv.shots.csv"], expect_warning=True)

    # 2. Bounded memory.
    skipped = 0
    if args.sanitized:
        skipped = 3
        print("SKIPPED under ASan (%d assertions): the RSS growth with the recording's length, the replay under a "
              "32 MiB address-space limit and the loaded path failing under it -- ASan reserves terabytes of "
              "address space and inflates the RSS; the host build runs them" % skipped)
    else:
        long_ = os.path.join(args.work, "rec2h")
        record(args, long_, 7200)
        rss = {}
        for name, d in (("10 min", short), ("2 h", long_)):
            cmd = [args.replay, "--config", args.config, "--candump", os.path.join(d, "can.log"),
                   "--gpio", os.path.join(d, "gpio.log"), "--expect", os.path.join(d, "out.log"),
                   "--out-candump", os.path.join(d, "replay.log"), "--smooth", os.path.join(d, "smooth.csv")]
            rc, out, err, kb = run(cmd, d, limit=LIMIT_BYTES)
            if rc != 0 or "frames identical" not in out:
                fail("%s replay under the %d MiB limit: exit %d\n%s%s" % (name, LIMIT_BYTES >> 20, rc, out, err))
            rss[name] = kb
            print("streamed %s recording under RLIMIT_AS %d MiB: peak RSS %d KiB (%s)"
                  % (name, LIMIT_BYTES >> 20, kb, out.splitlines()[1]))
        growth = rss["2 h"] - rss["10 min"]
        print("peak RSS growth 10 min -> 2 h: %d KiB (allowed %d)" % (growth, RSS_MARGIN_KB))
        if growth > RSS_MARGIN_KB:
            fail("the peak RSS grows with the recording's length: %d KiB more for 2 h than for 10 min" % growth)
        if rss["2 h"] > LIMIT_BYTES >> 10:
            fail("peak RSS %d KiB above 32 MiB" % rss["2 h"])
        cmd = [args.replay, "--config", args.config, "--candump", os.path.join(long_, "can.log"),
               "--gpio", os.path.join(long_, "gpio.log"), "--expect", os.path.join(long_, "out.log"),
               "--in-memory", "--quiet"]
        rc, _, err, kb = run(cmd, long_, limit=LIMIT_BYTES)
        if rc == 0:
            fail("the loaded path replayed the 2 h recording under the %d MiB limit: the limit does not bite"
                 % (LIMIT_BYTES >> 20))
        print("loaded path under the same limit: exit %d (as it must: it holds the recording)" % rc)
    print("replay_memory_test: ok (%d assertions skipped)" % skipped)
    shutil.rmtree(args.work, ignore_errors=True)  # ~0.4 GB; kept when a check fails


if __name__ == "__main__":
    main()
