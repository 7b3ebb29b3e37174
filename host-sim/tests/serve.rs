//! `host-sim serve` on hostile input: garbage, truncated messages, a wrong CTR, a second master.

use std::net::UdpSocket;
use std::sync::mpsc;
use std::time::Duration;

use calibration_map::{Calibration, Upshift};
use host_sim::scenario::Scenario;
use host_sim::xcp_ecu::{serve, ServeOptions, ServeReport};

fn message(ctr: u16, packet: &[u8]) -> Vec<u8> {
    let mut m = (packet.len() as u16).to_le_bytes().to_vec();
    m.extend_from_slice(&ctr.to_le_bytes());
    m.extend_from_slice(packet);
    m
}

/// Serves `scenario` on a free port in a thread; returns the server and a master socket
/// connected to it (reads time out after `timeout_ms`).
fn start(
    scenario: Scenario,
    speed: f64,
    linger_s: f64,
    timeout_ms: u64,
) -> (std::thread::JoinHandle<ServeReport>, UdpSocket) {
    let (tx, rx) = mpsc::channel();
    let server = std::thread::spawn(move || {
        let opts = ServeOptions {
            address: "127.0.0.1:0".parse().unwrap(),
            speed,
            linger_s,
        };
        serve(
            &scenario,
            Calibration::default(),
            &opts,
            |a| tx.send(a).unwrap(),
            || false,
        )
        .unwrap()
    });
    let addr = rx.recv().unwrap();
    (server, socket_to(addr, timeout_ms))
}

fn socket_to(addr: std::net::SocketAddr, timeout_ms: u64) -> UdpSocket {
    let m = UdpSocket::bind("127.0.0.1:0").unwrap();
    m.connect(addr).unwrap();
    m.set_read_timeout(Some(Duration::from_millis(timeout_ms)))
        .unwrap();
    m
}

fn ask(sock: &UdpSocket, datagram: &[u8]) -> Option<Vec<u8>> {
    sock.send(datagram).unwrap();
    let mut buf = [0u8; 2048];
    match sock.recv(&mut buf) {
        Ok(n) => Some(buf[..n].to_vec()),
        Err(_) => None,
    }
}

#[test]
fn garbage_truncated_messages_a_wrong_ctr_and_a_second_master_get_defined_answers() {
    let scenario = Scenario::forced_upshift(Upshift::D2D3, 30.0, &Calibration::default());
    // As fast as it goes; then serving on for the questions below.
    let (server, master) = start(scenario, 0.0, 4.0, 300);
    let addr = master.peer_addr().unwrap();
    // Before CONNECT: nothing is answered.
    assert_eq!(ask(&master, &message(0, &[0xFD])), None);
    // Garbage and a truncated message: dropped, the server still answers what follows.
    assert_eq!(ask(&master, &[0xDE, 0xAD]), None);
    assert_eq!(ask(&master, &[9, 0, 0, 0, 0xFF]), None);
    // CONNECT with any counter: the answer carries the slave's own.
    let r = ask(&master, &message(0xBEEF, &[0xFF, 0x00])).unwrap();
    assert_eq!(r[..4], [8, 0, 0, 0]);
    assert_eq!(r[4], 0xFF);
    // An unknown command, and a command cut short.
    assert_eq!(
        ask(&master, &message(3, &[0x42])).unwrap()[4..],
        [0xFE, 0x20]
    );
    assert_eq!(
        ask(&master, &message(4, &[0xF6, 0])).unwrap()[4..],
        [0xFE, 0x21]
    );
    // A second master is not answered while the first is connected …
    let other = socket_to(addr, 300);
    assert_eq!(ask(&other, &message(0, &[0xFF, 0x00])), None);
    // … and is, once the first has disconnected.
    assert_eq!(ask(&master, &message(5, &[0xFE])).unwrap()[4..], [0xFF]);
    assert_eq!(ask(&other, &message(0, &[0xFF, 0x00])).unwrap()[4], 0xFF);
    let report = server.join().unwrap();
    assert!(report.datagrams >= 9, "{report:?}");
    assert!(report.sim_s > 2.9, "{report:?}");
}

