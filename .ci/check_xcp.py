#!/usr/bin/env python3
"""pyxcp (PyPI, an independent XCP master) against `host-sim serve`, the MIL loop as a virtual
ECU over XCP on Ethernet (UDP): connect, GET_ID, upload the whole calibration region and
compare it with the Intel HEX `cargo xtask calib hex` writes, download a new FP for D2D3 and
read it back, and a download out of range refused with ERR_OUT_OF_RANGE and nothing changed;
then a DAQ list (pyxcp's own DAQ processor) of turbine speed, output speed and C3's commanded
pressure at the controller-task event over the D2D3 shift, compared with the CSV `host-sim
shift` writes for the same calibration and scenario. Round-trip latency and DAQ rate are
printed.

The A2L drives the session: it is written for a free port (`calib a2l --xcp`), the server is
started on that port, and pyxcp connects to the address and port pya2ldb's own IF_DATA parser
(from the A2ML in the file) reads out of XCP_ON_UDP_IP; what the IF_DATA declares (packet
sizes, DAQ processor, timestamps, the event, pages) is compared with what the slave answers.
The session ends with Ctrl-C (SIGINT): the master is told (EV_SESSION_TERMINATED, which pyxcp
logs) and the server exits 0 with its report.
"""
import logging
import signal
import socket
import struct
import subprocess
import tempfile
import time
from pathlib import Path

from ci_common import ROOT, check, finish

from intelhex import IntelHex
import pyxcp
from pyxcp.config import create_application_from_config
from pyxcp.master import Master
from pyxcp.daq_stim import DaqList, DaqOnlinePolicy


class Collect(DaqOnlinePolicy):
    """Keeps every sample of every DAQ list."""

    def initialize(self):
        self.rows = []

    def on_daq_list(self, daq_list, timestamp0, timestamp1, payload):
        self.rows.append((timestamp1, list(payload)))

    def finalize(self):
        pass
import pya2l
import pya2l.model as model

BASE, SIZE = 0x3F000, 0x1000



