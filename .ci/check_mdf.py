#!/usr/bin/env python3
"""MDF4 traces read by asammdf (PyPI), an independent reader: every `--mdf` we write — a MIL
shift, a MIL scenario run with a changed calibration, a PIL shift — opens with no warning and
no error logged; version 4.10 or later; the time master channel equals the CSV's t_s; one
channel per CSV signal with its unit, named as the A2L names it (pya2ldb: every `msr_` channel
is a MEASUREMENT of the A2L) or by its CSV name; every sample equal to the CSV's within the
CSV's printed decimals; gear, target gear, phase, shift, timeout and fallback as value-to-text
conversions giving the CSV's texts; the header comment naming the layout id, the region's CRC-32 (zlib, from the HEX
`calib hex` writes) and every changed value.
"""
import csv
import logging
import subprocess
import tempfile
import warnings
import zlib
from pathlib import Path

from ci_common import ROOT, check, finish

import numpy as np
import pya2l
import pya2l.model as model
from asammdf import MDF
from intelhex import IntelHex



class Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.records = []

    def emit(self, r):
        self.records.append(r.getMessage())



def run(*args):
    r = subprocess.run(list(args), cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(args)}: {r.stderr}")
    return r.stdout


def compare(label, mf4, csv_path, values_file, measurements, t):
    log = Collect()
    logging.getLogger("asammdf").addHandler(log)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        m = MDF(str(mf4))
        sigs = {}
        for g, grp in enumerate(m.groups):
            for c, ch in enumerate(grp.channels):
                if ch.name != "time":
                    sigs[ch.name] = m.get(ch.name, group=g, index=c, raw=False)
        comment = m.header.comment
        version = m.version
        m.close()
    logging.getLogger("asammdf").removeHandler(log)
    check(not w and not log.records, f"{label}: asammdf {__import__('asammdf').__version__} opens it with no warning "
          f"({[str(x.message) for x in w][:2]} {log.records[:2]})")
    check(version >= "4.10", f"{label}: MDF version {version}")
    rows = list(csv.reader(csv_path.open()))
    head, body = rows[0], rows[1:]
    col = {n: [r[k] for r in body] for k, n in enumerate(head)}
    t_csv = np.array([float(x) for x in col["t_s"]])
    text_cols = {"gear": "msr_gear", "target_gear": "msr_target_gear", "phase": "msr_phase",
                 "shift": "shift", "timeout": "timeout", "fallback": "fallback"}
    wrong, units, names = [], [], []
    for name in head:
        if name == "t_s":
            continue
        mdf_name = text_cols.get(name)
        if mdf_name is None:
            a2l = None
            if "_" in name and name[:2] in ("C1", "C2", "C3", "B1", "B2"):
                e, rest = name.split("_", 1)
                what, unit = rest.split("_", 1)
                a2l = f"msr_{what}_{e.lower()}_{unit}"
            else:
                a2l = f"msr_{name}"
            mdf_name = a2l if a2l in sigs else name
        s = sigs.get(mdf_name)
        if s is None:
            wrong.append((name, "no channel"))
            continue
        names.append(mdf_name)
        if len(s.timestamps) != len(t_csv) or np.max(np.abs(s.timestamps - t_csv)) > 5e-4:
            wrong.append((name, "timestamps"))
        if name in text_cols:
            got = [x.decode() if isinstance(x, bytes) else str(x) for x in s.samples]
            if got != col[name]:
                wrong.append((name, got[:3], col[name][:3]))
            continue
        want = np.array([float(x) for x in col[name]])
        dec = max(len(x.split(".")[1]) if "." in x else 0 for x in col[name][:50])
        if np.max(np.abs(s.samples - want)) > 0.5 * 10 ** -dec + 1e-9:
            wrong.append((name, float(np.max(np.abs(s.samples - want)))))
        if not s.unit:
            units.append(name)
    check(not wrong, f"{label}: every CSV signal is a channel with the CSV's samples ({len(names)} channels) {wrong[:3]}")
    check(not units, f"{label}: every numeric channel has its unit {units[:3]}")
    msr = [n for n in names if n.startswith("msr_")]
    check(msr and all(n in measurements for n in msr), f"{label}: {len(msr)} channels carry the A2L's MEASUREMENT names")
    run("cargo", "xtask", "calib", "hex", "--values", str(values_file), "--out", str(t / "cal.hex"))
    region = bytes(IntelHex(str(t / "cal.hex")).tobinarray(start=0x3F000, size=0x1000))
    layout = int.from_bytes(region[4:8], "little")
    length = int.from_bytes(region[8:12], "little")
    crc = zlib.crc32(region[16:16 + length])  # zlib's own CRC-32 of the payload, as the header has it
    changed = [l.split(" = ")[0] for l in run("cargo", "xtask", "calib", "read", "--changed", str(t / "cal.hex")).splitlines()
               if l.startswith("scmwf_")]
    check(f"layout 0x{layout:08X}" in comment and f"CRC-32 0x{crc:08X}" in comment and all(c in comment for c in changed),
          f"{label}: the header comment names layout 0x{layout:08X}, CRC 0x{crc:08X} and the {len(changed)} changed values")


def main():
    with tempfile.TemporaryDirectory() as t:
        t = Path(t)
        run("cargo", "xtask", "calib", "a2l", "--out", str(t / "cal.a2l"))
        db = pya2l.import_a2l(str(t / "cal.a2l"), in_memory=True, progress_bar=False, loglevel="ERROR")
        measurements = {m.name for m in db.query(model.Measurement).all()}
        (t / "empty.toml").write_text("")
        hs = ["cargo", "run", "--release", "-q", "-p", "host-sim", "--"]
        run(*hs, "shift", "D2D3", "--throttle", "30", "--csv", str(t / "s.csv"), "--mdf", str(t / "s.mf4"))
        compare("MIL shift D2D3", t / "s.mf4", t / "s.csv", t / "empty.toml", measurements, t)
        tuned = ROOT / "fuzz/seeds/values_file/optimised.toml"
        run(*hs, "run", "scenarios/d2-d5-sequence.toml", "--values", str(tuned), "--csv", str(t / "r.csv"), "--mdf", str(t / "r.mf4"))
        compare("MIL run d2-d5-sequence (optimised values)", t / "r.mf4", t / "r.csv", tuned, measurements, t)
        run("cargo", "xtask", "pil", "--shift", "D2D3", "--throttle", "30", "--csv", str(t / "p.csv"), "--mdf", str(t / "p.mf4"))
        compare("PIL shift D2D3", t / "p.mf4", t / "p.csv", t / "empty.toml", measurements, t)
    finish("MDF4")


if __name__ == "__main__":
    main()
