//! With a queue of one and many concurrent clients, excess requests are refused at once with
//! 503 and Retry-After; none hangs, every accepted one is answered, refused ones change
//! nothing, and the server's memory stays bounded.
mod serve_support;

use serde_json::Value;
use serve_support::*;
use std::time::Duration;

const CLIENTS: usize = 12;
const TIMESTEPS: usize = 6;
const MAX_TRIES: usize = 2_000;

fn resident_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

#[test]
fn a_full_queue_answers_503_with_retry_after_and_every_accepted_request_is_answered() {
    flood(
        &[("queue_capacity", "1"), ("max_concurrent_decodes", "64")],
        "queue_full",
    );
}

#[test]
fn busy_decoders_answer_503_with_retry_after_and_every_accepted_request_is_answered() {
    flood(
        &[("queue_capacity", "64"), ("max_concurrent_decodes", "1")],
        "decoders_busy",
    );
}

/// Every client posts all its timesteps, retrying each 503 (which must be `refusal`).
fn flood(settings: &[(&str, &str)], refusal: &str) {
    let fixture = Fixture::new();
    let dataset = fixture.dataset();
    let mut settings = settings.to_vec();
    settings.push(("retry_after_s", "1"));
    let server = fixture.serve(&settings);
    let client = client();
    let url = server.url.clone();
    let sessions: Vec<String> = (0..CLIENTS)
        .map(|_| open_session(&client, &url, &inline_session(&dataset)))
        .collect();
    let frames: Vec<(u32, Parts)> = dataset.frames[..TIMESTEPS]
        .iter()
        .map(|f| (f.frame, frame_images(&dataset, f.frame)))
        .collect();
    let memory_before = resident_kib(server.pid());

    let refused: usize = std::thread::scope(|scope| {
        let workers: Vec<_> = sessions
            .iter()
            .map(|session| {
                let (client, url, frames) = (client.clone(), url.clone(), &frames);
                scope.spawn(move || {
                    let mut refused = 0;
                    for (frame, images) in frames {
                        let mut tries = 0;
                        loop {
                            tries += 1;
                            assert!(tries < MAX_TRIES, "timestep {frame} never got in");
                            let response = post_frame(
                                &client,
                                &url,
                                session,
                                form(&frame.to_string(), images),
                            );
                            let status = response.status().as_u16();
                            let retry_after = response
                                .headers()
                                .get("retry-after")
                                .map(|v| v.to_str().unwrap().to_owned());
                            let body: Value = response.json().unwrap();
                            match status {
                                200 => {
                                    assert_eq!(body["timestep"].as_u64(), Some(*frame as u64));
                                    break;
                                }
                                503 => {
                                    assert_eq!(error_of(&body).0, refusal);
                                    assert_eq!(retry_after.as_deref(), Some("1"));
                                    refused += 1;
                                    // The test retries sooner than Retry-After asks, to keep it short.
                                    std::thread::sleep(Duration::from_millis(5));
                                }
                                other => panic!("unexpected {other}: {body}"),
                            }
                        }
                    }
                    refused
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().unwrap()).sum()
    });

    assert!(
        refused > 0,
        "{CLIENTS} clients against a limit of one were never refused"
    );
    for session in &sessions {
        let (_, info) = get_json(&client, &format!("{url}/v1/sessions/{session}"));
        assert_eq!(
            info["frames_processed"].as_u64(),
            Some(TIMESTEPS as u64),
            "{info}"
        );
        assert_eq!(
            info["last_timestep"].as_u64(),
            Some(frames[TIMESTEPS - 1].0 as u64)
        );
    }
    let metrics = metrics_text(&client, &url);
    assert!(
        metrics.contains(&format!(
            "mcmot_rejected_requests_total{{reason=\"{refusal}\"}} {refused}"
        )),
        "{metrics}"
    );
    assert!(metrics.contains("mcmot_queue_depth 0"), "{metrics}");
    let growth_mib = resident_kib(server.pid()).saturating_sub(memory_before) / 1024;
    assert!(
        growth_mib < 512,
        "the server grew by {growth_mib} MiB under load"
    );
}
