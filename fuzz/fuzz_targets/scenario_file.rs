//! Scenario files as `host-sim run` meets them. Parsing and checking never panic: a bad file
//! is an error message, never a crash.
#![no_main]

use host_sim::scenario::Scenario;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    if let Ok(s) = Scenario::from_toml("fuzz.toml", text) {
        let _ = s.check();
        let _ = s.start_gear();
        let _ = s.driver_at(0.0);
    }
});