def main():
    with tempfile.TemporaryDirectory() as t:
        t = Path(t)
        (t / "empty.toml").write_text("")
        subprocess.run(["cargo", "xtask", "calib", "hex", "--values", str(t / "empty.toml"), "--out", str(t / "cal.hex")],
                       cwd=ROOT, check=True, capture_output=True)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.bind(("127.0.0.1", 0))
            free_port = probe.getsockname()[1]
        subprocess.run(["cargo", "xtask", "calib", "a2l", "--xcp", f"127.0.0.1:{free_port}", "--out", str(t / "cal.a2l")],
                       cwd=ROOT, check=True, capture_output=True)
        db = pya2l.import_a2l(str(t / "cal.a2l"), in_memory=True, progress_bar=False, loglevel="ERROR")
        module_ifd = db.parse_ifdata(db.query(model.Module).one().if_data)
        check(len(module_ifd) == 1 and "XCP" in module_ifd[0], "pya2ldb parses the module's IF_DATA XCP by the file's A2ML")
        xcp_ifd = module_ifd[0]["XCP"] if module_ifd else [{}]
        common = xcp_ifd[0]
        udp = next((d["XCP_ON_UDP_IP"][0] for d in xcp_ifd[1:] if "XCP_ON_UDP_IP" in d), None)
        check(udp is not None and udp[1] == free_port and udp[2] == {"ADDRESS": "127.0.0.1"},
              f"XCP_ON_UDP_IP names the ECU: {udp}")
        a2l_host, a2l_port = (udp[2]["ADDRESS"], udp[1]) if udp else ("127.0.0.1", free_port)
        seg = db.query(model.MemorySegment).filter(model.MemorySegment.name == "CalibrationRegion").one()
        seg_ifd = db.parse_ifdata(seg.if_data)
        segment = seg_ifd[0]["XCP"][0]["SEGMENT"] if seg_ifd else [None, 0, 0, 0, 0, {}]
        pages = {p[0]: p[1:] for p in segment[5].get("PAGE", [])}
        check(segment[0] == 0 and segment[1] == 2 and sorted(pages) == [0, 1],
              f"the calibration segment has a reference and a working page: {pages}")
        meas_ifd = [db.parse_ifdata(m.if_data) for m in db.query(model.Measurement).all() if m.name.startswith("msr_")]
        check(all(i and "FIXED_EVENT_LIST" in i[0]["XCP"][0]["DAQ_EVENT"] for i in meas_ifd),
              f"every msr_ MEASUREMENT names its event ({len(meas_ifd)})")
        fp = db.query(model.Characteristic).filter(model.Characteristic.name == "scmwf_bar_D2D3FillOC1FP").one()
        meas = {m.name: m.ecu_address.address for m in db.query(model.Measurement).all()}
        check(len(meas) >= 20, f"pya2ldb reads {len(meas)} MEASUREMENTs")
        subprocess.run(["cargo", "run", "--release", "-q", "-p", "host-sim", "--", "shift", "D2D3", "--throttle", "30",
                        "--csv", str(t / "mil.csv")], cwd=ROOT, check=True, capture_output=True)
        lines = (t / "mil.csv").read_text().splitlines()
        head = lines[0].split(",")
        col = {n: head.index(n) for n in ("t_s", "turbine_rpm", "output_rpm", "C3_cmd_bar")}
        mil = {}
        for l in lines[1:]:
            v = l.split(",")
            mil[round(float(v[col["t_s"]]) * 1000)] = [float(v[col[n]]) for n in ("turbine_rpm", "output_rpm", "C3_cmd_bar")]
        hexbytes = bytes(IntelHex(str(t / "cal.hex")).tobinarray(start=BASE, size=SIZE))
        server = subprocess.Popen(
            ["cargo", "run", "--release", "-q", "-p", "host-sim", "--", "serve", "--xcp", f"127.0.0.1:{free_port}",
             "--speed", "0.2", "--linger", "60"],
            cwd=ROOT, stdout=subprocess.PIPE, text=True)
        try:
            line = server.stdout.readline()
            check(line.startswith(f"serving XCP on UDP 127.0.0.1:{free_port}"), f"host-sim serve: {line.strip()}")
            app = create_application_from_config({"Transport": {"Eth": {"host": a2l_host, "port": a2l_port, "protocol": "UDP"}}},
                                                log_level=logging.WARNING)
            app.transport.layer = "ETH"
            daq = DaqList(name="shift", event_num=0, stim=False, enable_timestamps=True,
                          measurements=[("turbine", meas["msr_turbine_rpm"], 0, "F32"),
                                        ("output", meas["msr_output_rpm"], 0, "F32"),
                                        ("cmd_c3", meas["msr_cmd_c3_bar"], 0, "F32")],
                          priority=0, prescaler=1)
            policy = Collect([daq])
            with Master("eth", config=app, policy=policy) as x:
                r = x.connect()
                check(r.maxCto == 255, f"pyxcp {pyxcp.__version__} connects: MAX_CTO {r.maxCto}, MAX_DTO {r.maxDto}")
                proto = common["PROTOCOL_LAYER"]
                check((proto[8], proto[9]) == (r.maxCto, r.maxDto),
                      f"the A2L's MAX_CTO/MAX_DTO {proto[8]}/{proto[9]} are CONNECT's")
                a2l_daq = common["DAQ"]
                dpi = x.getDaqProcessorInfo()
                check((a2l_daq[0], a2l_daq[1], a2l_daq[2]) == (str(dpi.daqProperties.daqConfigType), dpi.maxDaq, dpi.maxEventChannel)
                      and a2l_daq[10].get("PRESCALER_SUPPORTED") == dpi.daqProperties.prescalerSupported,
                      f"the A2L's DAQ ({a2l_daq[0]}, MAX_DAQ {a2l_daq[1]}, {a2l_daq[2]} event(s)) is GET_DAQ_PROCESSOR_INFO's")
                dri = x.getDaqResolutionInfo()
                ts = a2l_daq[10]["TIMESTAMP_SUPPORTED"]
                check(a2l_daq[8] == dri.maxOdtEntrySizeDaq and ts[0] == dri.timestampTicks
                      and ts[1] == {"S1": "SIZE_BYTE", "S2": "SIZE_WORD", "S4": "SIZE_DWORD"}.get(str(dri.timestampMode.size))
                      and ts[2] == "UNIT_" + str(dri.timestampMode.unit).split("_")[-1],
                      f"the A2L's timestamp {ts} and entry size {a2l_daq[8]} are GET_DAQ_RESOLUTION_INFO's "
                      f"({dri.timestampMode.size}, {dri.timestampMode.unit})")
                for k, ev in enumerate(a2l_daq[10]["EVENT"]):
                    ei = x.getDaqEventInfo(k)
                    check((ev[2], ev[4], ev[5], ev[6]) == (k, ei.maxDaqList, ei.eventChannelTimeCycle, int(ei.eventChannelTimeUnit)),
                          f"event {k} {ev[0]!r} ({ev[5]} x unit {ev[6]}) is GET_DAQ_EVENT_INFO's")
                ppi = x.getPagProcessorInfo()
                check(common["PAG"][0] == ppi.maxSegments, f"the A2L's PAG ({common['PAG'][0]} segment) is GET_PAG_PROCESSOR_INFO's")
                for page, words in pages.items():
                    p = x.getPageInfo(0, page).properties
                    want = [("ECU_ACCESS", p.ecu_access_without_xcp, p.ecu_access_with_xcp),
                            ("XCP_READ_ACCESS", p.xcp_read_access_without_ecu, p.xcp_read_access_with_ecu),
                            ("XCP_WRITE_ACCESS", p.xcp_write_access_without_ecu, p.xcp_write_access_with_ecu)]
                    got = list(words)
                    exp = []
                    for what, without, with_ in want:
                        other = "XCP" if what == "ECU_ACCESS" else "ECU"
                        exp.append(f"{what}_DONT_CARE" if without and with_ else f"{what}_WITHOUT_{other}_ONLY" if without
                                   else f"{what}_WITH_{other}_ONLY" if with_ else f"{what}_NOT_ALLOWED")
                    check(got == exp, f"page {page}'s access in the A2L {got} is GET_PAGE_INFO's")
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
                # Back to the flashed FP, so that the shift is the MIL run's.
                x.setMta(fp.address)
                x.download(struct.pack("<f", 2.4))
                policy.setup(write_multiple=False)
                policy.start()
                t0 = time.perf_counter()
                time.sleep(17.0)  # the 3 s scenario at a fifth of real time
                policy.stop()
                wall = time.perf_counter() - t0
                rows = policy.rows
                print(f"DAQ: {len(rows)} samples of 3 signals in {wall:.1f} s wall ({len(rows) / wall:.0f} per s at a fifth of real time)")
                check(len(rows) > 2000, f"pyxcp recorded {len(rows)} samples at the controller event")
                tol = [1e-3, 1e-3, 1e-4]
                close = lambda vals, want: all(abs(a - b) <= tl + 1e-6 * abs(b) for a, b, tl in zip(vals, want, tol))
                # pyxcp gives timestamps from the list's start: the offset is the MIL time of
                # the first sample — found once, then every sample must match at its time.
                first_ms = round(rows[0][0] / 1e6)
                offsets = [k - first_ms for k in sorted(mil) if close(rows[0][1], mil[k])]
                check(len(offsets) >= 1, f"the first recorded sample is in the MIL log (offsets {offsets[:3]} ms)")
                offset = offsets[0] if offsets else 0
                wrong, seen = [], 0
                for ts_ns, vals in rows:
                    k = round(ts_ns / 1e6) + offset
                    if k not in mil:
                        wrong.append((k, vals, None))
                        continue
                    seen += 1
                    if not close(vals, mil[k]):
                        wrong.append((k, vals, mil[k]))
                check(seen == len(rows) and not wrong,
                      f"every recorded sample ({seen} matched by timestamp) equals the MIL CSV {wrong[:2]}")
                # Ctrl-C ends the served ECU while the master is still connected.
                server.send_signal(signal.SIGINT)
                code = server.wait(timeout=10)
                rest = server.stdout.read()
                check(code == 0 and rest.startswith("interrupted (Ctrl-C) after serving"),
                      f"Ctrl-C ends the server cleanly (exit {code}): {rest.strip()}")
        finally:
            if server.poll() is None:
                server.terminate()
                server.wait(timeout=10)
    finish("XCP")


if __name__ == "__main__":
    main()
