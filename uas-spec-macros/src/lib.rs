//! The `gr1!` procedural macro. All the work happens in [`uas_spec::expand`]; use the macro
//! through `uas_runtime::gr1!`, whose documentation describes it.
#![forbid(unsafe_code)]

use proc_macro::TokenStream;

/// Checks GR(1) specifications, synthesizes their controllers and expands to typed Rust
/// machines; errors are compile errors at the offending tokens. See `uas_runtime::gr1!`.
#[proc_macro]
pub fn gr1(input: TokenStream) -> TokenStream {
    uas_spec::expand::expand(input.into()).into()
}
