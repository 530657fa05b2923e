//! Choosing the output directory of a run.

use std::path::{Path, PathBuf};

/// `runs/<stem>-NNN`, the first that does not exist yet.
pub fn fresh(base: &Path, stem: &str) -> PathBuf {
    (1..)
        .map(|k| base.join(format!("{stem}-{k:03}")))
        .find(|p| !p.exists())
        .expect("some name is free")
}