#[test]
fn a_daq_list_at_the_controller_event_records_what_mil_logs() {
    use host_sim::xcp_ecu::measurement_address;
    let cal = Calibration::default();
    let scenario = Scenario::forced_upshift(Upshift::D2D3, 30.0, &cal);
    let reference = host_sim::mil::run(
        &scenario,
        cal,
        firmware::CalSource::Flash,
        &host_sim::plant::params::PlantParams::default(),
    );
    let (server, m) = start(scenario.clone(), 1.0, 0.5, 500);
    let signals = ["turbine_rpm", "output_rpm", "cmd_c3_bar"];
    let mut cmds: Vec<Vec<u8>> = vec![
        vec![0xFF, 0],             // CONNECT
        vec![0xD6],                // FREE_DAQ
        vec![0xD5, 0, 1, 0],       // ALLOC_DAQ 1
        vec![0xD4, 0, 0, 0, 1],    // ALLOC_ODT list 0: 1
        vec![0xD3, 0, 0, 0, 0, 3], // ALLOC_ODT_ENTRY list 0 odt 0: 3
        vec![0xE2, 0, 0, 0, 0, 0], // SET_DAQ_PTR 0/0/0
    ];
    for s in signals {
        let a = measurement_address(s).unwrap().to_le_bytes();
        cmds.push(vec![0xE1, 0xFF, 4, 0, a[0], a[1], a[2], a[3]]); // WRITE_DAQ
    }
    cmds.push(vec![0xE0, 0x10, 0, 0, 0, 0, 1, 0]); // SET_DAQ_LIST_MODE timestamp, event 0
    cmds.push(vec![0xDE, 1, 0, 0]); // START_STOP_DAQ_LIST start
    for (k, c) in cmds.iter().enumerate() {
        let r = ask(&m, &message(k as u16, c)).expect("answered");
        assert_eq!(r[4], 0xFF, "{c:x?}: {r:x?}");
    }
    // Record until the server stops sending.
    let mut got: Vec<(u32, [f32; 3])> = Vec::new();
    let mut buf = [0u8; 4096];
    while let Ok(n) = m.recv(&mut buf) {
        let mut at = 0;
        while at + 4 <= n {
            let len = u16::from_le_bytes([buf[at], buf[at + 1]]) as usize;
            let p = &buf[at + 4..at + 4 + len];
            if p[0] == 0 && len == 1 + 4 + 12 {
                let f = |k: usize| f32::from_le_bytes(p[5 + 4 * k..9 + 4 * k].try_into().unwrap());
                got.push((
                    u32::from_le_bytes(p[1..5].try_into().unwrap()),
                    [f(0), f(1), f(2)],
                ));
            }
            at += 4 + len;
        }
    }
    let report = server.join().unwrap();
    assert!(got.len() > 2000, "{} samples, {report:?}", got.len());
    // Every sample is the MIL log's at its timestamp, to the f32 the area holds.
    let by_us: std::collections::HashMap<u32, &host_sim::mil::Sample> = reference
        .samples
        .iter()
        .map(|s| ((s.t_s * 1e6).round() as u32, s))
        .collect();
    let mut in_shift = 0;
    for (t, v) in &got {
        let s = by_us
            .get(t)
            .unwrap_or_else(|| panic!("no MIL sample at {t} µs"));
        assert_eq!(
            *v,
            [
                s.turbine_rpm as f32,
                s.output_rpm as f32,
                s.cmd_bar[2] as f32
            ],
            "{t}"
        );
        in_shift += usize::from(s.shift.is_some());
    }
    assert!(in_shift > 500, "{in_shift} samples during the shift");
    // Consecutive timestamps one task period apart: nothing lost on loopback.
    assert!(
        got.windows(2).all(|w| w[1].0 - w[0].0 == 1000),
        "gaps in the recording"
    );
}

