//! One person at one instant, as rendered and annotated: identity, body and looks.
use super::appearance::Appearance;
use crate::geometry::Cylinder;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Person {
    /// Unique within a synthetic dataset, in order of appearance.
    pub id: i64,
    pub cylinder: Cylinder,
    pub appearance: Appearance,
}
