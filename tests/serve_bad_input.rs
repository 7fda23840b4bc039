//! Bad input of every kind gets its documented 4xx in the one JSON error shape, and leaves the
//! session it was aimed at exactly as it was: `GET /tracks` and `GET /v1/sessions/{id}` read
//! the same before and after every case.
mod serve_support;

use image::{ImageFormat, RgbImage};
use reqwest::blocking::{multipart, Client, RequestBuilder, Response};
use serde_json::{json, Value};
use serve_support::spec::Spec;
use serve_support::*;

const BODY_LIMIT: usize = 200_000;
const MAX_SESSIONS: usize = 3;

struct Suite {
    client: Client,
    url: String,
    session: String,
    spec: Spec,
    tracks_before: Value,
    info_before: Value,
    cases: usize,
}

impl Suite {
    /// Sends one bad request and checks its answer and that the session did not change.
    fn case(
        &mut self,
        name: &str,
        operation: (&str, &str),
        request: RequestBuilder,
        status: u16,
        code: &str,
        field: Option<&str>,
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
        let (_, tracks) = get_json(
            &self.client,
            &format!("{}/v1/sessions/{}/tracks", self.url, self.session),
        );
        assert_eq!(tracks, self.tracks_before, "{name}: the tracks changed");
        let (_, info) = get_json(
            &self.client,
            &format!("{}/v1/sessions/{}", self.url, self.session),
        );
        assert_eq!(info, self.info_before, "{name}: the session changed");
        self.cases += 1;
    }

    fn frames(&self, session: &str) -> RequestBuilder {
        self.client
            .post(format!("{}/v1/sessions/{session}/frames", self.url))
    }

    fn sessions(&self) -> RequestBuilder {
        self.client.post(format!("{}/v1/sessions", self.url))
    }
}

