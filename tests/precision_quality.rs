//! bf16 tracks as well as fp32: the bundled model and its stored tracker on a held-out
//! rendered sequence score within half a point of IDF1 and MOTA in either precision. (Where
//! the CPU has no bf16 units libtorch emulates them: slower, the same arithmetic.)
mod common;

use mcmot::bench::precision_quality::compare;
use mcmot::dataset::Dataset;

#[test]
fn bf16_tracking_is_within_half_a_point_of_fp32() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let output = common::mcmot(&[
        "synth",
        "--scene",
        "configs/scenes/wildtrack.toml",
        "--out",
        data.to_str().unwrap(),
        "--frames",
        "12",
        "--people",
        "10",
        "--seed",
        "9101",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let dataset = Dataset::open(&data, None).unwrap();
    let model = common::repo().join("models/default.safetensors");
    let quality = compare(&model, &dataset).unwrap();
    assert!(
        quality.idf1_fp32 > 0.5,
        "the model tracks at all: {quality:?}"
    );
    eprintln!("fp32 vs bf16: {quality:?}");
    let (idf1, mota) = quality.points_lost();
    assert!(
        idf1.abs() <= 0.5,
        "IDF1: bf16 loses {idf1:.2} points ({quality:?})"
    );
    assert!(
        mota.abs() <= 0.5,
        "MOTA: bf16 loses {mota:.2} points ({quality:?})"
    );
}
