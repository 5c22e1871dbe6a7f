//! Target 1: the `.gr1` parser and checker on arbitrary text.
//!
//! `check::check_str` must return `Ok` or `Err(Diagnostics)`, never panic, hang or overflow
//! the stack; rendering the diagnostics against the source (what the CLI prints) must not
//! panic either, whatever the spans are.
#![no_main]

use libfuzzer_sys::fuzz_target;
use uas_spec::check;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match check::check_str(text) {
        Ok(checked) => {
            for w in &checked.warnings {
                let _ = w.render("fuzz.gr1", text);
            }
        }
        Err(diags) => {
            assert!(diags.errors().next().is_some(), "Err without an error");
            let _ = diags.render("fuzz.gr1", text);
            let _ = diags.to_string();
        }
    }
});