const FRAMES_OP: (&str, &str) = ("POST", "/v1/sessions/{id}/frames");
const CREATE_OP: (&str, &str) = ("POST", "/v1/sessions");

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
    };
    let last = frames[3].frame;
    let next = frames[4].frame.to_string();
    let good = frame_images(&dataset, frames[4].frame);
    let (c1, c5) = (good[0].clone(), good[1].clone());
    let part = |name: &str, bytes: Vec<u8>| (name.to_owned(), bytes);

    // Camera parts.
    let request = suite
        .frames(&session)
        .multipart(form(&next, std::slice::from_ref(&c1)));
    suite.case(
        "a camera part missing",
        FRAMES_OP,
        request,
        422,
        "missing_camera",
        Some("C5"),
    );
    let request = suite.frames(&session).multipart(form(
        &next,
        &[c1.clone(), c5.clone(), part("C9", c1.1.clone())],
    ));
    suite.case(
        "an extra camera part",
        FRAMES_OP,
        request,
        422,
        "unknown_camera",
        Some("C9"),
    );
    let request = suite
        .frames(&session)
        .multipart(form(&next, &[c1.clone(), c1.clone(), c5.clone()]));
    suite.case(
        "a camera part twice",
        FRAMES_OP,
        request,
        422,
        "duplicate_part",
        Some("C1"),
    );
    let request = suite.frames(&session).multipart(form(&next, &[]));
    suite.case(
        "no camera parts",
        FRAMES_OP,
        request,
        422,
        "missing_camera",
        Some("C1"),
    );

    // Images.
    let mut corrupt_jpeg = jpeg(96, 64);
    corrupt_jpeg.truncate(24);
    let request = suite
        .frames(&session)
        .multipart(form(&next, &[part("C1", corrupt_jpeg), c5.clone()]));
    suite.case(
        "a corrupt JPEG",
        FRAMES_OP,
        request,
        422,
        "invalid_image",
        Some("C1"),
    );
    let mut half_jpeg = jpeg(96, 64);
    half_jpeg.truncate(half_jpeg.len() / 2);
    let request = suite
        .frames(&session)
        .multipart(form(&next, &[part("C1", half_jpeg), c5.clone()]));
    suite.case(
        "the first half of a JPEG",
        FRAMES_OP,
        request,
        422,
        "invalid_image",
        Some("C1"),
    );
    let mut corrupt_png = c1.1.clone();
    corrupt_png.truncate(c1.1.len() / 2);
    let request = suite
        .frames(&session)
        .multipart(form(&next, &[c1.clone(), part("C5", corrupt_png)]));
    suite.case(
        "a truncated PNG",
        FRAMES_OP,
        request,
        422,
        "invalid_image",
        Some("C5"),
    );
    let request = suite
        .frames(&session)
        .multipart(form(&next, &[part("C1", png(48, 32)), c5.clone()]));
    suite.case(
        "a PNG of the wrong size",
        FRAMES_OP,
        request,
        422,
        "image_size_mismatch",
        Some("C1"),
    );
    let request = suite
        .frames(&session)
        .multipart(form(&next, &[c1.clone(), part("C5", jpeg(96, 65))]));
    suite.case(
        "a JPEG of the wrong size",
        FRAMES_OP,
        request,
        422,
        "image_size_mismatch",
        Some("C5"),
    );
    let gif = b"GIF89a\x01\x00\x01\x00\x00\x00\x00;".to_vec();
    let request = suite
        .frames(&session)
        .multipart(form(&next, &[part("C1", gif), c5.clone()]));
    suite.case(
        "a GIF",
        FRAMES_OP,
        request,
        415,
        "unsupported_image_format",
        Some("C1"),
    );
    let request = suite.frames(&session).multipart(form(
        &next,
        &[part("C1", b"not an image at all".to_vec()), c5.clone()],
    ));
    suite.case(
        "bytes that are no image",
        FRAMES_OP,
        request,
        422,
        "invalid_image",
        Some("C1"),
    );
    let request = suite
        .frames(&session)
        .multipart(form(&next, &[part("C1", Vec::new()), c5.clone()]));
    suite.case(
        "an empty image part",
        FRAMES_OP,
        request,
        422,
        "invalid_image",
        Some("C1"),
    );

    // The body as a whole.
    let request = suite
        .frames(&session)
        .header("content-type", "multipart/form-data; boundary=X")
        .body("");
    suite.case(
        "an empty body",
        FRAMES_OP,
        request,
        400,
        "invalid_multipart",
        None,
    );
    let request = suite
        .frames(&session)
        .header("content-type", "multipart/form-data; boundary=X")
        .body("--Y\r\ngarbage");
    suite.case(
        "malformed multipart",
        FRAMES_OP,
        request,
        400,
        "invalid_multipart",
        None,
    );
    let request = suite.frames(&session).json(&json!({ "timestep": 1 }));
    suite.case(
        "a JSON body for frames",
        FRAMES_OP,
        request,
        415,
        "unsupported_media_type",
        Some("content-type"),
    );
    let request = suite.frames(&session).body(c1.1.clone());
    suite.case(
        "no content type",
        FRAMES_OP,
        request,
        415,
        "unsupported_media_type",
        Some("content-type"),
    );
    let big = vec![0u8; BODY_LIMIT + 50_000];
    let request = suite
        .frames(&session)
        .multipart(form(&next, &[part("C1", big), c5.clone()]));
    suite.case(
        "an oversized body",
        FRAMES_OP,
        request,
        413,
        "payload_too_large",
        None,
    );

    // The timestep.
    let request = suite.frames(&session).multipart(form("soon", &good));
    suite.case(
        "a non-integer timestep",
        FRAMES_OP,
        request,
        422,
        "invalid_field",
        Some("timestep"),
    );
    let request = suite.frames(&session).multipart(form("7.5", &good));
    suite.case(
        "a fractional timestep",
        FRAMES_OP,
        request,
        422,
        "invalid_field",
        Some("timestep"),
    );
    let mut without = multipart::Form::new();
    for (name, bytes) in &good {
        without = without.part(name.clone(), multipart::Part::bytes(bytes.clone()));
    }
    let request = suite.frames(&session).multipart(without);
    suite.case(
        "no timestep",
        FRAMES_OP,
        request,
        422,
        "missing_field",
        Some("timestep"),
    );
    let request = suite
        .frames(&session)
        .multipart(form(&last.to_string(), &good));
    suite.case(
        "a repeated timestep",
        FRAMES_OP,
        request,
        409,
        "timestep_not_increasing",
        Some("timestep"),
    );
    let request = suite
        .frames(&session)
        .multipart(form(&frames[1].frame.to_string(), &good));
    suite.case(
        "a decreasing timestep",
        FRAMES_OP,
        request,
        409,
        "timestep_not_increasing",
        Some("timestep"),
    );
    let request = suite
        .frames(&session)
        .multipart(form(&next, &good).text("timestep", next.clone()));
    suite.case(
        "two timestep fields",
        FRAMES_OP,
        request,
        422,
        "duplicate_part",
        Some("timestep"),
    );
    let request = suite
        .frames(&session)
        .multipart(form(&next, &good).text("timestamp", "NaN"));
    suite.case(
        "a NaN timestamp",
        FRAMES_OP,
        request,
        422,
        "invalid_field",
        Some("timestamp"),
    );

    // Sessions that are not there.
    let request = suite
        .frames("00000000000000000000000000000000")
        .multipart(form(&next, &good));
    suite.case(
        "an unknown session",
        FRAMES_OP,
        request,
        404,
        "session_not_found",
        Some("session_id"),
    );
    let doomed = open_session(&client, &url, &inline);
    assert_eq!(
        client
            .delete(format!("{url}/v1/sessions/{doomed}"))
            .send()
            .unwrap()
            .status(),
        204
    );
    let request = suite.frames(&doomed).multipart(form(&next, &good));
    suite.case(
        "a deleted session",
        FRAMES_OP,
        request,
        404,
        "session_not_found",
        Some("session_id"),
    );
    let request = client.get(format!("{url}/v1/sessions/{doomed}/tracks"));
    suite.case(
        "tracks of a deleted session",
        ("GET", "/v1/sessions/{id}/tracks"),
        request,
        404,
        "session_not_found",
        Some("session_id"),
    );

    // Opening sessions.
    let request = suite
        .sessions()
        .header("content-type", "application/json")
        .body("{\"scene\": ");
    suite.case(
        "malformed JSON",
        CREATE_OP,
        request,
        400,
        "invalid_json",
        None,
    );
    let request = suite
        .sessions()
        .header("content-type", "application/json")
        .body("");
    suite.case(
        "an empty JSON body",
        CREATE_OP,
        request,
        400,
        "invalid_json",
        None,
    );
    let request = suite
        .sessions()
        .header("content-type", "application/json")
        .body("{\"cameras\": [{\"K\": NaN}]}");
    suite.case(
        "a bare NaN token",
        CREATE_OP,
        request,
        400,
        "invalid_json",
        None,
    );
    let request = suite
        .sessions()
        .header("content-type", "text/plain")
        .body(inline.to_string());
    suite.case(
        "a text body",
        CREATE_OP,
        request,
        415,
        "unsupported_media_type",
        Some("content-type"),
    );
    let request = suite
        .sessions()
        .json(&with_camera(&inline, |c| c["K"][0][0] = json!("NaN")));
    suite.case(
        "NaN in K",
        CREATE_OP,
        request,
        422,
        "invalid_calibration",
        Some("cameras[0].K"),
    );
    let request = suite
        .sessions()
        .json(&with_camera(&inline, |c| c["tvec"][2] = json!("-Infinity")));
    suite.case(
        "infinity in tvec",
        CREATE_OP,
        request,
        422,
        "invalid_calibration",
        Some("cameras[0].tvec"),
    );

    // Hostile sessions: each would have crashed, hung or exhausted the server.
    let area = |xmin: f64, xmax: f64, ymin: f64, ymax: f64| {
        let mut body = inline.clone();
        body["area"] = json!({"xmin": xmin, "xmax": xmax, "ymin": ymin, "ymax": ymax});
        body
    };
    for (name, body, code) in [
        ("a 1e6 m area", area(0.0, 1e6, 0.0, 1e6), "area_too_large"),
        ("a 3e8 m area", area(-3e8, 3e8, 0.0, 1.0), "area_too_large"),
        // 200 m is within max_area_m, but 400 x 400 cells of 0.5 m are too many.
        (
            "a 200 m area",
            area(0.0, 200.0, 0.0, 200.0),
            "area_too_large",
        ),
        (
            "an area no camera sees",
            area(5000.0, 5010.0, 5000.0, 5010.0),
            "area_not_seen",
        ),
    ] {
        let field = if code == "area_not_seen" {
            "cameras"
        } else {
            "area"
        };
        let request = suite.sessions().json(&body);
        suite.case(name, CREATE_OP, request, 422, code, Some(field));
    }
    for (name, edit, field) in [
        (
            "an 11000x11000 camera",
            Box::new(|c: &mut Value| {
                c["width"] = json!(11000);
                c["height"] = json!(11000);
            }) as Box<dyn Fn(&mut Value)>,
            "cameras[0].width",
        ),
        (
            "a rotation vector of 1e200",
            Box::new(|c: &mut Value| c["rvec"] = json!([1e200, 1e200, 1e200])),
            "cameras[0].rvec",
        ),
        (
            "a focal length of 1e300",
            Box::new(|c: &mut Value| c["K"][0][0] = json!(1e300)),
            "cameras[0].K",
        ),
        (
            "a principal point far outside the image",
            Box::new(|c: &mut Value| c["K"][1][2] = json!(-1e5)),
            "cameras[0].K",
        ),
    ] {
        let request = suite.sessions().json(&with_camera(&inline, edit));
        suite.case(
            name,
            CREATE_OP,
            request,
            422,
            "invalid_calibration",
            Some(field),
        );
    }
    let mut many = inline.clone();
    let first = many["cameras"][0].clone();
    many["cameras"] = json!((0..17)
        .map(|i| {
            let mut c = first.clone();
            c["id"] = json!(format!("X{i}"));
            c
        })
        .collect::<Vec<_>>());
    let request = suite.sessions().json(&many);
    suite.case(
        "17 cameras",
        CREATE_OP,
        request,
        422,
        "too_many_cameras",
        Some("cameras"),
    );
    let request = suite
        .sessions()
        .json(&with_camera(&inline, |c| c["K"][1][1] = json!(0.0)));
    suite.case(
        "non-invertible intrinsics",
        CREATE_OP,
        request,
        422,
        "invalid_calibration",
        Some("cameras[0].K"),
    );
    let request = suite
        .sessions()
        .json(&with_camera(&inline, |c| c["width"] = json!(0)));
    suite.case(
        "a zero image width",
        CREATE_OP,
        request,
        422,
        "invalid_calibration",
        Some("cameras[0].width"),
    );
    let request = suite
        .sessions()
        .json(&with_camera(&inline, |c| c["height"] = json!("tall")));
    suite.case(
        "a height that is no number",
        CREATE_OP,
        request,
        422,
        "invalid_field",
        Some("cameras[0].height"),
    );
    let request = suite
        .sessions()
        .json(&with_camera(&inline, |c| c["rvec"] = json!([0.0, 1.0])));
    suite.case(
        "an rvec of two numbers",
        CREATE_OP,
        request,
        422,
        "invalid_field",
        Some("cameras[0].rvec"),
    );
    let request = suite
        .sessions()
        .json(&with_camera(&inline, |c| c["units"] = json!("feet")));
    suite.case(
        "unknown units",
        CREATE_OP,
        request,
        422,
        "invalid_field",
        Some("cameras[0].units"),
    );
    // Centimetres sent as metres: the camera would stand 100 times too high.
    let request = suite.sessions().json(&with_camera(&inline, |c| {
        let tvec: Vec<f64> = serde_json::from_value(c["tvec"].clone()).unwrap();
        c["tvec"] = json!(tvec.iter().map(|v| v * 100.0).collect::<Vec<_>>());
    }));
    suite.case(
        "a translation in other units than `units`",
        CREATE_OP,
        request,
        422,
        "invalid_calibration",
        Some("cameras[0].units"),
    );
    let mut twice = inline.clone();
    twice["cameras"][1]["id"] = twice["cameras"][0]["id"].clone();
    let request = suite.sessions().json(&twice);
    suite.case(
        "a camera id twice",
        CREATE_OP,
        request,
        422,
        "duplicate_camera",
        Some("cameras[1].id"),
    );
    let mut flat = inline.clone();
    flat["area"]["xmax"] = flat["area"]["xmin"].clone();
    let request = suite.sessions().json(&flat);
    suite.case(
        "a degenerate area",
        CREATE_OP,
        request,
        422,
        "invalid_area",
        Some("area"),
    );
    let mut no_area = inline.clone();
    no_area.as_object_mut().unwrap().remove("area");
    let request = suite.sessions().json(&no_area);
    suite.case(
        "inline cameras without area",
        CREATE_OP,
        request,
        422,
        "missing_field",
        Some("area"),
    );
    let request = suite.sessions().json(&json!({ "scene": "atlantis" }));
    suite.case(
        "an unknown scene",
        CREATE_OP,
        request,
        422,
        "unknown_scene",
        Some("scene"),
    );
    let mut both = inline.clone();
    both["scene"] = json!("synth-duo");
    let request = suite.sessions().json(&both);
    suite.case(
        "a scene and inline cameras",
        CREATE_OP,
        request,
        422,
        "ambiguous_session",
        Some("scene"),
    );
    let request = suite.sessions().json(&json!({}));
    suite.case(
        "neither scene nor cameras",
        CREATE_OP,
        request,
        422,
        "missing_field",
        Some("scene"),
    );
    let request = suite
        .sessions()
        .json(&json!({ "scene": "synth-duo", "colour": "red" }));
    suite.case(
        "an unknown field",
        CREATE_OP,
        request,
        422,
        "invalid_field",
        Some("colour"),
    );
    // The tiny model has more proposals than a 1 m x 1 m area has BEV cells.
    let mut tiny_area = inline.clone();
    tiny_area["area"] = json!({ "xmin": 0.0, "xmax": 1.0, "ymin": 0.0, "ymax": 1.0 });
    let request = suite.sessions().json(&tiny_area);
    suite.case(
        "a scene the model cannot take",
        CREATE_OP,
        request,
        422,
        "scene_unsupported",
        Some("cameras"),
    );
    let request = suite
        .sessions()
        .json(&json!({ "scene": "x".repeat(BODY_LIMIT + 10) }));
    suite.case(
        "an oversized JSON body",
        CREATE_OP,
        request,
        413,
        "payload_too_large",
        None,
    );
    let extra: Vec<String> = (1..MAX_SESSIONS)
        .map(|_| open_session(&client, &url, &inline))
        .collect();
    let request = suite.sessions().json(&inline);
    suite.case(
        "one session too many",
        CREATE_OP,
        request,
        429,
        "too_many_sessions",
        None,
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

    assert!(suite.cases >= 25, "{} cases", suite.cases);
    // After all that, the session takes its next timestep as if nothing had happened.
    let response = post_frame(&client, &url, &session, form(&next, &good));
    assert_eq!(response.status(), 200);
    let metrics = client
        .get(format!("{url}/metrics"))
        .send()
        .unwrap()
        .text()
        .unwrap();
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
