//! Where a command writes a new dataset: never over another one.
use anyhow::{bail, Context, Result};
use std::path::Path;

/// Fails, naming `--out`, if `out` exists and is not an empty directory: a new dataset never
/// mixes with the files of an old one.
pub fn ensure_empty_output(out: &Path) -> Result<()> {
    if out.exists() {
        let mut entries = std::fs::read_dir(out).with_context(|| {
            format!(
                "field `--out`: {} is not a readable directory",
                out.display()
            )
        })?;
        if entries.next().is_some() {
            bail!(
                "field `--out`: {} is not empty; choose a new directory",
                out.display()
            );
        }
    }
    Ok(())
}
