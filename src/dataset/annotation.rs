//! `annotations_positions/{frame}.json`: `[{personID, positionID, views: [{viewNum, xmin,
//! ymin, xmax, ymax}]}]`, where a view with all four at -1 is not visible (docs/design.md §6).
use crate::geometry::BBox;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPerson {
    #[serde(rename = "personID")]
    person_id: i64,
    #[serde(rename = "positionID")]
    position_id: i64,
    views: Vec<RawView>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawView {
    #[serde(rename = "viewNum")]
    view_num: usize,
    xmin: f64,
    ymin: f64,
    xmax: f64,
    ymax: f64,
}

/// One person at one timestep.
#[derive(Debug, Clone, PartialEq)]
pub struct PersonAnnotation {
    pub person_id: i64,
    pub position_id: i64,
    /// Per camera, in scene order: the box clamped to the image, or `None` where not visible.
    pub views: Vec<Option<BBox>>,
}

/// Everyone annotated at one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameAnnotation {
    /// The dataset's own frame number, as in the file name.
    pub frame: u32,
    pub persons: Vec<PersonAnnotation>,
}

/// Reads one annotation file for `num_cameras` cameras of `width` × `height` images.
pub fn read_annotation(
    file: &Path,
    num_cameras: usize,
    width: u32,
    height: u32,
) -> Result<Vec<PersonAnnotation>> {
    let context = || format!("annotation file {}", file.display());
    let text = std::fs::read_to_string(file).with_context(context)?;
    let raw: Vec<RawPerson> = serde_json::from_str(&text).with_context(context)?;
    let mut persons: Vec<PersonAnnotation> = Vec::with_capacity(raw.len());
    for (index, person) in raw.into_iter().enumerate() {
        if persons.iter().any(|p| p.person_id == person.person_id) {
            bail!(
                "{}: entry {index}: field `personID`: id {} appears twice",
                context(),
                person.person_id
            );
        }
        let mut views = vec![None; num_cameras];
        for view in &person.views {
            let slot = views.get_mut(view.view_num).with_context(|| {
                format!(
                    "{}: entry {index}: field `viewNum`: {} but the scene has {num_cameras} cameras",
                    context(),
                    view.view_num
                )
            })?;
            let values = [view.xmin, view.ymin, view.xmax, view.ymax];
            if !values.iter().all(|v| v.is_finite()) {
                bail!(
                    "{}: entry {index}: field `views`: non-finite box",
                    context()
                );
            }
            if values.iter().all(|&v| v == -1.0) {
                continue;
            }
            let clamped = BBox {
                x1: view.xmin,
                y1: view.ymin,
                x2: view.xmax,
                y2: view.ymax,
            }
            .clipped(width, height);
            *slot = (clamped.area() > 0.0).then_some(clamped);
        }
        persons.push(PersonAnnotation {
            person_id: person.person_id,
            position_id: person.position_id,
            views,
        });
    }
    Ok(persons)
}

/// Writes one annotation file; boxes are rounded to whole pixels as the real datasets have them.
pub fn write_annotation(file: &Path, persons: &[PersonAnnotation]) -> Result<()> {
    let raw: Vec<RawPerson> = persons
        .iter()
        .map(|p| RawPerson {
            person_id: p.person_id,
            position_id: p.position_id,
            views: p
                .views
                .iter()
                .enumerate()
                .map(|(view_num, b)| {
                    let [xmin, ymin, xmax, ymax] = match b {
                        Some(b) => b.as_array().map(f64::round),
                        None => [-1.0; 4],
                    };
                    RawView {
                        view_num,
                        xmin,
                        ymin,
                        xmax,
                        ymax,
                    }
                })
                .collect(),
        })
        .collect();
    let text = serde_json::to_string_pretty(&raw)?;
    std::fs::write(file, text).with_context(|| format!("cannot write {}", file.display()))
}
