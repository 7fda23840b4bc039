//! The robustness suite's quality beside the bench's speed: the `suite.json` files that
//! `scripts/eval_suite.sh` wrote for the teacher and for the student, one per seed set, read
//! and compared row by row (BEV IDF1 at 1 m). The suite itself takes 10–20 minutes a seed set,
//! so the bench reads its results rather than running it.
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One scenario's row as the suite wrote it: what was rendered, and its score.
#[derive(Debug, Clone, PartialEq)]
struct SuiteRow {
    synth_seed: u64,
    perturb_seed: Option<u64>,
    frames: u64,
    idf1: f64,
}

/// One checkpoint's suite on one seed set.
#[derive(Debug, Clone, Serialize)]
pub struct SuiteMean {
    pub suite: String,
    /// Rows scored (`"status": "ok"`).
    pub rows: usize,
    /// The mean of their BEV IDF1 at 1 m.
    pub mean_idf1: f64,
}

/// The row the student loses most on.
#[derive(Debug, Clone, Serialize)]
pub struct RowDrop {
    pub key: String,
    /// Teacher minus student, IDF1 points (percent).
    pub points: f64,
}

/// One seed set: the teacher's suite, and the student's on the same renders.
#[derive(Debug, Clone, Serialize)]
pub struct SuiteSet {
    pub teacher: SuiteMean,
    pub student: Option<SuiteMean>,
    /// Teacher's mean minus the student's, IDF1 points.
    pub mean_drop_points: Option<f64>,
    pub worst_row: Option<RowDrop>,
}

impl SuiteSet {
    /// The human-readable row: its label and value.
    pub fn describe(&self) -> (String, String) {
        let label = format!("suite mean IDF1 (BEV 1 m), {}", self.teacher.suite);
        let teacher = format!(
            "{:.2} over {} rows",
            100.0 * self.teacher.mean_idf1,
            self.teacher.rows
        );
        let value = match (&self.student, self.mean_drop_points, &self.worst_row) {
            (Some(student), Some(drop), Some(worst)) => format!(
                "{teacher}; student {:.2}, {drop:.2} points under; worst row {}, {:.1} under",
                100.0 * student.mean_idf1,
                worst.key,
                worst.points
            ),
            _ => teacher,
        };
        (label, value)
    }
}

/// Pairs `teacher[i]` with `student[i]` (the same seed set); `student` may be empty.
pub fn compare(teacher: &[PathBuf], student: &[PathBuf]) -> Result<Vec<SuiteSet>> {
    if !student.is_empty() && student.len() != teacher.len() {
        bail!(
            "field `--student-suite`: {} given against {} `--suite`; give one per seed set, in \
             the same order",
            student.len(),
            teacher.len()
        );
    }
    teacher
        .iter()
        .enumerate()
        .map(|(i, path)| {
            let teacher_rows = read_rows(path, "--suite")?;
            let teacher = mean(path, &teacher_rows);
            let Some(student_path) = student.get(i) else {
                return Ok(SuiteSet {
                    teacher,
                    student: None,
                    mean_drop_points: None,
                    worst_row: None,
                });
            };
            let student_rows = read_rows(student_path, "--student-suite")?;
            let worst = worst_row(path, &teacher_rows, student_path, &student_rows)?;
            let student = mean(student_path, &student_rows);
            Ok(SuiteSet {
                mean_drop_points: Some(100.0 * (teacher.mean_idf1 - student.mean_idf1)),
                teacher,
                student: Some(student),
                worst_row: Some(worst),
            })
        })
        .collect()
}

