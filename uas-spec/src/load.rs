//! Reading spec files: choosing the front end by format and checking the result.

use crate::check::{self, Checked};
use crate::diag::Diagnostics;
use std::path::Path;

/// The input languages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Our `.gr1` language.
    Gr1,
    /// slugs' `structuredslugs`.
    Slugs,
    /// Spectra (`.spectra`).
    Spectra,
}

impl Format {
    /// The format implied by a file name (`.gr1`, `.structuredslugs` / `.slugs`).
    pub fn from_path(path: &Path) -> Option<Format> {
        match path.extension()?.to_str()? {
            "gr1" => Some(Format::Gr1),
            "structuredslugs" | "slugs" => Some(Format::Slugs),
            "spectra" => Some(Format::Spectra),
            _ => None,
        }
    }

    /// Parses a format name.
    pub fn from_name(s: &str) -> Option<Format> {
        match s {
            "gr1" => Some(Format::Gr1),
            "slugs" | "structuredslugs" => Some(Format::Slugs),
            "spectra" => Some(Format::Spectra),
            _ => None,
        }
    }
}

/// A machine name for an imported file: its file stem, as an identifier.
pub fn name_from_path(path: &Path) -> String {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("Spec");
    let mut out = String::new();
    let mut upper = true;
    for c in stem.chars() {
        if c.is_ascii_alphanumeric() {
            if upper {
                out.extend(c.to_uppercase());
            } else {
                out.push(c);
            }
            upper = false;
        } else {
            upper = true;
        }
    }
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert_str(0, "Spec");
    }
    out
}

/// Parses and checks source text in the given format.
pub fn check_source(text: &str, format: Format, name: &str) -> Result<Checked, Diagnostics> {
    check_source_at(text, format, name, None)
}

/// [`check_source`] for text read from `path` (Spectra's `import` is relative to it).
pub fn check_source_at(
    text: &str,
    format: Format,
    name: &str,
    path: Option<&Path>,
) -> Result<Checked, Diagnostics> {
    match format {
        Format::Gr1 => check::check_str(text),
        Format::Slugs => check::check_file(&crate::slugs::import(text, name)?),
        Format::Spectra => check::check_file(&crate::spectra::import_from(
            text,
            name,
            path.map(|p| p.parent().unwrap_or(Path::new("."))),
        )?),
    }
}
