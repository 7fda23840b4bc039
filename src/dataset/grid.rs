//! The positionID grid of the WILDTRACK format: gx = id % W, gy = id / W (docs/design.md §6).
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// Cells along x (W).
    pub width: u32,
    /// Cells along y.
    pub height: u32,
    /// Cell size, metres.
    pub cell: f64,
    /// World position of cell (0, 0), metres.
    pub origin: [f64; 2],
}

impl Grid {
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            bail!("field `grid`: width and height must be positive");
        }
        let cell_ok = self.cell.is_finite() && self.cell > 0.0;
        if !cell_ok || !self.origin.iter().all(|v| v.is_finite()) {
            bail!("field `grid`: cell must be positive and origin finite");
        }
        Ok(())
    }

    /// Ground position of a positionID; `None` outside the grid.
    pub fn to_world(&self, position_id: i64) -> Option<(f64, f64)> {
        let cells = self.width as i64 * self.height as i64;
        if !(0..cells).contains(&position_id) {
            return None;
        }
        let gx = position_id % self.width as i64;
        let gy = position_id / self.width as i64;
        Some((
            self.origin[0] + gx as f64 * self.cell,
            self.origin[1] + gy as f64 * self.cell,
        ))
    }

    /// The positionID of the cell nearest a ground position; `None` outside the grid.
    pub fn to_position_id(&self, x: f64, y: f64) -> Option<i64> {
        let gx = ((x - self.origin[0]) / self.cell).round();
        let gy = ((y - self.origin[1]) / self.cell).round();
        let inside =
            (0.0..self.width as f64).contains(&gx) && (0.0..self.height as f64).contains(&gy);
        inside.then(|| gy as i64 * self.width as i64 + gx as i64)
    }
}
