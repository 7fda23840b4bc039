//! A value per BEV cell, read at ground points: what SORT knows of a timestep beyond its
//! detections. The heatmap (p(person)): a track the peaks left unmatched may still stand on
//! heat, since two people closer than the peaks' 3×3 suppression (1 m on a 0.5 m grid) give
//! one peak. The cells a camera the timestep lacks would see: there the BEV mean is over
//! fewer views, and fewer views leave more ghosts.
use crate::model::bev::BevGrid;
use anyhow::{ensure, Result};
use tch::{Kind, Tensor};

#[derive(Debug, Clone, PartialEq)]
pub struct GroundMap {
    xmin: f64,
    ymin: f64,
    cell_size: f64,
    rows: usize,
    columns: usize,
    /// Row-major values, `rows × columns`.
    values: Vec<f32>,
}

impl GroundMap {
    /// `values` row-major over `grid`'s cells.
    pub fn new(grid: &BevGrid, values: Vec<f32>) -> Result<Self> {
        let (rows, columns) = (grid.rows as usize, grid.columns as usize);
        ensure!(
            values.len() == rows * columns,
            "a ground map of {} cells for a grid of {rows} × {columns}",
            values.len()
        );
        Ok(Self {
            xmin: grid.area.xmin,
            ymin: grid.area.ymin,
            cell_size: grid.cell_size,
            rows,
            columns,
            values,
        })
    }

    /// A map [rows, columns] over `grid`.
    pub fn from_tensor(grid: &BevGrid, values: &Tensor) -> Result<Self> {
        let flat = values.detach().to_kind(Kind::Float).flatten(0, -1);
        Self::new(grid, Vec::try_from(flat)?)
    }

    /// The dense head's heatmap logits [rows, columns] over `grid`, as probabilities.
    pub fn from_logits(grid: &BevGrid, logits: &Tensor) -> Result<Self> {
        Self::from_tensor(grid, &logits.detach().to_kind(Kind::Float).sigmoid())
    }

    /// The value of the cell that holds world point (x, y); 0 off the grid.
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

/// A timestep's maps, as SORT reads them (either may be absent).
#[derive(Debug, Clone, Copy, Default)]
pub struct GroundMaps<'a> {
    /// The heatmap's probabilities, for `coast_support`.
    pub heat: Option<&'a GroundMap>,
    /// 1 where a camera the timestep lacks would see, for `absent_view_thresh`.
    pub absent_views: Option<&'a GroundMap>,
}

impl GroundMaps<'_> {
    /// Whether ground point (x, y) lies where a camera the timestep lacks would see.
    pub fn absent_view(&self, x: f64, y: f64) -> bool {
        self.absent_views.is_some_and(|map| map.at(x, y) > 0.0)
    }
}
