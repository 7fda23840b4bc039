//! A bird's-eye view of whole sequences as a PNG: every ground-truth person's path above every
//! track's path, over the scene's ground area, one stable colour per id. World y runs along
//! the picture and x across it, since sites are usually longer than wide.
use super::fonts::font_available;
use super::palette::id_colour;
use crate::dataset::Area;
use anyhow::{anyhow, Result};
use plotters::prelude::*;
use std::path::Path;

const WIDTH: u32 = 1400;
const MARGIN: u32 = 12;
const LABEL_AREA: u32 = 36;
const CAPTION_HEIGHT: u32 = 30;

/// One id's foot points in frame order, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub id: i64,
    pub points: Vec<(f64, f64)>,
}

/// Draws `panels` (a caption and its trajectories each) stacked, to `out`.
pub fn plot_bev(area: &Area, panels: &[(String, Vec<Trajectory>)], out: &Path) -> Result<()> {
    let text = font_available();
    let plot_width = WIDTH - 2 * MARGIN - if text { LABEL_AREA } else { 0 };
    let plot_height = (f64::from(plot_width) * area.width() / area.depth()).ceil() as u32;
    let panel_height =
        plot_height + 2 * MARGIN + if text { LABEL_AREA + CAPTION_HEIGHT } else { 0 };
    let root = BitMapBackend::new(out, (WIDTH, panel_height * panels.len().max(1) as u32))
        .into_drawing_area();
    let plot_error = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", out.display());
    root.fill(&WHITE).map_err(|e| plot_error(&e))?;
    for (area_of_panel, (caption, trajectories)) in root
        .split_evenly((panels.len().max(1), 1))
        .iter()
        .zip(panels)
    {
        let mut builder = ChartBuilder::on(area_of_panel);
        builder.margin(MARGIN);
        if text {
            builder
                .caption(caption, ("sans-serif", 20))
                .x_label_area_size(LABEL_AREA)
                .y_label_area_size(LABEL_AREA);
        }
        let mut chart = builder
            .build_cartesian_2d(area.ymin..area.ymax, area.xmin..area.xmax)
            .map_err(|e| plot_error(&e))?;
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc("y (m)").y_desc("x (m)");
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw().map_err(|e| plot_error(&e))?;
        for trajectory in trajectories {
            let image::Rgb([r, g, b]) = id_colour(trajectory.id);
            let colour = RGBColor(r, g, b);
            // (x, y) on the ground is drawn at (y, x).
            let points = trajectory.points.iter().map(|&(x, y)| (y, x));
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(|e| plot_error(&e))?;
            if let Some(&(x, y)) = trajectory.points.first() {
                chart
                    .draw_series(std::iter::once(Circle::new((y, x), 3, colour.filled())))
                    .map_err(|e| plot_error(&e))?;
                if text {
                    chart
                        .draw_series(std::iter::once(Text::new(
                            trajectory.id.to_string(),
                            (y, x),
                            ("sans-serif", 13).into_font().color(&BLACK),
                        )))
                        .map_err(|e| plot_error(&e))?;
                }
            }
        }
    }
    root.present().map_err(|e| plot_error(&e))?;
    Ok(())
}
