//! The ground area people walk in: the bounds of a scene's config, of the model's normalized
//! x and y, of its BEV grid, and of the tracker's edge margin.
use serde::{Deserialize, Serialize};

/// An axis-aligned rectangle on the ground, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Area {
    pub xmin: f64,
    pub xmax: f64,
    pub ymin: f64,
    pub ymax: f64,
}

impl Area {
    pub const fn new(xmin: f64, xmax: f64, ymin: f64, ymax: f64) -> Self {
        Self {
            xmin,
            xmax,
            ymin,
            ymax,
        }
    }

    pub fn width(&self) -> f64 {
        self.xmax - self.xmin
    }

    pub fn depth(&self) -> f64 {
        self.ymax - self.ymin
    }

    pub fn contains(&self, x: f64, y: f64) -> bool {
        (self.xmin..=self.xmax).contains(&x) && (self.ymin..=self.ymax).contains(&y)
    }

    /// Whether every bound is finite and the area is not empty.
    pub fn is_valid(&self) -> bool {
        self.bounds().iter().all(|v| v.is_finite())
            && self.xmin < self.xmax
            && self.ymin < self.ymax
    }

    /// How far `(x, y)` lies inside, metres (negative outside).
    pub fn inside_by(&self, x: f64, y: f64) -> f64 {
        (x - self.xmin)
            .min(self.xmax - x)
            .min(y - self.ymin)
            .min(self.ymax - y)
    }

    /// `[xmin, xmax, ymin, ymax]`.
    pub fn bounds(&self) -> [f64; 4] {
        [self.xmin, self.xmax, self.ymin, self.ymax]
    }
}
