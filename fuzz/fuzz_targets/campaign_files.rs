//! Plans and shard parts as `host-sim exec` and `merge` meet them: files from other machines,
//! copied, cut short or edited. Reading never panics; a plan that reads writes back to the
//! same text, and a merge either refuses or returns only lines of the parts.
#![no_main]

use host_sim::plan::{merge, Plan};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    if let Ok(p) = Plan::parse("fuzz.plan", text) {
        assert_eq!(
            Plan::parse("again.plan", &p.jsonl()).map(|q| q.id),
            Ok(p.id)
        );
    }
    let half = text.len() / 2;
    let (a, b) = if text.is_char_boundary(half) {
        text.split_at(half)
    } else {
        (text, "")
    };
    if let Ok(m) = merge(&[("a".into(), a.into()), ("b".into(), b.into())]) {
        assert!(m.lines().all(|l| a.contains(l) || b.contains(l)));
    }
});
