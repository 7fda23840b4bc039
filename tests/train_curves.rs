//! The training-curves PNG is drawn from a run's log.jsonl.
use mcmot::train::curves::plot_curves;

#[test]
fn curves_are_drawn_from_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("log.jsonl");
    let mut lines: Vec<String> = (1..=40)
        .map(|s| {
            let loss = 10.0 / s as f64;
            format!(r#"{{"step": {s}, "losses": {{"loss": {loss}, "ce": {}, "l1": 0.5, "heatmap": 0.0, "offset": 0.2, "size": 0.1}}, "lr": {{}}}}"#, loss / 2.0)
        })
        .collect();
    lines.push(
        r#"{"validation": {"step": 20, "idf1": 0.4, "mota": -0.2, "det_thresh": 0.5}}"#.into(),
    );
    lines.push(
        r#"{"validation": {"step": 40, "idf1": 0.8, "mota": 0.6, "det_thresh": 0.5}}"#.into(),
    );
    std::fs::write(&log, lines.join("\n")).unwrap();
    let out = dir.path().join("curves.png");
    plot_curves(&log, &out).unwrap();
    let image = image::open(&out).unwrap().to_rgb8();
    assert_eq!(image.dimensions(), (1200, 450));
    let non_white = image.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(non_white > 2000, "the plot has lines on it");
    assert!(plot_curves(&dir.path().join("missing.jsonl"), &out).is_err());
}
