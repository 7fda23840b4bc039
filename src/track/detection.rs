//! What SORT takes from one timestep: a person the model found, wherever it came from (an
//! object query, or a peak of the BEV heatmap), unlike a decoder's `QueryOutput`, which also
//! carries the embedding its track query feeds back.
use super::Embedding;
use crate::appearance::Look;
use crate::geometry::Cylinder;

#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// p(person).
    pub score: f64,
    pub cylinder: Cylinder,
    /// The person's colours in the images, when a camera shows them (`sort-heatmap` only).
    pub look: Option<Look>,
    /// Where the motion head says the person was at the session's previous step, world
    /// (x, y) in metres (`sort-heatmap` with a model that has association heads).
    pub previous: Option<[f64; 2]>,
    /// The re-identification head's embedding at the person's position (likewise).
    pub embedding: Option<Embedding>,
}