#[test]
fn the_tool_holds_the_gear_and_then_commands_the_shift_through_the_driver_inputs() {
    use host_sim::xcp_ecu::{driver_address, measurement_address};
    let cal = Calibration::default();
    // The scenario asks for D3 at 0.6 s; the tool's inputs take over before that.
    let scenario = Scenario::forced_upshift(Upshift::D2D3, 30.0, &cal);
    let (server, m) = start(scenario, 1.0, 0.0, 500);
    let mut ctr = 0u16;
    let mut cmd = |c: &[u8]| {
        ctr += 1;
        ask(&m, &message(ctr, c)).expect("answered")[4..].to_vec()
    };
    assert_eq!(cmd(&[0xFF, 0])[0], 0xFF);
    let write = |name: &str, v: f32| {
        let a = driver_address(name).unwrap().to_le_bytes();
        let mut c = vec![0xED, 4, 0, 0, a[0], a[1], a[2], a[3]];
        c.extend_from_slice(&v.to_le_bytes());
        c
    };
    // Inputs out of range or between positions are refused.
    assert_eq!(cmd(&write("throttle_pct", 120.0)), [0xFE, 0x22]);
    assert_eq!(cmd(&write("gear_request", 2.5)), [0xFE, 0x22]);
    for (n, v) in [
        ("throttle_pct", 30.0),
        ("selector", 3.0),
        ("gear_request", 2.0),
        ("override", 1.0),
    ] {
        assert_eq!(cmd(&write(n, v)), [0xFF], "{n}");
    }
    let gear = |cmd: &mut dyn FnMut(&[u8]) -> Vec<u8>| {
        let a = measurement_address("gear").unwrap().to_le_bytes();
        let r = cmd(&[0xF4, 4, 0, 0, a[0], a[1], a[2], a[3]]);
        f32::from_le_bytes(r[1..5].try_into().unwrap())
    };
    std::thread::sleep(Duration::from_millis(1000));
    assert_eq!(
        gear(&mut cmd),
        2.0,
        "held in D2 past the scenario's request"
    );
    assert_eq!(cmd(&write("gear_request", 3.0)), [0xFF]);
    std::thread::sleep(Duration::from_millis(1500));
    assert_eq!(gear(&mut cmd), 3.0, "the tool's request shifted to D3");
    server.join().unwrap();
}

#[test]
fn ctrl_c_ends_the_served_ecu_cleanly_and_tells_the_master() {
    // The binary, as an engineer runs it: a long scenario at real time, interrupted.
    let exe = env!("CARGO_BIN_EXE_host-sim");
    let mut child = std::process::Command::new(exe)
        .args(["serve", "--xcp", "127.0.0.1:0", "--linger", "600"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    std::io::BufRead::read_line(&mut out, &mut line).unwrap();
    assert!(line.starts_with("serving XCP on UDP "), "{line}");
    let addr: std::net::SocketAddr = line["serving XCP on UDP ".len()..]
        .split(':')
        .take(2)
        .collect::<Vec<_>>()
        .join(":")
        .parse()
        .unwrap();
    let master = socket_to(addr, 2000);
    assert_eq!(
        ask(&master, &message(0, &[0xFF, 0x00])).unwrap()[4],
        0xFF,
        "connected"
    );
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    // The master hears that the session is over (EV_SESSION_TERMINATED) ...
    let mut buf = [0u8; 64];
    let n = master
        .recv(&mut buf)
        .expect("an event before the server goes");
    assert_eq!(buf[4..n], [0xFD, 0x07]);
    // ... and the server ends with its report and success, long before its linger is over.
    let status = child.wait().unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut out, &mut rest).unwrap();
    assert!(status.success(), "{status:?}: {rest}");
    assert!(
        rest.starts_with("interrupted (Ctrl-C) after serving "),
        "{rest}"
    );
}
