//! `--frame-seconds`, shared by `track`, `replay` and `tune`: the capture time of a dataset frame is
//! its number times this, so a split with frames left out steps the tracker by the true
//! interval (design §9), as a client that posts at a lower rate with timestamps does.
use clap::Args;

#[derive(Args, Debug, Clone, Default)]
pub struct FrameSecondsArgs {
    /// Step the tracker by each frame's capture time, its frame number times this many
    /// seconds (WILDTRACK and `mcmot synth`: 0.1, their frames count a 10 fps video).
    /// Without it every frame is one step of the tracker's `dt`.
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds)]
    pub frame_seconds: Option<f64>,
}

fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(seconds) if seconds.is_finite() && seconds > 0.0 => Ok(seconds),
        _ => Err(format!("`{text}` is not a positive number of seconds")),
    }
}
