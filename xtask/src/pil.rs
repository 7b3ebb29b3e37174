//! `cargo xtask pil`: the controller on the Cortex-M4F (QEMU `mps2-an386`), on the calibration
//! image flashed as a file of its own, closed against the host's plant — the paper's HIL step.
//!
//! The image is written by the code path of `calib hex`; QEMU loads the application ELF
//! (without its own `.calibration` section: QEMU refuses two images over one address) and the
//! .hex with its generic loader, as a flashing tool writes the two regions. Each controller tick the host's loop sends the
//! sensor inputs over UART0 and the target answers with its outputs (`firmware::link`), in
//! lockstep; every read from the target is bounded in time, so a link that stops or garbles
//! ends the run with a message naming the tick.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use calibration_map::Calibration;
use firmware::link::{self, Frame};
use firmware::{replay, CalSource, Outputs};
use host_sim::evaluate::{evaluate, shifts, Indicators};
use host_sim::mil::{self, Loop, Run, Sample};
use host_sim::plant::params::PlantParams;
use host_sim::scenario::Scenario;

use crate::hexfile;

/// Longest wait for the target's first frame (s): QEMU's start.
const HELLO_TIMEOUT: Duration = Duration::from_secs(20);
/// Longest wait for one tick's answer (s).
const TICK_TIMEOUT: Duration = Duration::from_secs(5);
/// The part assumed for the tick-time figure: an NXP S32K144 (Cortex-M4F, the common
/// automotive-grade M4F) in normal RUN mode at 80 MHz, its flash behind wait states and a
/// prefetch buffer: 1.5 cycles per instruction on average, a conservative figure for branchy
/// float code.
pub const ASSUMED_PART: &str = "NXP S32K144 (Cortex-M4F) at 80 MHz, 1.5 cycles per instruction";
pub const ASSUMED_CLOCK_MHZ: f64 = 80.0;
pub const ASSUMED_CPI: f64 = 1.5;

/// What to run (the command's arguments).
#[derive(Clone, Debug, Default, clap::Args)]
pub struct Options {
    /// Values file the image is built from (as `calib hex`).
    #[arg(long)]
    pub values: Option<PathBuf>,
    /// Flash this .hex as it is instead.
    #[arg(long)]
    pub hex: Option<PathBuf>,
    /// A forced upshift (D1D2 … D5D6) …
    #[arg(long)]
    pub shift: Option<String>,
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub throttle: f64,
    /// … or a scenario file.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// The PIL trace as MDF4.
    #[arg(long)]
    pub mdf: Option<PathBuf>,
    /// Every indicator of PIL and MIL side by side.
    #[arg(long)]
    pub compare_mil: bool,
}

/// A broken link on purpose, for the tests of its handling.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sabotage {
    None,
    /// Send tick `n` with a corrupted CRC: the target refuses it and stops.
    Garble(u32),
    /// Freeze QEMU (SIGSTOP) before tick `n`: the target stops answering.
    Pause(u32),
}

/// A PIL run's results.
pub struct PilRun {
    pub run: Run,
    /// Where the target's calibration came from: (flash, layout id, CRC, refusal code).
    pub hello: (bool, u32, u32, u8),
    /// SysTick counts of each tick's `step`, and counts per 1000 instructions.
    pub cycles: Vec<u32>,
    pub per_1000: u32,
}

/// The link to the target: QEMU's UART0 on its stdin/stdout, read by a thread so that every
/// wait is bounded.
struct Link {
    child: Child,
    stdin: ChildStdin,
    bytes: Receiver<Vec<u8>>,
    pending: Vec<u8>,
    rx: link::Receiver,
}

