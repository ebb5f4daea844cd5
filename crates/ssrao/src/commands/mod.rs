//! The commands of `ssrao`, one file each: `render`, `ao` (another renderer's buffers),
//! `reference`, `eval` (with its sweep), `bench` and `bake`; `view` is `crate::view`. Each defines its
//! arguments over the shared groups of `crate::args` and runs over the shared input
//! (`crate::common`) and output (`crate::output`) modules.

pub mod ao;
pub mod bake;
pub mod bench;
pub mod eval;
pub mod reference;
pub mod render;
