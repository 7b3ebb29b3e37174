//! Scenario files as `host-sim run` meets them. Parsing and checking never panic: a bad file
//! is an error message (with its line, found from the field), never a crash; a file that
//! checks has faults that check.
#![no_main]

use host_sim::scenario::Scenario;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    if let Ok(s) = Scenario::from_toml("fuzz.toml", text) {
        let _ = s.check();
        let _ = s.start_gear();
        let _ = s.driver_at(0.0);
        // A checked scenario's faults check too (the loop relies on it).
        assert!(s.checked_faults().is_ok());
    }
});
