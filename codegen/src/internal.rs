//! The stages of the pipeline behind the public API ([`crate::Builder`],
//! [`crate::generate`], [`crate::model::check`], [`crate::Derived`]): the expression graph,
//! the derivation, common-subexpression elimination, emission, output tables, run-time
//! parameters and the inspection report.
//!
//! Public for kanegen's own CLI (the interpreter of model files given by path, `inspect`,
//! `validate`) and for the tests that check a stage against independent evidence. **No
//! stability promise**: a crate that generates its models needs only the public API above.
//!
//! Each stage imports only earlier stages and leaf helpers:
//! [`expr`] → [`kane`] → [`optimize`] → [`tables`] / [`params`] → [`emit`] → [`inspect`], with
//! [`tokens`] the leaf helpers of emission.

pub mod emit;
pub mod expr;
pub mod inspect;
pub mod kane;
pub mod optimize;
pub mod params;
pub mod tables;
pub mod tokens;
