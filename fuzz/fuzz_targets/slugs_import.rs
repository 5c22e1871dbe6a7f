//! Target 2: the structuredslugs importer, then the checker, on arbitrary text.
//!
//! `slugs::import` and `check::check_file` must return `Ok` or `Err(Diagnostics)`, never
//! panic, hang or overflow the stack; a spec that checks must also export back to slugs.
#![no_main]

use libfuzzer_sys::fuzz_target;
use uas_spec::{check, slugs};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let file = match slugs::import(text, "Fuzz") {
        Ok(file) => file,
        Err(diags) => {
            assert!(diags.errors().next().is_some(), "Err without an error");
            let _ = diags.render("fuzz.structuredslugs", text);
            return;
        }
    };
    match check::check_file(&file) {
        Ok(checked) => {
            for spec in &checked.specs {
                let _ = slugs::export(spec);
            }
        }
        Err(diags) => {
            assert!(diags.errors().next().is_some(), "Err without an error");
            let _ = diags.render("fuzz.structuredslugs", text);
        }
    }
});
