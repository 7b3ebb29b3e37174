#!/usr/bin/env python3
"""pyxcp (PyPI, an independent XCP master) against `host-sim serve`, the MIL loop as a virtual
ECU over XCP on Ethernet (UDP): connect, GET_ID, upload the whole calibration region and
compare it with the Intel HEX `cargo xtask calib hex` writes, download a new FP for D2D3 and
read it back, and a download out of range refused with ERR_OUT_OF_RANGE and nothing changed.
Round-trip latency of SHORT_UPLOAD on loopback is printed.
"""
import logging
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from intelhex import IntelHex
import pyxcp
from pyxcp.config import create_application_from_config
from pyxcp.master import Master
import pya2l
import pya2l.model as model

ROOT = Path(__file__).resolve().parent.parent
BASE, SIZE = 0x3F000, 0x1000
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def main():
    with tempfile.TemporaryDirectory() as t:
        t = Path(t)
        (t / "empty.toml").write_text("")
        subprocess.run(["cargo", "xtask", "calib", "hex", "--values", str(t / "empty.toml"), "--out", str(t / "cal.hex")],
                       cwd=ROOT, check=True, capture_output=True)
        subprocess.run(["cargo", "xtask", "calib", "a2l", "--out", str(t / "cal.a2l")], cwd=ROOT, check=True, capture_output=True)
        db = pya2l.import_a2l(str(t / "cal.a2l"), in_memory=True, progress_bar=False, loglevel="ERROR")
        fp = db.query(model.Characteristic).filter(model.Characteristic.name == "scmwf_bar_D2D3FillOC1FP").one()
        hexbytes = bytes(IntelHex(str(t / "cal.hex")).tobinarray(start=BASE, size=SIZE))
        server = subprocess.Popen(
            ["cargo", "run", "--release", "-q", "-p", "host-sim", "--", "serve", "--xcp", "127.0.0.1:0",
             "--speed", "0.2", "--linger", "30"],
            cwd=ROOT, stdout=subprocess.PIPE, text=True)
        try:
            line = server.stdout.readline()
            check(line.startswith("serving XCP on UDP"), f"host-sim serve: {line.strip()}")
            port = int(line.split("UDP ")[1].split(":")[1].split()[0])
            app = create_application_from_config({"Transport": {"Eth": {"host": "127.0.0.1", "port": port, "protocol": "UDP"}}},
                                                log_level=logging.WARNING)
            app.transport.layer = "ETH"
            with Master("eth", config=app) as x:
                r = x.connect()
                check(r.maxCto == 255, f"pyxcp {pyxcp.__version__} connects: MAX_CTO {r.maxCto}, MAX_DTO {r.maxDto}")
                ident = x.identifier(1)
                check(ident == "TcuShiftCalibration", f"GET_ID (ASAM-MC2 file name): {ident!r}")
                x.setMta(BASE)
                region = x.fetch(SIZE)
                check(region == hexbytes, f"the uploaded region ({len(region)} bytes) equals the .hex `calib hex` writes")
                x.setMta(fp.address)
                x.download(struct.pack("<f", 2.2))
                back = struct.unpack("<f", x.shortUpload(4, fp.address))[0]
                check(abs(back - 2.2) < 1e-6, f"FP for D2D3 downloaded at 0x{fp.address:X} and read back: {back:.6f}")
                refused = None
                try:
                    x.setMta(fp.address)
                    x.download(struct.pack("<f", 9.0))
                except Exception as e:  # pyxcp raises XcpResponseError with the slave's code
                    refused = e
                check(refused is not None and "OUT_OF_RANGE" in repr(refused).upper(),
                      f"FP = 9 bar (range 1..5) refused: {refused!r}")
                after = struct.unpack("<f", x.shortUpload(4, fp.address))[0]
                check(abs(after - 2.2) < 1e-6, f"... and nothing changed: {after:.6f}")
                n = 200
                t0 = time.perf_counter()
                for _ in range(n):
                    x.shortUpload(4, fp.address)
                rtt = (time.perf_counter() - t0) / n * 1e6
                print(f"round trip (SHORT_UPLOAD of 4 bytes, loopback): {rtt:.0f} µs mean over {n}")
                x.disconnect()
        finally:
            server.terminate()
            server.wait(timeout=10)
    if failures:
        print(f"{len(failures)} check(s) failed")
        sys.exit(1)
    print("all XCP checks passed")


if __name__ == "__main__":
    main()
