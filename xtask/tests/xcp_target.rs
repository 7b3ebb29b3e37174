//! The XCP slave on the Cortex-M4F (QEMU `mps2-an386`), over UART0 as XCP on SxI (header
//! LEN_CTR_WORD, no checksum): the same pages as the host's virtual ECU, on the target, built
//! with `panic-never`. Needs Debian's target toolchain and QEMU (`.ci/run` installs both);
//! without them the test says it is skipped.
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use calibration_map::image::HEADER_LEN;
use calibration_map::{encode_region, Calibration, CAL_BASE_ADDRESS, CAL_REGION_SIZE};

fn xcp_elf() -> Option<PathBuf> {
    if !xtask::firmware::target_tools_present() {
        eprintln!("skipped: no Debian rustc-web or qemu-system-arm");
        return None;
    }
    let (replay, _, _) = xtask::firmware::build().expect("build the target programs");
    Some(replay.with_file_name("xcp"))
}

struct Target {
    child: std::process::Child,
    stdin: std::process::ChildStdin,
    bytes: mpsc::Receiver<u8>,
    ctr: u16,
}

impl Target {
    fn start(elf: &Path) -> Target {
        let mut child = xtask::firmware::qemu_on_stdio(elf, None)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("qemu");
        let stdin = child.stdin.take().unwrap();
        let mut stdout = child.stdout.take().unwrap();
        let (tx, bytes) = mpsc::channel();
        std::thread::spawn(move || {
            let mut b = [0u8; 1];
            while let Ok(1) = stdout.read(&mut b) {
                if tx.send(b[0]).is_err() {
                    break;
                }
            }
        });
        Target {
            child,
            stdin,
            bytes,
            ctr: 0,
        }
    }

    /// Sends one command, returns its answer's packet (None: no answer within a second).
    fn ask(&mut self, cmd: &[u8]) -> Option<Vec<u8>> {
        let mut m = (cmd.len() as u16).to_le_bytes().to_vec();
        m.extend_from_slice(&self.ctr.to_le_bytes());
        m.extend_from_slice(cmd);
        self.ctr = self.ctr.wrapping_add(1);
        self.stdin.write_all(&m).unwrap();
        self.stdin.flush().unwrap();
        let until = Instant::now() + Duration::from_secs(1);
        let next = || {
            self.bytes
                .recv_timeout(until.saturating_duration_since(Instant::now()))
                .ok()
        };
        let head = [next()?, next()?, next()?, next()?];
        let len = u16::from_le_bytes([head[0], head[1]]) as usize;
        (0..len).map(|_| next()).collect()
    }
}

impl Drop for Target {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn the_slave_on_the_target_uploads_its_region_and_checks_every_download() {
    let Some(elf) = xcp_elf() else { return };
    let mut t = Target::start(&elf);
    // Before CONNECT: nothing.
    assert_eq!(t.ask(&[0xFD]), None);
    let r = t.ask(&[0xFF, 0]).expect("CONNECT answered");
    assert_eq!(r[..4], [0xFF, 0x05, 0x80, 255]);
    let id = t.ask(&[0xFA, 1]).unwrap();
    assert_eq!(&id[8..], b"TcuShiftCalibration");
    // The whole region, as the default image the program carries.
    assert_eq!(
        t.ask(&[0xF6, 0, 0, 0, 0x00, 0xF0, 0x03, 0x00]).unwrap(),
        [0xFF]
    );
    let mut region = Vec::new();
    while region.len() < CAL_REGION_SIZE {
        let n = (CAL_REGION_SIZE - region.len()).min(254) as u8;
        let r = t.ask(&[0xF5, n]).unwrap();
        assert_eq!(r[0], 0xFF);
        region.extend_from_slice(&r[1..]);
    }
    assert_eq!(region, encode_region(&Calibration::default()).to_vec());
    // FP of D2D3 in range, read back; out of range refused, nothing changed.
    let p = calibration_map::find("scmwf_bar_D2D3FillOC1FP").unwrap();
    let a = (CAL_BASE_ADDRESS + (HEADER_LEN + p.offset()) as u32).to_le_bytes();
    let down = |v: f32| {
        let mut c = vec![0xED, 4, 0, 0, a[0], a[1], a[2], a[3]];
        c.extend_from_slice(&v.to_le_bytes());
        c
    };
    let up = [0xF4, 4, 0, 0, a[0], a[1], a[2], a[3]];
    assert_eq!(t.ask(&down(2.2)).unwrap(), [0xFF]);
    assert_eq!(t.ask(&up).unwrap()[1..], 2.2f32.to_le_bytes());
    assert_eq!(t.ask(&down(9.0)).unwrap(), [0xFE, 0x22]);
    assert_eq!(t.ask(&up).unwrap()[1..], 2.2f32.to_le_bytes());
    // Garbage length: dropped, the slave answers the next command.
    t.stdin.write_all(&[0, 0, 0, 0]).unwrap();
    assert_eq!(t.ask(&[0x42]).unwrap(), [0xFE, 0x20]);
}
