//! What a training command shows and keeps of its steps: a progress bar, and one JSON line a
//! step in the run directory, so a run can be plotted or compared after it ends.
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// "`what` [bar] pos/len `unit` rate eta message", or a hidden bar without `show`.
pub fn progress_bar(show: bool, length: u64, what: &str, unit: &str) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    ProgressBar::new(length).with_style(
        ProgressStyle::with_template(&format!(
            "{what} {{bar:40}} {{pos}}/{{len}} {unit} {{per_sec}} eta {{eta}} {{msg}}"
        ))
        .expect("a valid template"),
    )
}

/// A JSON-lines file of step records.
pub struct StepLog {
    file: std::fs::File,
}

impl StepLog {
    pub fn create(path: &Path) -> Result<Self> {
        let file = std::fs::File::create(path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        Ok(Self { file })
    }

    pub fn write(&mut self, record: &impl Serialize) -> Result<()> {
        writeln!(self.file, "{}", serde_json::to_string(record)?)?;
        Ok(())
    }
}

/// The last `count` steps of a run, and the mean of one number over them, for the summary
/// a training command prints.
pub struct Tail<'a, T>(&'a [T]);

impl<'a, T> Tail<'a, T> {
    pub fn of(steps: &'a [T], count: usize) -> Self {
        Self(&steps[steps.len().saturating_sub(count)..])
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn mean(&self, value: impl Fn(&T) -> f64) -> f64 {
        self.0.iter().map(value).sum::<f64>() / self.0.len().max(1) as f64
    }
}
