//! The training curves as a PNG (refreshed at every validation): the loss terms over steps on
//! the left, validation IDF1 and MOTA on the right.
use crate::viz::fonts::font_available;
use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use std::path::Path;

pub const CURVES_FILE: &str = "curves.png";
const LOSS_TERMS: [&str; 6] = ["loss", "ce", "l1", "heatmap", "offset", "size"];

struct Curves {
    losses: Vec<(&'static str, Vec<(f64, f64)>)>,
    idf1: Vec<(f64, f64)>,
    mota: Vec<(f64, f64)>,
}

fn read_log(log: &Path) -> Result<Curves> {
    let text =
        std::fs::read_to_string(log).with_context(|| format!("cannot read {}", log.display()))?;
    let mut curves = Curves {
        losses: LOSS_TERMS.iter().map(|t| (*t, Vec::new())).collect(),
        idf1: vec![],
        mota: vec![],
    };
    for line in text.lines() {
        let Ok(record) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        if let Some(v) = record.get("validation") {
            let step = v["step"].as_f64().unwrap_or_default();
            curves
                .idf1
                .push((step, v["idf1"].as_f64().unwrap_or_default()));
            curves
                .mota
                .push((step, v["mota"].as_f64().unwrap_or_default()));
        } else if let (Some(step), Some(losses)) = (record["step"].as_f64(), record.get("losses")) {
            for (term, points) in &mut curves.losses {
                if let Some(value) = losses[*term].as_f64().filter(|v| *v > 0.0) {
                    points.push((step, value));
                }
            }
        }
    }
    Ok(curves)
}

/// A chart area with room for axis labels and a caption only when text can be drawn.
fn panel<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    y_label_width: u32,
    text: bool,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(12)
        .x_label_area_size(if text { 30 } else { 0 })
        .y_label_area_size(if text { y_label_width } else { 0 });
    if text {
        builder.caption(caption, ("sans-serif", 18));
    }
    builder
}

/// The series labels in a framed box.
fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
}

/// Draws `log.jsonl` of a run as `out` (PNG).
pub fn plot_curves(log: &Path, out: &Path) -> Result<()> {
    let curves = read_log(log)?;
    let text = font_available();
    let root = BitMapBackend::new(out, (1200, 450)).into_drawing_area();
    let plot_error = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", out.display());
    root.fill(&WHITE).map_err(|e| plot_error(&e))?;
    let (left, right) = root.split_horizontally(700);
    let max_step = curves.losses[0].1.last().map_or(1.0, |p| p.0).max(1.0);
    let all = curves
        .losses
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.1));
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let (lo, hi) = if lo.is_finite() {
        (lo * 0.8, hi * 1.25)
    } else {
        (0.01, 1.0)
    };

    let mut chart = panel(&left, "training losses", 50, text)
        .build_cartesian_2d(0.0..max_step, (lo..hi).log_scale())
        .map_err(|e| plot_error(&e))?;
    let mut mesh = chart.configure_mesh();
    if !text {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.x_desc("step").draw().map_err(|e| plot_error(&e))?;
    for (index, (term, points)) in curves.losses.iter().enumerate() {
        let colour = Palette99::pick(index).to_rgba();
        let series = chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                colour.stroke_width(2),
            ))
            .map_err(|e| plot_error(&e))?;
        if text {
            series
                .label(*term)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
        }
    }
    if text {
        draw_legend(&mut chart).map_err(|e| plot_error(&e))?;
    }

    let min_y = curves
        .mota
        .iter()
        .map(|p| p.1)
        .fold(0.0f64, f64::min)
        .max(-1.0);
    let mut chart = panel(&right, "validation (BEV, 1 m)", 40, text)
        .build_cartesian_2d(0.0..max_step, min_y..1.0)
        .map_err(|e| plot_error(&e))?;
    let mut mesh = chart.configure_mesh();
    if !text {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.x_desc("step").draw().map_err(|e| plot_error(&e))?;
    for (name, points, colour) in [("IDF1", &curves.idf1, BLUE), ("MOTA", &curves.mota, RED)] {
        let series = chart
            .draw_series(
                LineSeries::new(points.iter().copied(), colour.stroke_width(2)).point_size(4),
            )
            .map_err(|e| plot_error(&e))?;
        if text {
            series
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
        }
    }
    if text {
        draw_legend(&mut chart).map_err(|e| plot_error(&e))?;
    }
    root.present().map_err(|e| plot_error(&e))?;
    Ok(())
}