/// The largest drop over the rows, once both suites are known to score the same renders.
fn worst_row(
    teacher_path: &Path,
    teacher: &BTreeMap<String, SuiteRow>,
    student_path: &Path,
    student: &BTreeMap<String, SuiteRow>,
) -> Result<RowDrop> {
    let mut worst: Option<RowDrop> = None;
    for (key, row) in teacher {
        let Some(other) = student.get(key) else {
            bail!(
                "field `--student-suite`: {} has no scored row `{key}`, which {} has",
                student_path.display(),
                teacher_path.display()
            );
        };
        if (other.synth_seed, other.perturb_seed, other.frames)
            != (row.synth_seed, row.perturb_seed, row.frames)
        {
            bail!(
                "field `--student-suite`: row `{key}` of {} rendered seed {} / {:?}, {} frames; \
                 {} rendered seed {} / {:?}, {} frames: compare suites of one seed set",
                student_path.display(),
                other.synth_seed,
                other.perturb_seed,
                other.frames,
                teacher_path.display(),
                row.synth_seed,
                row.perturb_seed,
                row.frames
            );
        }
        let points = 100.0 * (row.idf1 - other.idf1);
        if worst.as_ref().is_none_or(|w| points > w.points) {
            worst = Some(RowDrop {
                key: key.clone(),
                points,
            });
        }
    }
    if let Some(key) = student.keys().find(|key| !teacher.contains_key(*key)) {
        bail!(
            "field `--student-suite`: {} has a scored row `{key}` that {} lacks",
            student_path.display(),
            teacher_path.display()
        );
    }
    worst.with_context(|| format!("field `--suite`: {} has no rows", teacher_path.display()))
}

fn mean(path: &Path, rows: &BTreeMap<String, SuiteRow>) -> SuiteMean {
    SuiteMean {
        suite: path.display().to_string(),
        rows: rows.len(),
        mean_idf1: rows.values().map(|row| row.idf1).sum::<f64>() / rows.len() as f64,
    }
}

/// The scored rows of one `suite.json`, by scenario key.
fn read_rows(path: &Path, field: &str) -> Result<BTreeMap<String, SuiteRow>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("field `{field}`: cannot read {}", path.display()))?;
    let suite: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("field `{field}`: {} is not JSON", path.display()))?;
    let scenarios = suite["scenarios"].as_array().with_context(|| {
        format!(
            "field `{field}`: {} has no `scenarios` list (scripts/eval_suite.sh writes OUT/suite.json)",
            path.display()
        )
    })?;
    let mut rows = BTreeMap::new();
    for (i, scenario) in scenarios.iter().enumerate() {
        if scenario["status"] != "ok" {
            continue;
        }
        let number = |name: &str, value: &serde_json::Value| {
            value.as_f64().with_context(|| {
                format!(
                    "field `{field}`: {} scenario {i}: `{name}` is missing or not a number",
                    path.display()
                )
            })
        };
        let key = scenario["key"].as_str().with_context(|| {
            format!(
                "field `{field}`: {} scenario {i}: `key` is missing",
                path.display()
            )
        })?;
        let idf1 = number("bev.1.0.idf1", &scenario["bev"]["1.0"]["idf1"])?;
        if !(0.0..=1.0).contains(&idf1) {
            bail!(
                "field `{field}`: {} scenario `{key}`: IDF1 {idf1} is outside [0, 1]",
                path.display()
            );
        }
        let row = SuiteRow {
            synth_seed: number("synth_seed", &scenario["synth_seed"])? as u64,
            perturb_seed: scenario["perturb_seed"].as_u64(),
            frames: number("frames", &scenario["frames"])? as u64,
            idf1,
        };
        if rows.insert(key.to_string(), row).is_some() {
            bail!(
                "field `{field}`: {} has scenario `{key}` twice",
                path.display()
            );
        }
    }
    if rows.is_empty() {
        bail!("field `{field}`: {} has no scored scenario", path.display());
    }
    Ok(rows)
}

/// The mean of the seed sets' means; `None` where there are none or one is missing.
pub fn mean_over<'a>(means: impl Iterator<Item = Option<&'a SuiteMean>>) -> Option<f64> {
    let means = means
        .map(|mean| mean.map(|m| m.mean_idf1))
        .collect::<Option<Vec<_>>>()?;
    (!means.is_empty()).then(|| means.iter().sum::<f64>() / means.len() as f64)
}
