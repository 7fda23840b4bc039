//! OpenCV FileStorage calibration files as WILDTRACK and MultiviewX ship them (docs/design.md §6):
//! `opencv-matrix` nodes, and WILDTRACK's bare-text `<rvec>`/`<tvec>`.
use nalgebra::{Matrix3, Vector3};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
#[error("{}: field `{field}`: {problem}", file.display())]
pub struct CalibrationError {
    pub file: PathBuf,
    pub field: String,
    pub problem: String,
}

/// `camera_matrix` and `distortion_coefficients` of an intrinsic file.
#[derive(Debug, Clone, PartialEq)]
pub struct Intrinsics {
    pub k: Matrix3<f64>,
    pub distortion: [f64; 5],
}

/// `rvec` and `tvec` of an extrinsic file, in the file's own units.
#[derive(Debug, Clone, PartialEq)]
pub struct Extrinsics {
    pub rvec: Vector3<f64>,
    pub tvec: Vector3<f64>,
}

/// How `write_extrinsics` lays out rvec/tvec.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExtrinsicStyle {
    /// WILDTRACK: `<rvec>a b c</rvec>`.
    BareText,
    /// MultiviewX: `opencv-matrix` nodes.
    Matrix,
}

struct Document {
    file: PathBuf,
    text: String,
}

impl Document {
    fn read(file: &Path) -> Result<Self, CalibrationError> {
        let text = std::fs::read_to_string(file).map_err(|e| CalibrationError {
            file: file.to_path_buf(),
            field: "(file)".into(),
            problem: format!("cannot read: {e}"),
        })?;
        Ok(Self {
            file: file.to_path_buf(),
            text,
        })
    }

    fn error(&self, field: &str, problem: impl Into<String>) -> CalibrationError {
        CalibrationError {
            file: self.file.clone(),
            field: field.into(),
            problem: problem.into(),
        }
    }

    /// The numbers of node `field`, from its `<data>` child or its own text.
    fn numbers(&self, field: &str) -> Result<Vec<f64>, CalibrationError> {
        let doc = roxmltree::Document::parse(&self.text)
            .map_err(|e| self.error("(xml)", format!("malformed XML: {e}")))?;
        let node = doc
            .descendants()
            .find(|n| n.has_tag_name(field))
            .ok_or_else(|| self.error(field, "missing"))?;
        let data = node
            .children()
            .find(|n| n.has_tag_name("data"))
            .unwrap_or(node);
        let text: String = data
            .descendants()
            .filter(|n| n.is_text())
            .filter_map(|n| n.text())
            .collect::<Vec<_>>()
            .join(" ");
        text.split_whitespace()
            .map(|token| match token.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(self.error(field, format!("non-finite number `{token}`"))),
                Err(_) => Err(self.error(field, format!("not a number: `{token}`"))),
            })
            .collect()
    }

    fn exactly<const N: usize>(&self, field: &str) -> Result<[f64; N], CalibrationError> {
        let values = self.numbers(field)?;
        values.as_slice().try_into().map_err(|_| {
            self.error(
                field,
                format!("expected {N} numbers, found {}", values.len()),
            )
        })
    }
}

pub fn read_intrinsics(file: &Path) -> Result<Intrinsics, CalibrationError> {
    let doc = Document::read(file)?;
    let k = doc.exactly::<9>("camera_matrix")?;
    let coefficients = doc.numbers("distortion_coefficients")?;
    if !matches!(coefficients.len(), 4 | 5 | 8 | 12 | 14) {
        return Err(doc.error(
            "distortion_coefficients",
            format!(
                "expected 4, 5, 8, 12 or 14 numbers, found {}",
                coefficients.len()
            ),
        ));
    }
    if coefficients.len() > 5 && coefficients[5..].iter().any(|&c| c != 0.0) {
        return Err(doc.error(
            "distortion_coefficients",
            "only k1, k2, p1, p2, k3 are supported; the rational and prism terms must be zero",
        ));
    }
    let mut distortion = [0.0; 5];
    for (d, c) in distortion.iter_mut().zip(&coefficients) {
        *d = *c;
    }
    Ok(Intrinsics {
        k: Matrix3::from_row_slice(&k),
        distortion,
    })
}

pub fn read_extrinsics(file: &Path) -> Result<Extrinsics, CalibrationError> {
    let doc = Document::read(file)?;
    Ok(Extrinsics {
        rvec: Vector3::from(doc.exactly::<3>("rvec")?),
        tvec: Vector3::from(doc.exactly::<3>("tvec")?),
    })
}

fn write_file(file: &Path, body: &str) -> Result<(), CalibrationError> {
    let text = format!("<?xml version=\"1.0\"?>\n<opencv_storage>\n{body}</opencv_storage>\n");
    std::fs::write(file, text).map_err(|e| CalibrationError {
        file: file.to_path_buf(),
        field: "(file)".into(),
        problem: format!("cannot write: {e}"),
    })
}

/// Numbers with Rust's shortest round-trip formatting, so a written file reads back exactly.
fn matrix_node(name: &str, rows: usize, cols: usize, values: &[f64]) -> String {
    let mut node = format!(
        "<{name} type_id=\"opencv-matrix\">\n  <rows>{rows}</rows>\n  <cols>{cols}</cols>\n  <dt>d</dt>\n  <data>\n   "
    );
    for v in values {
        let _ = write!(node, " {v:?}");
    }
    let _ = writeln!(node, "</data></{name}>");
    node
}

pub fn write_intrinsics(file: &Path, intrinsics: &Intrinsics) -> Result<(), CalibrationError> {
    let k: Vec<f64> = intrinsics.k.transpose().iter().copied().collect();
    let body = matrix_node("camera_matrix", 3, 3, &k)
        + &matrix_node("distortion_coefficients", 1, 5, &intrinsics.distortion);
    write_file(file, &body)
}

pub fn write_extrinsics(
    file: &Path,
    extrinsics: &Extrinsics,
    style: ExtrinsicStyle,
) -> Result<(), CalibrationError> {
    let fields = [("rvec", &extrinsics.rvec), ("tvec", &extrinsics.tvec)];
    let body: String = fields
        .iter()
        .map(|(name, v)| match style {
            ExtrinsicStyle::BareText => format!("<{name}>{:?} {:?} {:?}</{name}>\n", v.x, v.y, v.z),
            ExtrinsicStyle::Matrix => matrix_node(name, 3, 1, v.as_slice()),
        })
        .collect();
    write_file(file, &body)
}
