//! One timestep's BEV heatmap as SORT reads it: p(person) at a ground point. A track the
//! peaks left unmatched may still stand on heat: two people closer than the peaks' 3×3
//! suppression (1 m on a 0.5 m grid) give one peak, and the second is there all the same.
use crate::model::bev::BevGrid;
use anyhow::{ensure, Result};
use tch::{Kind, Tensor};

#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    xmin: f64,
    ymin: f64,
    cell_size: f64,
    rows: usize,
    columns: usize,
    /// Row-major probabilities, `rows × columns`.
    values: Vec<f32>,
}

impl HeatMap {
    /// `probabilities` row-major over `grid`'s cells.
    pub fn new(grid: &BevGrid, probabilities: Vec<f32>) -> Result<Self> {
        let (rows, columns) = (grid.rows as usize, grid.columns as usize);
        ensure!(
            probabilities.len() == rows * columns,
            "a heatmap of {} cells for a grid of {rows} × {columns}",
            probabilities.len()
        );
        Ok(Self {
            xmin: grid.area.xmin,
            ymin: grid.area.ymin,
            cell_size: grid.cell_size,
            rows,
            columns,
            values: probabilities,
        })
    }

    /// The dense head's heatmap logits [rows, columns] over `grid`.
    pub fn from_logits(grid: &BevGrid, logits: &Tensor) -> Result<Self> {
        let probabilities = logits
            .detach()
            .to_kind(Kind::Float)
            .sigmoid()
            .flatten(0, -1);
        Self::new(grid, Vec::try_from(probabilities)?)
    }

    /// The probability of the cell that holds world point (x, y); 0 off the grid.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let column = ((x - self.xmin) / self.cell_size).floor();
        let row = ((y - self.ymin) / self.cell_size).floor();
        let inside = |i: f64, n: usize| i >= 0.0 && i < n as f64;
        if !(inside(column, self.columns) && inside(row, self.rows)) {
            return 0.0;
        }
        f64::from(self.values[row as usize * self.columns + column as usize])
    }
}
