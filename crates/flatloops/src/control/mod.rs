//! Controllers built on the successive-loops chain.

pub mod paper;

pub use paper::{PaperController, PaperReference};
