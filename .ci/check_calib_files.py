#!/usr/bin/env python3
"""The calibration engineer's files, read back by independent tools.

DCM (`cargo xtask calib dcm`) read by dcmReader (PyPI): every parameter once, of the block kind
the A2L declares it as (FESTWERT for a VALUE, STUETZSTELLENVERTEILUNG for an AXIS_PTS,
GRUPPENKENNLINIE for a CURVE with its COM_AXIS), each value equal as f32 to what `calib read`
gives for the TOML → HEX image of the same values file, units and LANGNAME present, the curves'
axis named; DCM → HEX byte-identical to TOML → HEX. CDF-X (`cargo xtask calib cdfx`) parsed by
lxml (no DTD: ASAM's is not shipped): one SW-INSTANCE per parameter with its CATEGORY, unit and
physical values equal to the same.
"""
import struct
import subprocess
import tempfile
import tomllib
from pathlib import Path

from ci_common import ROOT, check, finish

from dcmReader.dcm_reader import DcmReader
from intelhex import IntelHex
from lxml import etree




def f32(x):
    return struct.unpack("<f", struct.pack("<f", float(x)))[0]


def xtask(*args, cwd=ROOT):
    r = subprocess.run(["cargo", "xtask", *args], cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"cargo xtask {' '.join(args)}: {r.stderr}")
    return r.stdout


def main():
    values = ROOT / "fuzz/seeds/values_file/optimised.toml"
    with tempfile.TemporaryDirectory() as t:
        t = Path(t)
        xtask("calib", "hex", "--values", str(values), "--out", str(t / "toml.hex"))
        xtask("calib", "dcm", "--values", str(values), "--out", str(t / "cal.dcm"))
        xtask("calib", "hex", "--values", str(t / "cal.dcm"), "--out", str(t / "dcm.hex"))
        xtask("calib", "cdfx", "--values", str(values), "--out", str(t / "cal.cdfx"))
        want = tomllib.loads(xtask("calib", "read", str(t / "toml.hex")))
        # What the A2L declares each parameter as: VALUE, CURVE (CHARACTERISTIC) or AXIS_PTS.
        xtask("calib", "a2l", "--out", str(t / "cal.a2l"))
        kinds, current = {}, None
        for line in (t / "cal.a2l").read_text().splitlines():
            w = line.split()
            if w[:2] == ["/begin", "CHARACTERISTIC"]:
                current = w[2]
            elif w[:2] == ["/begin", "AXIS_PTS"]:
                kinds[w[2]] = "AXIS_PTS"
            elif current and w and w[0] in ("VALUE", "CURVE"):
                kinds[current], current = w[0], None
        check(len(want) > 200, f"`calib read` of the TOML image gives {len(want)} parameters")

        a = IntelHex(str(t / "toml.hex")).tobinarray(start=0x3F000, size=0x1000)
        b = IntelHex(str(t / "dcm.hex")).tobinarray(start=0x3F000, size=0x1000)
        check(bytes(a) == bytes(b), "DCM -> HEX is byte for byte TOML -> HEX (intelhex)")

        d = DcmReader()
        d.read(str(t / "cal.dcm"))
        got = {}
        for p in d.get_parameters():
            got[p.name] = ("VALUE", [p.value], p.unit, p.description, None)
        for p in d.get_distributions():
            got[p.name] = ("AXIS_PTS", list(p.values), p.unit_x, p.description, None)
        for p in d.get_group_characteristic_lines():
            got[p.name] = ("CURVE", list(p.values.values()), p.unit_values, p.description, (p.x_mapping, list(p.values.keys())))
        n_blocks = len(d.get_parameters()) + len(d.get_distributions()) + len(d.get_group_characteristic_lines())
        check(n_blocks == len(want) == len(got), f"dcmReader reads {n_blocks} blocks, one per parameter ({len(want)})")
        wrong = []
        for name, v in want.items():
            vals = v if isinstance(v, list) else [v]
            g = got.get(name)
            if g is None:
                wrong.append((name, "missing"))
                continue
            kind, gv, unit, desc, axis = g
            if kinds.get(name) and kinds[name] != kind:
                wrong.append((name, f"{kind} where the A2L has {kinds[name]}"))
            if [f32(x) for x in gv] != [f32(x) for x in vals]:
                wrong.append((name, gv, vals))
            if not unit or not desc:
                wrong.append((name, "no unit or LANGNAME"))
            if axis is not None:
                ax_name, points = axis
                if ax_name not in want or [f32(x) for x in points] != [f32(x) for x in want[ax_name]]:
                    wrong.append((name, "axis", ax_name, points))
        check(len(kinds) >= len(want) and not wrong,
              f"every DCM value equals the image's (as f32), with unit, LANGNAME, the block kind the A2L declares "
              f"({len(kinds)} declared) and the curve's axis {wrong[:3]}")

        doc = etree.parse(str(t / "cal.cdfx"), etree.XMLParser(load_dtd=False, no_network=True, resolve_entities=False))
        check(doc.getroot().tag == "MSRSW" and doc.docinfo.doctype.startswith("<!DOCTYPE MSRSW"), "lxml parses the CDF-X: MSRSW with its DOCTYPE")
        inst = doc.findall(".//SW-INSTANCE")
        cat_of = {"VALUE": "VALUE", "AXIS_PTS": "COM_AXIS", "CURVE": "CURVE"}
        wrong = []
        for i in inst:
            name = i.findtext("SHORT-NAME")
            cat = i.findtext("CATEGORY")
            if cat == "COM_AXIS":
                cont = i.find("SW-AXIS-CONTS/SW-AXIS-CONT")
            else:
                cont = i.find("SW-VALUE-CONT")
            vals = [float(v.text) for v in cont.findall("SW-VALUES-PHYS/V")] if cont is not None else []
            unit = cont.findtext("UNIT-DISPLAY-NAME") if cont is not None else None
            w = want.get(name)
            w = w if isinstance(w, list) else [w]
            if name not in want or [f32(x) for x in vals] != [f32(x) for x in w] or not unit:
                wrong.append((name, vals, w, unit))
            if kinds.get(name) and cat != cat_of[kinds[name]]:
                wrong.append((name, cat))
            if cat == "CURVE":
                ref = i.findtext("SW-AXIS-CONTS/SW-AXIS-CONT/SW-INSTANCE-REF")
                if ref not in want:
                    wrong.append((name, "axis", ref))
        check(len(inst) == len(want) and not wrong,
              f"the CDF-X holds {len(inst)} SW-INSTANCEs, every value, unit and category right {wrong[:3]}")
    finish("calibration-file")


if __name__ == "__main__":
    main()
