//! The output schema: the files a results folder holds, the columns of its
//! time series, the Lyapunov verdict rule and the atomic writer. The writers
//! of this crate and the `flatloops-report` reader both use it, so the names
//! are written once. The format is documented in `docs/outputs.md`.
//!
//! ```
//! use flatloops_experiments::schema::{columns, files};
//! let dir = std::path::Path::new("out");
//! assert_eq!(files::flight_csv(dir, "test1"), dir.join("flights").join("test1.csv"));
//! assert_eq!(columns::STATE[0], "x1");
//! assert_eq!(columns::REFERENCE[11], "x12_ref");
//! ```

pub mod atomic;
pub mod columns;
pub mod files;
pub mod number;
pub mod verdict;

pub use atomic::write_atomic;
