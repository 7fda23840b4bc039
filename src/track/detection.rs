//! What SORT takes from one timestep: a person the model found, wherever it came from (an
//! object query, or a peak of the BEV heatmap), unlike a decoder's `QueryOutput`, which also
//! carries the embedding its track query feeds back.
use crate::appearance::Look;
use crate::geometry::Cylinder;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// p(person).
    pub score: f64,
    pub cylinder: Cylinder,
    /// The person's colours in the images, when a camera shows them (`sort-heatmap` only).
    pub look: Option<Look>,
}