impl Link {
    fn start(elf: &Path, hex: &Path) -> Result<Link, String> {
        let mut child = crate::firmware::qemu_on_stdio(elf, Some(7))
            .arg("-device")
            .arg(format!("loader,file={}", hex.display()))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("qemu-system-arm: cannot start: {e}"))?;
        let stdin = child.stdin.take().ok_or("qemu: no stdin")?;
        let mut stdout = child.stdout.take().ok_or("qemu: no stdout")?;
        let (tx, bytes) = mpsc::channel();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            loop {
                match stdout.read(&mut buf) {
                    Ok(0) | Err(_) => break,
                    Ok(n) => {
                        if tx.send(buf[..n].to_vec()).is_err() {
                            break;
                        }
                    }
                }
            }
        });
        Ok(Link {
            child,
            stdin,
            bytes,
            pending: Vec::new(),
            rx: link::Receiver::default(),
        })
    }

    fn send(&mut self, f: &Frame) -> Result<(), String> {
        let mut buf = [0u8; link::MAX_PAYLOAD + link::OVERHEAD];
        let n = f.encode(&mut buf);
        self.stdin
            .write_all(&buf[..n])
            .and_then(|()| self.stdin.flush())
            .map_err(|e| format!("the link to the target is closed: {e}"))
    }

    /// The next frame, within `timeout`.
    fn receive(&mut self, timeout: Duration, what: &str) -> Result<Frame, String> {
        let until = Instant::now() + timeout;
        loop {
            while !self.pending.is_empty() {
                let b = self.pending.remove(0);
                match self.rx.push(b) {
                    None => {}
                    Some(Ok(f)) => return Ok(f),
                    Some(Err(e)) => {
                        return Err(format!("{what}: garbled frame from the target ({e:?})"))
                    }
                }
            }
            let left = until.saturating_duration_since(Instant::now());
            match self.bytes.recv_timeout(left) {
                Ok(b) => self.pending.extend(b),
                Err(RecvTimeoutError::Timeout) => {
                    return Err(format!(
                        "{what}: no answer from the target within {} s",
                        timeout.as_secs_f64()
                    ))
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(format!("{what}: the target stopped (QEMU exited)"))
                }
            }
        }
    }

    fn finish(mut self) -> Result<(), String> {
        let _ = self.send(&Frame::new(link::END, 0, &[]));
        let until = Instant::now() + Duration::from_secs(10);
        loop {
            match self.child.try_wait() {
                Ok(Some(s)) if s.success() => return Ok(()),
                Ok(Some(s)) => return Err(format!("the target ended with {s}")),
                Ok(None) if Instant::now() < until => std::thread::sleep(Duration::from_millis(5)),
                _ => {
                    let _ = self.child.kill();
                    return Err("the target did not stop after END".into());
                }
            }
        }
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// The calibration the target will find in `hex`, as the firmware's own start-up selects it.
pub fn flashed_calibration(hex: &Path) -> Result<(Calibration, CalSource), String> {
    let text = host_sim::limits::read_input(hex)?;
    let region = hexfile::decode(&text).map_err(|e| format!("{}: {e}", hex.display()))?;
    Ok(firmware::calibration::select(&region))
}

/// Runs `scenario` with the controller on the target, flashed with `hex`.
pub fn run_on_target(elf: &Path, hex: &Path, scenario: &Scenario) -> Result<PilRun, String> {
    run_sabotaged(elf, hex, scenario, Sabotage::None)
}

/// [`run_on_target`] with the link broken as `sabotage` says.
pub fn run_sabotaged(
    elf: &Path,
    hex: &Path,
    scenario: &Scenario,
    sabotage: Sabotage,
) -> Result<PilRun, String> {
    let (cal, source) = flashed_calibration(hex)?;
    let mut l = Link::start(elf, hex)?;
    let mut start = scenario.period_ms.to_le_bytes().to_vec();
    start.push(scenario.start_gear().number() as u8);
    l.send(&Frame::new(link::START, 0, &start))?;
    let hello = l.receive(HELLO_TIMEOUT, "start-up")?;
    if hello.kind != link::HELLO {
        return Err(format!(
            "start-up: expected HELLO, the target sent kind {}",
            hello.kind
        ));
    }
    let info = link::read_hello(hello.data());
    let per_1000 = match hello.data().get(10..14) {
        Some(&[a, b, c, d]) => u32::from_le_bytes([a, b, c, d]),
        _ => 0,
    };
    let plant = PlantParams::default();
    let mut lp = Loop::new(scenario, cal, source, &plant);
    let mut samples: Vec<Sample> = Vec::new();
    let mut cycles = Vec::new();
    let mut seq: u32 = 0;
    let h = plant.step_s;
    while lp.time_s() + 0.5 * h < scenario.duration_s {
        let t = lp.time_s();
        let s = lp.step_with(scenario, &mut |i| -> Result<Outputs, String> {
            seq = seq.wrapping_add(1);
            let what = format!("tick {seq} (t = {t:.3} s)");
            match sabotage {
                Sabotage::Garble(n) if n == seq => {
                    let mut buf = [0u8; link::MAX_PAYLOAD + link::OVERHEAD];
                    let len = Frame::new(link::TICK, seq, &replay::encode(i)).encode(&mut buf);
                    buf[len - 1] ^= 0xFF;
                    l.stdin
                        .write_all(&buf[..len])
                        .and_then(|()| l.stdin.flush())
                        .map_err(|e| format!("{what}: {e}"))?;
                }
                Sabotage::Pause(n) if n == seq => {
                    let _ = Command::new("kill")
                        .arg("-STOP")
                        .arg(l.child.id().to_string())
                        .status();
                    l.send(&Frame::new(link::TICK, seq, &replay::encode(i)))?;
                }
                _ => l.send(&Frame::new(link::TICK, seq, &replay::encode(i)))?,
            }
            let f = l.receive(TICK_TIMEOUT, &what)?;
            if f.kind != link::ANSWER || f.seq != seq {
                return Err(format!(
                    "{what}: expected ANSWER {seq}, the target sent kind {} seq {}",
                    f.kind, f.seq
                ));
            }
            let d = f.data();
            if d.len() < link::OUTPUTS_LEN + 4 {
                return Err(format!("{what}: short answer ({} bytes)", d.len()));
            }
            let c = &d[link::OUTPUTS_LEN..link::OUTPUTS_LEN + 4];
            cycles.push(u32::from_le_bytes([c[0], c[1], c[2], c[3]]));
            Ok(link::decode_outputs(d))
        })?;
        samples.push(s);
    }
    l.finish()?;
    Ok(PilRun {
        run: Run {
            samples,
            cal_source: source,
            period_ms: scenario.period_ms,
            faults: Vec::new(),
            adaptation: host_sim::mil::Adaptation::unreported(),
        },
        hello: info,
        cycles,
        per_1000,
    })
}

/// The ELF of the PIL program (built with the replay program), without its `.calibration`
/// section: the application image, to which the calibration image is flashed apart — QEMU
/// refuses two images over one address, as a flashing tool flashes the two regions apart.
pub fn elf() -> Result<PathBuf, String> {
    let (replay_elf, _, _) = crate::firmware::build()?;
    let full = replay_elf.with_file_name("pil");
    let dir = crate::firmware::out_dir().join("pil");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let app = dir.join("pil-app.elf");
    let out = Command::new("arm-none-eabi-objcopy")
        .arg("--remove-section=.calibration")
        .arg(&full)
        .arg(&app)
        .output()
        .map_err(|e| format!("arm-none-eabi-objcopy: cannot start: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "arm-none-eabi-objcopy: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(app)
}

fn indicators(run: &Run, cal: &Calibration) -> Vec<(String, Option<Indicators>)> {
    shifts(&run.samples)
        .iter()
        .map(|s| {
            let t0 = run.samples[s.start].t_s;
            (
                format!(
                    "{:?} {}→{} at {t0:.3} s",
                    s.info.kind,
                    s.info.from.name(),
                    s.info.to.name()
                ),
                evaluate(&run.samples, s, cal),
            )
        })
        .collect()
}

/// Whether two runs are the same, command for command: the first sample that differs.
pub fn first_difference(a: &[Sample], b: &[Sample]) -> Option<usize> {
    if a.len() != b.len() {
        return Some(a.len().min(b.len()));
    }
    a.iter().zip(b).position(|(x, y)| {
        x.cmd_bar.map(f64::to_bits) != y.cmd_bar.map(f64::to_bits)
            || x.phase != y.phase
            || x.gear != y.gear
            || x.fallback != y.fallback
            || x.torque_reduction_nm.to_bits() != y.torque_reduction_nm.to_bits()
            || x.turbine_rpm.to_bits() != y.turbine_rpm.to_bits()
    })
}

/// `cargo xtask pil`.
pub fn pil(o: &Options) -> Result<String, String> {
    let scenario = match (&o.scenario, &o.shift) {
        (Some(p), _) => {
            Scenario::from_toml(&p.display().to_string(), &host_sim::limits::read_input(p)?)?
        }
        (None, Some(name)) => {
            host_sim::cli::check_throttle(o.throttle)?;
            let u = host_sim::cli::parse_upshift(name)?;
            let cal = match &o.values {
                Some(v) => crate::calib::load_values(v)?,
                None => Calibration::DEFAULT,
            };
            Scenario::forced_upshift(u, o.throttle, &cal)
        }
        (None, None) => return Err("give --shift D2D3 (with --throttle) or --scenario FILE".into()),
    };
    let mut outputs = host_sim::outfile::Outputs::new();
    outputs
        .input(o.values.as_deref())
        .input(o.hex.as_deref())
        .input(o.scenario.as_deref())
        .output(o.plot.as_deref())
        .output(o.csv.as_deref())
        .output(o.mdf.as_deref());
    outputs.check()?;
    let dir = crate::firmware::out_dir().join("pil");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let hex = match &o.hex {
        Some(h) => h.clone(),
        None => {
            let values = match &o.values {
                Some(v) => v.clone(),
                None => {
                    let empty = dir.join("defaults.toml");
                    std::fs::write(&empty, "").map_err(|e| format!("{}: {e}", empty.display()))?;
                    empty
                }
            };
            let hex = dir.join("cal.hex");
            crate::calib::hex(&values, &hex)?;
            hex
        }
    };
    let (cal, source) = flashed_calibration(&hex)?;
    let elf = elf()?;
    let t0 = Instant::now();
    let p = run_on_target(&elf, &hex, &scenario)?;
    let wall_s = t0.elapsed().as_secs_f64();
    let mil = mil::run(&scenario, cal, source, &PlantParams::default());
    let diff = first_difference(&p.run.samples, &mil.samples);
    let to_instr = |c: f64| {
        if p.per_1000 > 0 {
            c * 1000.0 / f64::from(p.per_1000)
        } else {
            f64::NAN
        }
    };
    let max = p.cycles.iter().copied().max().unwrap_or(0);
    let mean = p.cycles.iter().map(|&c| f64::from(c)).sum::<f64>() / p.cycles.len().max(1) as f64;
    let (max_i, mean_i) = (to_instr(f64::from(max)), to_instr(mean));
    let tick_us = max_i * ASSUMED_CPI / ASSUMED_CLOCK_MHZ;
    let load_pct = 100.0 * tick_us / (f64::from(scenario.period_ms) * 1000.0);
    let (flash, layout, crc, why) = p.hello;
    let source_text = if flash {
        format!("flashed image (layout 0x{layout:08X}, CRC 0x{crc:08X})")
    } else {
        format!(
            "built-in defaults: the flashed image was refused ({}; header layout 0x{layout:08X}, CRC 0x{crc:08X})",
            link::refusal_name(why)
        )
    };
    if let Some(path) = &o.plot {
        outputs.stage(
            path,
            host_sim::plot::fig15(&p.run.samples, &format!("PIL: {}", scenario.name))?,
        );
    }
    if let Some(path) = &o.csv {
        outputs.stage(path, host_sim::report::csv(&p.run.samples));
    }
    if let Some(path) = &o.mdf {
        let comment = host_sim::mdf::calibration_comment(&format!("PIL: {}", scenario.name), &cal);
        outputs.stage(path, host_sim::mdf::trace(&p.run.samples, &comment)?);
    }
    outputs.commit()?;
    let pil_ind = indicators(&p.run, &cal);
    let mil_ind = indicators(&mil, &cal);
    if o.json {
        let shifts: Vec<serde_json::Value> = pil_ind
            .iter()
            .zip(&mil_ind)
            .map(|((label, a), (_, b))| {
                serde_json::json!({
                    "shift": label,
                    "pil": a.as_ref().map(host_sim::report::json),
                    "mil": b.as_ref().map(host_sim::report::json),
                })
            })
            .collect();
        let v = serde_json::json!({
            "scenario": scenario.name,
            "calibration": {"flash": flash, "layout_id": layout, "crc": crc, "refusal": link::refusal_name(why)},
            "ticks": p.cycles.len(),
            "pil_equals_mil": diff.is_none(),
            "first_difference_s": diff.and_then(|k| p.run.samples.get(k)).map(|s| s.t_s),
            "instructions_per_tick_max": max_i,
            "instructions_per_tick_mean": mean_i,
            "assumed_part": ASSUMED_PART,
            "assumed_clock_mhz": ASSUMED_CLOCK_MHZ,
            "assumed_cpi": ASSUMED_CPI,
            "worst_tick_us": tick_us,
            "cpu_load_pct": load_pct,
            "wall_s": wall_s,
            "shifts": shifts,
        });
        return serde_json::to_string_pretty(&v).map_err(|e| e.to_string());
    }
    let mut t = format!(
        "PIL: {} on the Cortex-M4F (QEMU mps2-an386), task {} ms, {} ticks in {wall_s:.1} s\n  calibration: {source_text}\n",
        scenario.name,
        scenario.period_ms,
        p.cycles.len()
    );
    for ((label, a), (_, b)) in pil_ind.iter().zip(&mil_ind) {
        match (a, b) {
            (Some(a), Some(b)) if o.compare_mil => {
                t.push_str(&format!(
                    "{label}\n  {:<18} {:>12} {:>12}\n",
                    "indicator", "PIL", "MIL"
                ));
                for (d, (x, y)) in host_sim::evaluate::INDICATORS
                    .iter()
                    .zip(a.values().iter().zip(b.values()))
                {
                    t.push_str(&format!(
                        "  {:<18} {x:>12.3} {y:>12.3}{}\n",
                        d.name,
                        if x.to_bits() == y.to_bits() {
                            ""
                        } else {
                            "  DIFFERS"
                        }
                    ));
                }
            }
            (Some(a), _) => t.push_str(&host_sim::report::table(label, a)),
            (None, _) => t.push_str(&format!("{label}: no speed phase\n")),
        }
    }
    t.push_str(&match diff {
        None => format!(
            "  PIL = MIL: every pressure command, phase, gear and fallback of all {} plant steps identical\n",
            p.run.samples.len()
        ),
        Some(k) => format!(
            "  PIL and MIL DIFFER from t = {:.3} s (plant step {k})\n",
            p.run.samples.get(k).map_or(f64::NAN, |s| s.t_s)
        ),
    });
    t.push_str(&format!(
        "  target: {max_i:.0} instructions per tick at most, {mean_i:.0} on average; on an {ASSUMED_PART}: {tick_us:.1} µs worst case, {load_pct:.2} % of the {} ms task\n",
        scenario.period_ms
    ));
    for path in [&o.plot, &o.csv, &o.mdf].into_iter().flatten() {
        t.push_str(&format!("  wrote {}\n", path.display()));
    }
    if diff.is_some() {
        return Err(t);
    }
    Ok(t)
}

/// `pil_shift_s` for `cargo xtask bench`: the wall time of one PIL D2D3 at 30 % on the
/// defaults (QEMU started, 3000 ticks over the link, QEMU stopped).
pub fn bench_shift() -> Result<f64, String> {
    let elf = elf()?;
    let dir = crate::firmware::out_dir().join("pil");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let values = dir.join("defaults.toml");
    std::fs::write(&values, "").map_err(|e| format!("{}: {e}", values.display()))?;
    let hex = dir.join("bench.hex");
    crate::calib::hex(&values, &hex)?;
    let scenario =
        Scenario::forced_upshift(calibration_map::Upshift::D2D3, 30.0, &Calibration::DEFAULT);
    let t = Instant::now();
    run_on_target(&elf, &hex, &scenario)?;
    Ok(t.elapsed().as_secs_f64())
}
