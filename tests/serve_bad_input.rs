//! Bad input of every kind gets its documented 4xx in the one JSON error shape, and leaves the
//! session it was aimed at exactly as it was: `GET /tracks` and `GET /v1/sessions/{id}` read
//! the same before and after every case. Every case runs; the failures are reported together.
mod serve_support;

use image::{ImageFormat, RgbImage};
use reqwest::blocking::{multipart, Client, RequestBuilder, Response};
use serde_json::{json, Value};
use serve_support::spec::Spec;
use serve_support::*;
use std::panic::{catch_unwind, AssertUnwindSafe};

const BODY_LIMIT: usize = 200_000;
const MAX_SESSIONS: usize = 3;

/// An operation of api/openapi.yaml: (method, path template).
type Operation = (&'static str, &'static str);
/// The answer a case must get: (status, error code, error field).
type Expected = (u16, &'static str, Option<&'static str>);
/// A table of cases: (name, request, expected answer).
type Cases = Vec<(&'static str, RequestBuilder, Expected)>;

struct Suite {
    client: Client,
    url: String,
    session: String,
    spec: Spec,
    tracks_before: Value,
    info_before: Value,
    cases: usize,
    failures: Vec<String>,
}

impl Suite {
    /// Runs every case of the table, recording each failure instead of stopping at it.
    fn run(&mut self, operation: Operation, cases: Cases) {
        for (name, request, expected) in cases {
            self.cases += 1;
            let checked = catch_unwind(AssertUnwindSafe(|| {
                self.check(name, operation, request, expected)
            }));
            if let Err(panic) = checked {
                self.failures
                    .push(format!("{name}: {}", panic_message(&*panic)));
                // A case that changed the session would otherwise fail every later one too.
                (self.tracks_before, self.info_before) = self.session_state();
            }
        }
    }

    /// Sends one bad request and checks its answer and that the session did not change.
    fn check(
        &self,
        name: &str,
        operation: Operation,
        request: RequestBuilder,
        (status, code, field): Expected,
    ) {
        let response: Response = request
            .send()
            .unwrap_or_else(|e| panic!("{name}: no answer: {e}"));
        let got_status = response.status().as_u16();
        let body: Value = response
            .json()
            .unwrap_or_else(|e| panic!("{name}: the answer is not JSON: {e}"));
        let (got_code, got_field) = error_of(&body);
        assert_eq!(
            (got_status, got_code.as_str(), got_field.as_deref()),
            (status, code, field),
            "{name}: {body}"
        );
        self.spec
            .check_json(operation.0, operation.1, got_status, &body);
        let (tracks, info) = self.session_state();
        assert_eq!(tracks, self.tracks_before, "{name}: the tracks changed");
        assert_eq!(info, self.info_before, "{name}: the session changed");
    }

    /// The session's tracks and info, as `GET` answers them.
    fn session_state(&self) -> (Value, Value) {
        let session = format!("{}/v1/sessions/{}", self.url, self.session);
        let (_, tracks) = get_json(&self.client, &format!("{session}/tracks"));
        let (_, info) = get_json(&self.client, &session);
        (tracks, info)
    }
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    match (panic.downcast_ref::<String>(), panic.downcast_ref::<&str>()) {
        (Some(message), _) => message.clone(),
        (None, Some(message)) => (*message).to_owned(),
        (None, None) => "panicked".to_owned(),
    }
}

const FRAMES_OP: Operation = ("POST", "/v1/sessions/{id}/frames");
const CREATE_OP: Operation = ("POST", "/v1/sessions");

fn png(width: u32, height: u32) -> Vec<u8> {
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgb8(RgbImage::new(width, height))
        .write_to(&mut std::io::Cursor::new(&mut bytes), ImageFormat::Png)
        .unwrap();
    bytes
}

fn jpeg(width: u32, height: u32) -> Vec<u8> {
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgb8(RgbImage::new(width, height))
        .write_to(&mut std::io::Cursor::new(&mut bytes), ImageFormat::Jpeg)
        .unwrap();
    bytes
}

fn with_camera(body: &Value, edit: impl FnOnce(&mut Value)) -> Value {
    let mut body = body.clone();
    edit(&mut body["cameras"][0]);
    body
}

#[test]
fn every_bad_input_is_a_documented_4xx_and_leaves_the_session_unchanged() {
    let fixture = Fixture::new();
    let dataset = fixture.dataset();
    let limit = BODY_LIMIT.to_string();
    let sessions = MAX_SESSIONS.to_string();
    let server = fixture.serve(&[("max_body_bytes", &limit), ("max_sessions", &sessions)]);
    let client = client();
    let url = server.url.clone();
    let inline = inline_session(&dataset);
    let session = open_session(&client, &url, &inline);
    let frames = &dataset.frames;
    for frame in &frames[..4] {
        let response = post_frame(
            &client,
            &url,
            &session,
            form(
                &frame.frame.to_string(),
                &frame_images(&dataset, frame.frame),
            ),
        );
        assert_eq!(response.status(), 200);
    }
    let (_, tracks_before) = get_json(&client, &format!("{url}/v1/sessions/{session}/tracks"));
    let (_, info_before) = get_json(&client, &format!("{url}/v1/sessions/{session}"));
    let mut suite = Suite {
        client: client.clone(),
        url: url.clone(),
        session: session.clone(),
        spec: Spec::load(),
        tracks_before,
        info_before,
        cases: 0,
        failures: Vec::new(),
    };
    let last = frames[3].frame;
    let next = frames[4].frame.to_string();
    let good = frame_images(&dataset, frames[4].frame);
    let (c1, c5) = (good[0].clone(), good[1].clone());
    let part = |name: &str, bytes: Vec<u8>| (name.to_owned(), bytes);
    let frames_to = |session: &str| client.post(format!("{url}/v1/sessions/{session}/frames"));
    let to_session = || frames_to(&session);
    let create = || client.post(format!("{url}/v1/sessions"));

    let mut corrupt_jpeg = jpeg(96, 64);
    corrupt_jpeg.truncate(24);
    let mut half_jpeg = jpeg(96, 64);
    half_jpeg.truncate(half_jpeg.len() / 2);
    let mut corrupt_png = c1.1.clone();
    corrupt_png.truncate(c1.1.len() / 2);
    let gif = b"GIF89a\x01\x00\x01\x00\x00\x00\x00;".to_vec();
    let multipart_x = "multipart/form-data; boundary=X";
    let mut without_timestep = multipart::Form::new();
    for (name, bytes) in &good {
        without_timestep =
            without_timestep.part(name.clone(), multipart::Part::bytes(bytes.clone()));
    }
    let frame_cases: Cases = vec![
        // Camera parts (a timestep may leave some cameras out, never all).
        (
            "an extra camera part",
            to_session().multipart(form(
                &next,
                &[c1.clone(), c5.clone(), part("C9", c1.1.clone())],
            )),
            (422, "unknown_camera", Some("C9")),
        ),
        (
            "a camera part twice",
            to_session().multipart(form(&next, &[c1.clone(), c1.clone(), c5.clone()])),
            (422, "duplicate_part", Some("C1")),
        ),
        (
            "no camera parts",
            to_session().multipart(form(&next, &[])),
            (422, "missing_camera", Some("C1")),
        ),
        // Images.
        (
            "a corrupt JPEG",
            to_session().multipart(form(&next, &[part("C1", corrupt_jpeg), c5.clone()])),
            (422, "invalid_image", Some("C1")),
        ),
        (
            "the first half of a JPEG",
            to_session().multipart(form(&next, &[part("C1", half_jpeg), c5.clone()])),
            (422, "invalid_image", Some("C1")),
        ),
        (
            "a truncated PNG",
            to_session().multipart(form(&next, &[c1.clone(), part("C5", corrupt_png)])),
            (422, "invalid_image", Some("C5")),
        ),
        (
            "a PNG of the wrong size",
            to_session().multipart(form(&next, &[part("C1", png(48, 32)), c5.clone()])),
            (422, "image_size_mismatch", Some("C1")),
        ),
        (
            "a JPEG of the wrong size",
            to_session().multipart(form(&next, &[c1.clone(), part("C5", jpeg(96, 65))])),
            (422, "image_size_mismatch", Some("C5")),
        ),
        (
            "a GIF",
            to_session().multipart(form(&next, &[part("C1", gif), c5.clone()])),
            (415, "unsupported_image_format", Some("C1")),
        ),
        (
            "bytes that are no image",
            to_session().multipart(form(
                &next,
                &[part("C1", b"not an image at all".to_vec()), c5.clone()],
            )),
            (422, "invalid_image", Some("C1")),
        ),
        (
            "an empty image part",
            to_session().multipart(form(&next, &[part("C1", Vec::new()), c5.clone()])),
            (422, "invalid_image", Some("C1")),
        ),
        // The body as a whole.
        (
            "an empty body",
            to_session().header("content-type", multipart_x).body(""),
            (400, "invalid_multipart", None),
        ),
        (
            "malformed multipart",
            to_session()
                .header("content-type", multipart_x)
                .body("--Y\r\ngarbage"),
            (400, "invalid_multipart", None),
        ),
        (
            "a JSON body for frames",
            to_session().json(&json!({ "timestep": 1 })),
            (415, "unsupported_media_type", Some("content-type")),
        ),
        (
            "no content type",
            to_session().body(c1.1.clone()),
            (415, "unsupported_media_type", Some("content-type")),
        ),
        (
            "an oversized body",
            to_session().multipart(form(
                &next,
                &[part("C1", vec![0u8; BODY_LIMIT + 50_000]), c5.clone()],
            )),
            (413, "payload_too_large", None),
        ),
        // The timestep.
        (
            "a non-integer timestep",
            to_session().multipart(form("soon", &good)),
            (422, "invalid_field", Some("timestep")),
        ),
        (
            "a fractional timestep",
            to_session().multipart(form("7.5", &good)),
            (422, "invalid_field", Some("timestep")),
        ),
        (
            "no timestep",
            to_session().multipart(without_timestep),
            (422, "missing_field", Some("timestep")),
        ),
        (
            "a repeated timestep",
            to_session().multipart(form(&last.to_string(), &good)),
            (409, "timestep_not_increasing", Some("timestep")),
        ),
        (
            "a decreasing timestep",
            to_session().multipart(form(&frames[1].frame.to_string(), &good)),
            (409, "timestep_not_increasing", Some("timestep")),
        ),
        (
            "two timestep fields",
            to_session().multipart(form(&next, &good).text("timestep", next.clone())),
            (422, "duplicate_part", Some("timestep")),
        ),
        (
            "a NaN timestamp",
            to_session().multipart(form(&next, &good).text("timestamp", "NaN")),
            (422, "invalid_field", Some("timestamp")),
        ),
        // Sessions that are not there.
        (
            "an unknown session",
            frames_to("00000000000000000000000000000000").multipart(form(&next, &good)),
            (404, "session_not_found", Some("session_id")),
        ),
    ];
    suite.run(FRAMES_OP, frame_cases);
    let doomed = open_session(&client, &url, &inline);
    assert_eq!(
        client
            .delete(format!("{url}/v1/sessions/{doomed}"))
            .send()
            .unwrap()
            .status(),
        204
    );
    suite.run(
        FRAMES_OP,
        vec![(
            "a deleted session",
            frames_to(&doomed).multipart(form(&next, &good)),
            (404, "session_not_found", Some("session_id")),
        )],
    );
    suite.run(
        ("GET", "/v1/sessions/{id}/tracks"),
        vec![(
            "tracks of a deleted session",
            client.get(format!("{url}/v1/sessions/{doomed}/tracks")),
            (404, "session_not_found", Some("session_id")),
        )],
    );

    // Opening sessions.
    let json_body = |body: &str| {
        create()
            .header("content-type", "application/json")
            .body(body.to_owned())
    };
    let invalid_json = (400, "invalid_json", None);
    let invalid_calibration = |field| (422, "invalid_calibration", Some(field));
    let invalid_field = |field| (422, "invalid_field", Some(field));
    let mut body_cases: Cases = vec![
        ("malformed JSON", json_body("{\"scene\": "), invalid_json),
        ("an empty JSON body", json_body(""), invalid_json),
        (
            "a bare NaN token",
            json_body("{\"cameras\": [{\"K\": NaN}]}"),
            invalid_json,
        ),
        (
            "a text body",
            create()
                .header("content-type", "text/plain")
                .body(inline.to_string()),
            (415, "unsupported_media_type", Some("content-type")),
        ),
        (
            "NaN in K",
            create().json(&with_camera(&inline, |c| c["K"][0][0] = json!("NaN"))),
            invalid_calibration("cameras[0].K"),
        ),
        (
            "infinity in tvec",
            create().json(&with_camera(&inline, |c| c["tvec"][2] = json!("-Infinity"))),
            invalid_calibration("cameras[0].tvec"),
        ),
    ];

    // Hostile sessions: each would have crashed, hung or exhausted the server.
    let area = |xmin: f64, xmax: f64, ymin: f64, ymax: f64| {
        let mut body = inline.clone();
        body["area"] = json!({"xmin": xmin, "xmax": xmax, "ymin": ymin, "ymax": ymax});
        create().json(&body)
    };
    let area_too_large = (422, "area_too_large", Some("area"));
    body_cases.extend([
        ("a 1e6 m area", area(0.0, 1e6, 0.0, 1e6), area_too_large),
        ("a 3e8 m area", area(-3e8, 3e8, 0.0, 1.0), area_too_large),
        // 200 m is within max_area_m, but 400 x 400 cells of 0.5 m are too many.
        ("a 200 m area", area(0.0, 200.0, 0.0, 200.0), area_too_large),
        (
            "an area no camera sees",
            area(5000.0, 5010.0, 5000.0, 5010.0),
            (422, "area_not_seen", Some("cameras")),
        ),
    ]);
    let camera = |edit: &dyn Fn(&mut Value)| create().json(&with_camera(&inline, edit));
    let mut many = inline.clone();
    let first = many["cameras"][0].clone();
    many["cameras"] = json!((0..17)
        .map(|i| {
            let mut c = first.clone();
            c["id"] = json!(format!("X{i}"));
            c
        })
        .collect::<Vec<_>>());
    let mut twice = inline.clone();
    twice["cameras"][1]["id"] = twice["cameras"][0]["id"].clone();
    let mut flat = inline.clone();
    flat["area"]["xmax"] = flat["area"]["xmin"].clone();
    let mut no_area = inline.clone();
    no_area.as_object_mut().unwrap().remove("area");
    let mut both = inline.clone();
    both["scene"] = json!("synth-duo");
    // The tiny model has more proposals than a 1 m x 1 m area has BEV cells.
    let mut tiny_area = inline.clone();
    tiny_area["area"] = json!({ "xmin": 0.0, "xmax": 1.0, "ymin": 0.0, "ymax": 1.0 });
    body_cases.extend([
        (
            "an 11000x11000 camera",
            camera(&|c| {
                c["width"] = json!(11000);
                c["height"] = json!(11000);
            }),
            invalid_calibration("cameras[0].width"),
        ),
        (
            "a rotation vector of 1e200",
            camera(&|c| c["rvec"] = json!([1e200, 1e200, 1e200])),
            invalid_calibration("cameras[0].rvec"),
        ),
        (
            "a focal length of 1e300",
            camera(&|c| c["K"][0][0] = json!(1e300)),
            invalid_calibration("cameras[0].K"),
        ),
        (
            "a principal point far outside the image",
            camera(&|c| c["K"][1][2] = json!(-1e5)),
            invalid_calibration("cameras[0].K"),
        ),
        (
            "17 cameras",
            create().json(&many),
            (422, "too_many_cameras", Some("cameras")),
        ),
        (
            "non-invertible intrinsics",
            camera(&|c| c["K"][1][1] = json!(0.0)),
            invalid_calibration("cameras[0].K"),
        ),
        (
            "a zero image width",
            camera(&|c| c["width"] = json!(0)),
            invalid_calibration("cameras[0].width"),
        ),
        (
            "a height that is no number",
            camera(&|c| c["height"] = json!("tall")),
            invalid_field("cameras[0].height"),
        ),
        (
            "an rvec of two numbers",
            camera(&|c| c["rvec"] = json!([0.0, 1.0])),
            invalid_field("cameras[0].rvec"),
        ),
        (
            "unknown units",
            camera(&|c| c["units"] = json!("feet")),
            invalid_field("cameras[0].units"),
        ),
        // Centimetres sent as metres: the camera would stand 100 times too high.
        (
            "a translation in other units than `units`",
            camera(&|c| {
                let tvec: Vec<f64> = serde_json::from_value(c["tvec"].clone()).unwrap();
                c["tvec"] = json!(tvec.iter().map(|v| v * 100.0).collect::<Vec<_>>());
            }),
            invalid_calibration("cameras[0].units"),
        ),
        (
            "a camera id twice",
            create().json(&twice),
            (422, "duplicate_camera", Some("cameras[1].id")),
        ),
        (
            "a camera id of 65 characters",
            camera(&|c| c["id"] = json!("C".repeat(65))),
            invalid_calibration("cameras[0].id"),
        ),
        (
            "a degenerate area",
            create().json(&flat),
            (422, "invalid_area", Some("area")),
        ),
        (
            "inline cameras without area",
            create().json(&no_area),
            (422, "missing_field", Some("area")),
        ),
        (
            "an unknown scene",
            create().json(&json!({ "scene": "atlantis" })),
            (422, "unknown_scene", Some("scene")),
        ),
        (
            "a scene and inline cameras",
            create().json(&both),
            (422, "ambiguous_session", Some("scene")),
        ),
        (
            "neither scene nor cameras",
            create().json(&json!({})),
            (422, "missing_field", Some("scene")),
        ),
        (
            "an unknown field",
            create().json(&json!({ "scene": "synth-duo", "colour": "red" })),
            invalid_field("colour"),
        ),
        (
            "a scene the model cannot take",
            create().json(&tiny_area),
            (422, "scene_unsupported", Some("cameras")),
        ),
        (
            "an oversized JSON body",
            create().json(&json!({ "scene": "x".repeat(BODY_LIMIT + 10) })),
            (413, "payload_too_large", None),
        ),
    ]);
    suite.run(CREATE_OP, body_cases);
    // An error names what was wrong without echoing a large body back.
    let long_name = "x".repeat(BODY_LIMIT / 2);
    let answer = create()
        .json(&json!({ "scene": long_name }))
        .send()
        .unwrap()
        .text()
        .unwrap();
    assert!(answer.len() < 1000, "{} bytes echoed", answer.len());
    let extra: Vec<String> = (1..MAX_SESSIONS)
        .map(|_| open_session(&client, &url, &inline))
        .collect();
    suite.run(
        CREATE_OP,
        vec![(
            "one session too many",
            create().json(&inline),
            (429, "too_many_sessions", None),
        )],
    );
    for id in extra {
        assert_eq!(
            client
                .delete(format!("{url}/v1/sessions/{id}"))
                .send()
                .unwrap()
                .status(),
            204
        );
    }

    assert!(
        suite.failures.is_empty(),
        "{} of {} cases failed:\n{}",
        suite.failures.len(),
        suite.cases,
        suite.failures.join("\n")
    );
    assert!(suite.cases >= 25, "{} cases", suite.cases);
    // After all that, the session takes its next timestep as if nothing had happened.
    let response = post_frame(&client, &url, &session, form(&next, &good));
    assert_eq!(response.status(), 200);
    let metrics = metrics_text(&client, &url);
    assert!(
        metrics.contains("mcmot_rejected_requests_total{reason=\"timestep_not_increasing\"} 2"),
        "{metrics}"
    );
    // Five timesteps were answered with tracks; every rejection left the count alone.
    assert!(metrics.contains("mcmot_timesteps_total 5"), "{metrics}");
    assert!(
        metrics.contains(&format!(
            "mcmot_build_info{{version=\"{}\"}} 1",
            env!("CARGO_PKG_VERSION")
        )),
        "{metrics}"
    );
}
