#!/usr/bin/env python3
"""Bus load of the qfusion input and output frames (docs/can-protocol.md, "Bus load").

Bits per frame, 11-bit ids, from ISO 11898-1:2015 field lengths:
  classic, L data bytes: SOF..CRC 34 + 8L bits, + CRC delimiter, ACK, EOF
    (10) and the 3-bit intermission = 47 + 8L; dynamic stuff bits at most
    floor((34 + 8L - 1) / 4) (one per 4 bits after the first 5 equal ones).
  CAN FD: nominal-rate part SOF..BRS 17 bits + CRC delimiter, ACK, ACK
    delimiter, EOF, intermission 13 = 30; data-rate part ESI + DLC 5, data 8L,
    stuff count 4, CRC 17 (L <= 16) or 21, fixed stuff bits 6 or 7. Dynamic
    stuff bits (SOF..data): at most floor(17 / 4) = 4 at the nominal rate
    and floor((5 + 8L) / 4) + 1 at the data rate (a bound: the 17 + 5 + 8L
    bits together stuff at most floor((22 + 8L - 1) / 4)).
Each load is given as nominal (no stuff bits) .. worst case (every stuff bit).

    scripts/can_bus_load.py            # the tables in docs/can-protocol.md
"""

FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


def classic_bits(nbytes):
    base = 47 + 8 * nbytes
    return base, base + (34 + 8 * nbytes - 1) // 4


def fd_bits(nbytes):
    """(nominal-rate bits, data-rate bits), each (no stuffing, worst case)."""
    crc, fixed = (17, 6) if nbytes <= 16 else (21, 7)
    arb = 30
    data = 5 + 8 * nbytes + 4 + crc + fixed
    return (arb, arb + 4), (data, data + (5 + 8 * nbytes) // 4 + 1)


def batch_length(n):
    return next(x for x in FD_LENGTHS if x >= 7 + 5 * n)


def pct(frames_per_s, seconds_per_frame):
    return 100.0 * frames_per_s * seconds_per_frame


def main():
    lo, hi = classic_bits(8)
    print("classic 8-byte frame: %d .. %d bits" % (lo, hi))
    print()
    print("| input rate | classic 0x100 frames/s | load at 1 Mbit/s | load at 500 kbit/s |")
    print("|---|---:|---:|---:|")
    for rate in (200, 1000, 4000):
        print("| %d Hz | %d | %.1f .. %.1f %% | %.1f .. %.1f %% |"
              % (rate, rate, pct(rate, lo / 1e6), pct(rate, hi / 1e6), pct(rate, lo / 5e5), pct(rate, hi / 5e5)))
    print()
    print("| input rate | samples per batch | FD length | frames/s | bits nominal + data rate | "
          "1 Mbit/s + 2 Mbit/s | 1 Mbit/s + 5 Mbit/s | 500 kbit/s + 2 Mbit/s |")
    print("|---|---:|---:|---:|---|---:|---:|---:|")
    for rate, n in ((200, 1), (200, 8), (1000, 4), (1000, 8), (4000, 8), (4000, 11)):
        length = batch_length(n)
        (a0, a1), (d0, d1) = fd_bits(length)
        fps = rate / n
        cells = []
        for nom, dat in ((1e6, 2e6), (1e6, 5e6), (5e5, 2e6)):
            cells.append("%.1f .. %.1f %%" % (pct(fps, a0 / nom + d0 / dat), pct(fps, a1 / nom + d1 / dat)))
        print("| %d Hz | %d | %d | %g | %d..%d + %d..%d | %s |" % (rate, n, length, fps, a0, a1, d0, d1, " | ".join(cells)))


if __name__ == "__main__":
    main()
