//! `uas-runtime`: what controllers synthesized by `uas-spec` need at run time.
//!
//! * [`Controller`]: the interface every generated machine implements, so runtime code can be
//!   generic over machines;
//! * [`InitViolation`] and [`AssumptionViolation`]: the environment broke an assumption, named
//!   by its label;
//! * [`Bounded`]: the type of a bounded-integer variable (`x: 0..=5`), whose constructor checks
//!   the range;
//! * [`table`]: the compact symbolic-strategy table and its evaluator, for strategies too large
//!   to enumerate;
//! * `gr1!` (feature `macros`, on by default): writes a typed controller from a GR(1)
//!   specification at compile time.
//!
//! The crate is `no_std`; the `std` feature (on by default) is for modules that need the
//! standard library.
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

#[cfg(feature = "std")]
extern crate std;

pub mod bounded;
pub mod controller;
pub mod table;

pub use bounded::{Bounded, OutOfRange};
pub use controller::{AssumptionViolation, Controller, InitViolation};

/// Synthesizes typed controllers from GR(1) specifications at compile time.
///
/// See the guide in `docs/macro.md` of the uas-spec repository. In short:
///
/// ```
/// uas_runtime::gr1! {
///     pub machine Echo {
///         env { a: bool }
///         sys { b: bool }
///         guarantee { always next(b) <-> next(a); }
///     }
/// }
/// use uas_runtime::Controller;
/// let mut m = Echo::new();
/// let out = m.start(&echo::Inputs { a: true }).unwrap();
/// assert!(out.b);
/// ```
#[cfg(feature = "macros")]
pub use uas_spec_macros::gr1;
