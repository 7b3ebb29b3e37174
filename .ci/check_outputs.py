#!/usr/bin/env python3
"""Independent checks of the calibration pipeline's outputs (run by .ci/run).

Reads the images with two Intel HEX readers (intelhex, bincopy), checks the header with zlib's
CRC-32, decodes every parameter at the address the A2L gives (read by pya2ldb) and compares it
with `cargo xtask calib read`, compares every value the user wrote in the values file (read by
tomllib) with the float at its A2L address in the image intelhex read, so that no project reader
stands between what was asked and what was flashed, and runs `a2ltool --check --strict` on the A2L.
The adaptation image a MIL drive cycle writes is read the same way: its CRC by zlib, every
learned value at the address of its READ_ONLY A2L entry against `cargo xtask calib read`.
"""
import struct
import subprocess
import sys
import tempfile
import tomllib
import zlib
from pathlib import Path

from ci_common import ROOT, check, finish

import bincopy
from intelhex import IntelHex
import pya2l
import pya2l.model as model

BASE, SIZE, HEADER = 0x3F000, 0x1000, 16
ADAPT_BASE, ADAPT_SIZE, ADAPT_HEADER = 0x10000000, 0x800, 20



def xtask(*args, cwd):
    return subprocess.run(["cargo", "xtask", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout


def read_region(path):
    ih = IntelHex(str(path))
    a = bytes(ih.tobinarray(start=BASE, size=SIZE))
    check(ih.minaddr() == BASE and ih.maxaddr() == BASE + SIZE - 1, f"{path.name}: intelhex sees 0x{ih.minaddr():X}..0x{ih.maxaddr():X}")
    bf = bincopy.BinFile(str(path))
    b = bf.as_binary(minimum_address=BASE, maximum_address=BASE + SIZE)
    check(a == b, f"{path.name}: intelhex and bincopy read the same {len(a)} bytes")
    magic, layout, length, crc = struct.unpack_from("<4sIII", a, 0)
    check(magic == b"SCAL", f"{path.name}: magic {magic!r}")
    payload = a[HEADER:HEADER + length]
    check(zlib.crc32(payload) == crc, f"{path.name}: zlib CRC-32 0x{zlib.crc32(payload):08X} = header 0x{crc:08X}")
    check(all(x == 0xFF for x in a[HEADER + length:]), f"{path.name}: erased after the {HEADER + length}-byte image")
    return a


def f32(region, addr, n):
    off = addr - BASE
    return list(struct.unpack_from(f"<{n}f", region, off))


def same(a, b):
    return struct.pack("<f", a) == struct.pack("<f", b)


def main():
    with tempfile.TemporaryDirectory() as t:
        t = Path(t)
        (t / "empty.toml").write_text("")
        (t / "tuned.toml").write_text(
            "scmwf_bar_D2D3FillOC1FP = 2.3\nscmwf_ms_D2D3FillOC1FT = 200\nscmwf_bar_D2D3FillOC1KP = 1.3\n"
            "scmwf_ms_D2D3FillOC1KT = 300\nscmwf_bardt_D2D3TPOG1P1Ramp = 0.0075\n"
            "scmwf_bardt_D2D3SPOC1Ramp = -0.00125\nscmwf_ms_D2D3SPOC1HoldTm = 250\n"
            "scmwf_bar_D4D5FillOC1FP = 2.05\nscmwf_rpm_D2D3UpLine = [500, 533, 667, 933, 1333, 1933]\n")
        xtask("calib", "a2l", "--out", str(t / "cal.a2l"), cwd=ROOT)
        a2ltool = Path(sys.executable).parent / "a2ltool"
        r = subprocess.run([str(a2ltool), str(t / "cal.a2l"), "--check", "--strict"], capture_output=True, text=True)
        check(r.returncode == 0, f"a2ltool --check --strict: {(r.stdout + r.stderr).strip().splitlines()[-1:]}")
        db = pya2l.import_a2l(str(t / "cal.a2l"), in_memory=True, progress_bar=False, loglevel="ERROR")
        every = db.query(model.Characteristic).all()
        chars = [c for c in every if BASE <= c.address < BASE + SIZE]
        learned = [c for c in every if ADAPT_BASE <= c.address < ADAPT_BASE + ADAPT_SIZE]
        check(len(chars) + len(learned) == len(every), f"every characteristic lies in the calibration or the adaptation region")
        check(learned and all(c.read_only for c in learned) and not any(c.read_only for c in chars),
              f"the {len(learned)} learned values, and only they, are READ_ONLY")
        axes = db.query(model.AxisPts).all()
        check(len(chars) + len(axes) > 100, f"pya2ldb reads {len(chars)} characteristics and {len(axes)} axes")
        for name in ["empty", "tuned"]:
            xtask("calib", "hex", "--values", str(t / f"{name}.toml"), "--out", str(t / f"{name}.hex"), cwd=ROOT)
            region = read_region(t / f"{name}.hex")
            values = tomllib.loads(xtask("calib", "read", str(t / f"{name}.hex"), cwd=ROOT))
            mismatches = []
            for c in chars:
                n = 1 if c.type == "VALUE" else c.axis_descr[0].maxAxisPoints
                got = f32(region, c.address, n)
                want = values[c.name] if isinstance(values[c.name], list) else [values[c.name]]
                if len(got) != len(want) or not all(same(a, b) for a, b in zip(got, want)):
                    mismatches.append(c.name)
            for a in axes:
                got = f32(region, a.address, a.maxAxisPoints)
                if not all(same(x, y) for x, y in zip(got, values[a.name])):
                    mismatches.append(a.name)
            check(not mismatches, f"{name}.hex: every A2L address holds the value `calib read` prints {mismatches[:3]}")
            check(len(values) == len(chars) + len(axes), f"{name}.hex: {len(values)} values read back")
            # What the user wrote, against the image: the values file itself, the A2L's address,
            # the bytes intelhex read; each number rounded to f32 as the image stores it.
            wrote = tomllib.loads((t / f"{name}.toml").read_text())
            where = {c.name: (c.address, 1 if c.type == "VALUE" else c.axis_descr[0].maxAxisPoints) for c in chars}
            where.update({a.name: (a.address, a.maxAxisPoints) for a in axes})
            wrong = []
            for key, want in wrote.items():
                if key not in where:
                    wrong.append(f"{key}: not in the A2L")
                    continue
                addr, n = where[key]
                want = want if isinstance(want, list) else [want] * n
                got = f32(region, addr, n)
                if len(want) != n or not all(same(g, float(w)) for g, w in zip(got, want)):
                    wrong.append(f"{key}: wrote {want}, image holds {got}")
            check(not wrong, f"{name}.hex: each of the {len(wrote)} values written is the float at its A2L address {wrong[:3]}")
        # A drive cycle that learns: the adaptation image it leaves behind.
        subprocess.run(["cargo", "run", "--release", "-q", "-p", "host-sim", "--", "run", "scenarios/d2d3-30pct.toml",
                        "--adapt-out", str(t / "adapt.hex")], cwd=ROOT, check=True, capture_output=True)
        ih = IntelHex(str(t / "adapt.hex"))
        a = bytes(ih.tobinarray(start=ADAPT_BASE, size=ADAPT_SIZE))
        check(ih.minaddr() == ADAPT_BASE and ih.maxaddr() == ADAPT_BASE + ADAPT_SIZE - 1,
              f"adapt.hex: intelhex sees 0x{ih.minaddr():X}..0x{ih.maxaddr():X}")
        magic, layout, length, writes, crc = struct.unpack_from("<4sIIII", a, 0)
        check(magic == b"SADP" and writes == 1, f"adapt.hex: magic {magic!r}, written {writes} time(s)")
        computed = zlib.crc32(a[:16] + a[ADAPT_HEADER:ADAPT_HEADER + length])
        check(computed == crc, f"adapt.hex: zlib CRC-32 0x{computed:08X} = header 0x{crc:08X}")
        values = tomllib.loads(xtask("calib", "read", str(t / "adapt.hex"), cwd=ROOT))
        wrong = []
        for c in learned:
            fmt = "<f" if c.deposit == "RL_VALUE_F32" else "<I"
            got = struct.unpack_from(fmt, a, c.address - ADAPT_BASE)[0]
            want = values.get(c.name)
            if want is None or (fmt == "<f" and not same(got, float(want))) or (fmt == "<I" and got != want):
                wrong.append(f"{c.name}: image {got}, calib read {want}")
        check(not wrong, f"adapt.hex: every learned value at its A2L address is what `calib read` prints {wrong[:3]}")
        moved = [c.name for c in learned if values.get(c.name) not in (0, 0.0) and "Writes" not in c.name]
        check(moved, f"adapt.hex: the drive cycle learned {moved[:4]}")
    finish("independent")


if __name__ == "__main__":
    main()
