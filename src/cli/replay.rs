//! `mcmot replay`: streams a dataset through a running `mcmot serve`, in a session opened with
//! the dataset's own calibration, and writes the answered tracks in the files `mcmot track`
//! writes, so `mcmot eval` scores the service end to end.
use crate::dataset::{Dataset, Split};
use crate::eval::dataset_eval::write_predictions;
use crate::serve::api::{CreateSession, FrameAnswer, SessionInfo};
use crate::track::records::bev_rows;
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use reqwest::blocking::{multipart, Client, Response};
use reqwest::StatusCode;
use std::path::PathBuf;
use std::time::Duration;

/// How often one timestep is retried while the server's queue is full.
const QUEUE_FULL_RETRIES: usize = 100;

#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// Base URL of the service, e.g. http://127.0.0.1:8080.
    #[arg(long)]
    pub server: String,
    /// Dataset root in the WILDTRACK layout.
    #[arg(long)]
    pub data: PathBuf,
    /// Scene config; defaults to the dataset's own scene.toml.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "test")]
    pub split: Split,
    /// Output directory.
    #[arg(long, default_value = "out/replay")]
    pub out: PathBuf,
}

pub fn run(args: ReplayArgs) -> Result<()> {
    let dataset = Dataset::open(&args.data, args.scene.as_deref())?;
    let frames = dataset.split(args.split);
    if frames.is_empty() {
        bail!(
            "dataset {}: the {:?} split has no frames",
            dataset.root.display(),
            args.split
        );
    }
    let base = args.server.trim_end_matches('/').to_owned();
    let client = Client::builder()
        .timeout(Duration::from_secs(600))
        .build()
        .context("cannot build the HTTP client")?;
    let request = CreateSession::inline(&dataset);
    let session: SessionInfo = expect_json(
        client
            .post(format!("{base}/v1/sessions"))
            .json(&request)
            .send(),
        "open a session",
    )?;
    let session_url = format!("{base}/v1/sessions/{}", session.session_id);
    let bar = ProgressBar::new(frames.len() as u64).with_style(
        ProgressStyle::with_template("replay {bar:40} {pos}/{len} frames {per_sec} eta {eta}")
            .expect("a valid template"),
    );
    let mut rows = Vec::new();
    for frame in frames {
        let answer = post_timestep(&client, &session_url, &dataset, frame.frame)?;
        let tracks: Vec<_> = answer.tracks.iter().map(|t| t.to_track()).collect();
        rows.extend(bev_rows(frame.frame, &tracks));
        bar.inc(1);
    }
    bar.finish_and_clear();
    client
        .delete(&session_url)
        .send()
        .context("cannot close the session")?;
    write_predictions(&args.out, &dataset, &rows)?;
    println!(
        "replayed {} frames through {base}: {} track rows -> {}",
        frames.len(),
        rows.len(),
        args.out.display()
    );
    Ok(())
}

/// One timestep with the dataset's frame number as `timestep`; waits out a full queue.
fn post_timestep(
    client: &Client,
    session_url: &str,
    dataset: &Dataset,
    frame: u32,
) -> Result<FrameAnswer> {
    let parts = (0..dataset.cameras.len())
        .map(|camera| {
            let path = dataset.image_path(frame, camera)?;
            let bytes =
                std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
            Ok((dataset.cameras[camera].name.clone(), path, bytes))
        })
        .collect::<Result<Vec<_>>>()?;
    for _ in 0..QUEUE_FULL_RETRIES {
        let mut form = multipart::Form::new().text("timestep", frame.to_string());
        for (camera, path, bytes) in &parts {
            let file_name = path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            form = form.part(
                camera.clone(),
                multipart::Part::bytes(bytes.clone()).file_name(file_name),
            );
        }
        let response = client
            .post(format!("{session_url}/frames"))
            .multipart(form)
            .send()
            .with_context(|| format!("frame {frame}: the server did not answer"))?;
        if response.status() == StatusCode::SERVICE_UNAVAILABLE {
            if let Some(seconds) = retry_after(&response) {
                std::thread::sleep(Duration::from_secs(seconds));
                continue;
            }
        }
        return expect_json(Ok(response), &format!("post frame {frame}"));
    }
    bail!("frame {frame}: the server's queue stayed full for {QUEUE_FULL_RETRIES} retries")
}

fn retry_after(response: &Response) -> Option<u64> {
    response
        .headers()
        .get(reqwest::header::RETRY_AFTER)?
        .to_str()
        .ok()?
        .parse()
        .ok()
}

fn expect_json<T: serde::de::DeserializeOwned>(
    response: reqwest::Result<Response>,
    what: &str,
) -> Result<T> {
    let response = response.with_context(|| format!("cannot {what}: the server did not answer"))?;
    let status = response.status();
    let text = response
        .text()
        .with_context(|| format!("cannot {what}: no answer body"))?;
    if !status.is_success() {
        bail!("cannot {what}: the server answered {status}: {text}");
    }
    serde_json::from_str(&text).with_context(|| format!("cannot {what}: unexpected answer {text}"))
}
