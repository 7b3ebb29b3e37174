//! `host-sim serve` on hostile input: garbage, truncated messages, a wrong CTR, a second master.

use std::net::UdpSocket;
use std::sync::mpsc;
use std::time::Duration;

use calibration_map::{Calibration, Upshift};
use host_sim::scenario::Scenario;
use host_sim::xcp_ecu::{serve, ServeOptions};

fn message(ctr: u16, packet: &[u8]) -> Vec<u8> {
    let mut m = (packet.len() as u16).to_le_bytes().to_vec();
    m.extend_from_slice(&ctr.to_le_bytes());
    m.extend_from_slice(packet);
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
    let cal = Calibration::default();
    let scenario = Scenario::forced_upshift(Upshift::D2D3, 30.0, &cal);
    let (tx, rx) = mpsc::channel();
    let server = std::thread::spawn(move || {
        let opts = ServeOptions {
            address: "127.0.0.1:0".parse().unwrap(),
            // As fast as it goes; then serving on for the questions below.
            speed: 0.0,
            linger_s: 4.0,
        };
        serve(&scenario, cal, &opts, |a| tx.send(a).unwrap()).unwrap()
    });
    let addr = rx.recv().unwrap();
    let master = UdpSocket::bind("127.0.0.1:0").unwrap();
    master.connect(addr).unwrap();
    master
        .set_read_timeout(Some(Duration::from_millis(300)))
        .unwrap();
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
    let other = UdpSocket::bind("127.0.0.1:0").unwrap();
    other.connect(addr).unwrap();
    other
        .set_read_timeout(Some(Duration::from_millis(300)))
        .unwrap();
    assert_eq!(ask(&other, &message(0, &[0xFF, 0x00])), None);
    // … and is, once the first has disconnected.
    assert_eq!(ask(&master, &message(5, &[0xFE])).unwrap()[4..], [0xFF]);
    assert_eq!(ask(&other, &message(0, &[0xFF, 0x00])).unwrap()[4], 0xFF);
    let report = server.join().unwrap();
    assert!(report.datagrams >= 9, "{report:?}");
    assert!(report.sim_s > 2.9, "{report:?}");
}
