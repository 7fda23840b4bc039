//! py-motmetrics 1.4.0 semantics: its event accumulator, CLEAR and identity metrics.
pub mod accumulator;
pub mod clear;
pub mod identity;
