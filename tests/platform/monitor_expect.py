#!/usr/bin/env python3
"""What qfusion-monitor must show for a candump log of qfusiond's output,
computed apart from its C++ decoder: the frames of the log decoded here from
docs/can-protocol.md (fused id 0x200, status id 0x210, little-endian), the
decisions counted from qfusion-replay's shots CSV (the engine's own record).
Prints key=value lines for the shell test."""
import csv
import sys


def frames(path):
    for line in open(path):
        parts = line.split()
        if len(parts) < 3 or "#" not in parts[2]:
            continue
        ident, data = parts[2].split("#", 1)
        yield int(ident, 16), bytes.fromhex(data)


def main():
    log, shots_csv = sys.argv[1], sys.argv[2]
    n = fused = m3 = 0
    last = {}
    for ident, d in frames(log):
        n += 1
        if ident == 0x200:
            fused += 1
            last["fused_flags"] = d[6]
            last["accel"] = int.from_bytes(d[0:4], "little", signed=True) * 1e-6
        elif ident == 0x210:
            mux = d[0] & 3
            if mux == 1:
                last["bias"] = int.from_bytes(d[1:5], "little", signed=True) * 1e-9
            elif mux == 2:
                last["bias_sigma"] = int.from_bytes(d[4:7], "little") * 1e-9
            elif mux == 3:
                m3 += 1
                last["health"] = int.from_bytes(d[1:3], "little")
                last["shots_rejected"] = int.from_bytes(d[3:5], "little")
    decisions = {}
    with open(shots_csv) as f:
        for row in csv.DictReader(f):
            decisions[row["decision"]] = decisions.get(row["decision"], 0) + 1
    print(f"frames={n}")
    print(f"fused={fused}")
    print(f"sets={m3}")
    print(f"accel={last['accel']:+.6f}")
    print(f"fused_flags=0x{last['fused_flags']:02x}")
    print(f"bias={last['bias']:+.9f}")
    print(f"bias_sigma={last['bias_sigma']:.9f}")
    print(f"health=0x{last['health']:04x}")
    print(f"shots_rejected={last['shots_rejected']}")
    for k, v in sorted(decisions.items()):
        print(f"decision_{k.replace('-', '_')}={k}:{v}")


if __name__ == "__main__":
    main()
