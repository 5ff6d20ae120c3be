//! Stage 7 — emission: [`crate::ir`] lowers each derived block to a language-neutral
//! straight-line program and [`crate::render`] prints it as Rust, C or Fortran. This module
//! keeps the paths the proc macro, the `ked` binary and the tests use for the Rust kernels.

pub use crate::ir::{blocks, param_ident, param_key, Block, OpCount};
pub use crate::render::rust::{block_fn, format_file, module_items, REGENERATE};
