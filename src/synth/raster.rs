//! Filling convex polygons on the pixel grid: a pixel belongs to a polygon when its centre does.
use nalgebra::Point2;

/// The convex hull of `points`, counter-clockwise in image coordinates (Andrew's monotone chain).
pub fn convex_hull(points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    if sorted.len() < 3 {
        return sorted;
    }
    let cross = |o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull: Vec<Point2<f64>> = Vec::with_capacity(sorted.len() + 1);
    for pass in [
        &sorted[..],
        &sorted.iter().rev().copied().collect::<Vec<_>>()[..],
    ] {
        let start = hull.len();
        for p in pass {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(*p);
        }
        // The last point of each chain starts the other one.
        hull.pop();
    }
    hull
}

/// Calls `paint(column, row, across)` for every pixel of a `width` × `height` image whose
/// centre lies inside the convex polygon, where `across` in [0, 1] is the pixel's position
/// between the left and right edge of its row (for shading).
pub fn fill_convex(
    polygon: &[Point2<f64>],
    width: u32,
    height: u32,
    mut paint: impl FnMut(u32, u32, f32),
) {
    if polygon.len() < 3 {
        return;
    }
    let (ymin, ymax) = polygon
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    let first_row = (ymin - 0.5).ceil().max(0.0) as u32;
    let last_row = (ymax - 0.5).floor().min(height as f64 - 1.0);
    if last_row < 0.0 {
        return;
    }
    for row in first_row..=last_row as u32 {
        let yc = row as f64 + 0.5;
        let (mut left, mut right) = (f64::INFINITY, f64::NEG_INFINITY);
        for (i, a) in polygon.iter().enumerate() {
            let b = &polygon[(i + 1) % polygon.len()];
            if (a.y <= yc) == (b.y <= yc) {
                continue;
            }
            let x = a.x + (yc - a.y) / (b.y - a.y) * (b.x - a.x);
            left = left.min(x);
            right = right.max(x);
        }
        if left > right {
            continue;
        }
        let span = (right - left).max(1e-9);
        let first_col = (left - 0.5).ceil().max(0.0) as u32;
        let last_col = (right - 0.5).floor().min(width as f64 - 1.0);
        if last_col < 0.0 {
            continue;
        }
        for col in first_col..=last_col as u32 {
            let across = ((col as f64 + 0.5 - left) / span) as f32;
            paint(col, row, across);
        }
    }
}
