//! Property tests of every parser of outside input: the calibration XML, the annotation JSON,
//! MOTChallenge text, the service's multipart reader and its session JSON. Random bytes, and
//! valid inputs with random edits (bytes replaced, inserted, deleted, the end cut off), never
//! make one panic: each answers a value or an error. Where there is a writer, what it writes
//! reads back as the same value.
use axum::extract::{FromRequest, Multipart, Request};
use axum::http::{header, HeaderMap, HeaderValue};
use mcmot::dataset::annotation::{read_annotation, write_annotation, PersonAnnotation};
use mcmot::eval::motchallenge::{read_motchallenge, write_motchallenge, MotRow};
use mcmot::eval::{Point, XywhBox};
use mcmot::geometry::calibration::{
    read_extrinsics, read_intrinsics, write_extrinsics, write_intrinsics, ExtrinsicStyle,
    Extrinsics, Intrinsics,
};
use mcmot::geometry::BBox;
use mcmot::serve::config::ServeConfig;
use mcmot::serve::handlers::frames_form::read_parts;
use mcmot::serve::handlers::sessions::parse_json_body;
use mcmot::serve::scenes::SceneCatalog;
use mcmot::serve::session_geometry::resolve;
use mcmot::serve::wire::{CreateSession, InlineCamera};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use proptest::test_runner::Config;
use std::path::{Path, PathBuf};

/// Modest, so the whole file runs in seconds; no regression files written into the repo.
fn config() -> Config {
    Config {
        cases: 256,
        failure_persistence: None,
        ..Config::default()
    }
}

/// One random edit of a byte string.
#[derive(Debug, Clone)]
enum Edit {
    Replace(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    Truncate(usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Replace(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Insert(i, b)),
        any::<usize>().prop_map(Edit::Delete),
        any::<usize>().prop_map(Edit::Truncate),
    ];
    prop::collection::vec(edit, 1..6)
}

fn mutate(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for edit in edits {
        let len = bytes.len();
        match *edit {
            Edit::Replace(i, b) if len > 0 => bytes[i % len] = b,
            Edit::Insert(i, b) => bytes.insert(i % (len + 1), b),
            Edit::Delete(i) if len > 0 => {
                bytes.remove(i % len);
            }
            Edit::Truncate(i) => bytes.truncate(i % (len + 1)),
            _ => {}
        }
    }
    bytes
}

/// Random bytes, or one of the valid inputs edited.
fn hostile(valid: Vec<Vec<u8>>) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        prop::collection::vec(any::<u8>(), 0..512),
        (prop::sample::select(valid), edits()).prop_map(|(v, e)| mutate(v, &e)),
    ]
}

fn scratch(bytes: &[u8]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("input");
    std::fs::write(&file, bytes).unwrap();
    (dir, file)
}

fn finite() -> impl Strategy<Value = f64> {
    prop::num::f64::NORMAL | prop::num::f64::ZERO | prop::num::f64::SUBNORMAL
}

fn intrinsics() -> impl Strategy<Value = Intrinsics> {
    (
        prop::array::uniform9(finite()),
        prop::array::uniform5(finite()),
    )
        .prop_map(|(k, d)| Intrinsics {
            k: Matrix3::from_row_slice(&k),
            distortion: d,
        })
}

fn extrinsics() -> impl Strategy<Value = Extrinsics> {
    (
        prop::array::uniform3(finite()),
        prop::array::uniform3(finite()),
    )
        .prop_map(|(r, t)| Extrinsics {
            rvec: Vector3::from(r),
            tvec: Vector3::from(t),
        })
}

fn written(write: impl FnOnce(&Path)) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("valid");
    write(&file);
    std::fs::read(file).unwrap()
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The bundled WILDTRACK calibration files, as they ship.
fn wildtrack_calibrations() -> Vec<Vec<u8>> {
    let root = repo().join("configs/scenes/wildtrack/calibrations");
    [
        "intrinsic_zero/intr_CVLab1.xml",
        "extrinsic/extr_CVLab1.xml",
    ]
    .iter()
    .filter_map(|f| std::fs::read(root.join(f)).ok())
    .collect()
}

#[test]
fn calibration_xml_never_panics_and_round_trips() {
    let mut valid = wildtrack_calibrations();
    let sample = Intrinsics {
        k: Matrix3::new(1000.0, 0.0, 960.0, 0.0, 1000.0, 540.0, 0.0, 0.0, 1.0),
        distortion: [-0.1, 0.01, 0.0, 0.0, 0.0],
    };
    let pose = Extrinsics {
        rvec: Vector3::new(1.7, 0.3, -0.2),
        tvec: Vector3::new(-50.0, 120.0, 2000.0),
    };
    valid.push(written(|f| write_intrinsics(f, &sample).unwrap()));
    for style in [ExtrinsicStyle::BareText, ExtrinsicStyle::Matrix] {
        valid.push(written(|f| write_extrinsics(f, &pose, style).unwrap()));
    }
    proptest!(config(), |(bytes in hostile(valid))| {
        let (_dir, file) = scratch(&bytes);
        let _ = read_intrinsics(&file);
        let _ = read_extrinsics(&file);
    });
    proptest!(config(), |(intrinsics in intrinsics(), extrinsics in extrinsics(), bare in any::<bool>())| {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("intrinsic.xml");
        write_intrinsics(&file, &intrinsics).unwrap();
        prop_assert_eq!(read_intrinsics(&file).unwrap(), intrinsics);
        let style = if bare { ExtrinsicStyle::BareText } else { ExtrinsicStyle::Matrix };
        write_extrinsics(&file, &extrinsics, style).unwrap();
        prop_assert_eq!(read_extrinsics(&file).unwrap(), extrinsics);
    });
}

const CAMERAS: usize = 3;
const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;

/// People with distinct ids and whole-pixel boxes inside the image (what the writer keeps).
fn persons() -> impl Strategy<Value = Vec<PersonAnnotation>> {
    let view = prop::option::of((0..WIDTH - 1, 0..HEIGHT - 1, 1..WIDTH, 1..HEIGHT).prop_map(
        |(x, y, w, h)| {
            let (x, y) = (f64::from(x), f64::from(y));
            BBox {
                x1: x,
                y1: y,
                x2: (x + f64::from(w)).min(f64::from(WIDTH)),
                y2: (y + f64::from(h)).min(f64::from(HEIGHT)),
            }
        },
    ));
    prop::collection::vec((any::<i64>(), prop::collection::vec(view, CAMERAS)), 0..6).prop_map(
        |people| {
            people
                .into_iter()
                .enumerate()
                .map(|(i, (position_id, views))| PersonAnnotation {
                    person_id: i as i64 * 7 - 3,
                    position_id,
                    views,
                })
                .collect()
        },
    )
}

#[test]
fn annotation_json_never_panics_and_round_trips() {
    let sample = vec![PersonAnnotation {
        person_id: 4,
        position_id: 1203,
        views: vec![
            Some(BBox {
                x1: 10.0,
                y1: 20.0,
                x2: 60.0,
                y2: 200.0,
            }),
            None,
            Some(BBox {
                x1: 0.0,
                y1: 0.0,
                x2: 640.0,
                y2: 480.0,
            }),
        ],
    }];
    let valid = vec![
        written(|f| write_annotation(f, &sample).unwrap()),
        br#"[{"personID": 1, "positionID": 2, "views": [{"viewNum": 0, "xmin": -1, "ymin": -1, "xmax": -1, "ymax": -1}]}]"#.to_vec(),
    ];
    proptest!(config(), |(bytes in hostile(valid))| {
        let (_dir, file) = scratch(&bytes);
        let _ = read_annotation(&file, CAMERAS, WIDTH, HEIGHT);
    });
    proptest!(config(), |(people in persons())| {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("00000000.json");
        write_annotation(&file, &people).unwrap();
        prop_assert_eq!(read_annotation(&file, CAMERAS, WIDTH, HEIGHT).unwrap(), people);
    });
}

fn mot_rows() -> impl Strategy<Value = Vec<MotRow>> {
    let row = (
        -1000i64..100_000,
        -1000i64..100_000,
        prop::array::uniform4(finite()),
        -1.0f64..1e6,
        prop::option::of((finite(), finite())),
    )
        .prop_map(|(frame, id, [x, y, w, h], confidence, world)| MotRow {
            frame,
            id,
            bbox: XywhBox { x, y, w, h },
            confidence,
            // (-1, -1) is how the format says "no world position".
            world: world
                .filter(|&(x, y)| x != -1.0 || y != -1.0)
                .map(|(x, y)| Point { x, y }),
        });
    prop::collection::vec(row, 0..8)
}

#[test]
fn motchallenge_text_never_panics_and_round_trips() {
    let valid = vec![
        b"1,1,10,20,30,40,1,-1,-1,-1\n2,1,11.5,20,30,40,0.9,3.2,-7.1,-1\n".to_vec(),
        b"1 2 3 4 5 6 1\n\n3, 4, 1e3, 2, 3, 4, -1, 1, 2\n".to_vec(),
    ];
    proptest!(config(), |(bytes in hostile(valid))| {
        let (_dir, file) = scratch(&bytes);
        let _ = read_motchallenge(&file);
    });
    proptest!(config(), |(rows in mot_rows())| {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("rows.txt");
        write_motchallenge(&file, &rows).unwrap();
        prop_assert_eq!(read_motchallenge(&file).unwrap(), rows);
    });
}

const BOUNDARY: &str = "proptest-boundary-7c1d";

fn multipart_body(parts: &[(&str, &[u8])]) -> Vec<u8> {
    let mut body = Vec::new();
    for (name, bytes) in parts {
        body.extend_from_slice(
            format!(
                "--{BOUNDARY}\r\nContent-Disposition: form-data; name=\"{name}\"; \
                 filename=\"{name}.png\"\r\n\r\n"
            )
            .as_bytes(),
        );
        body.extend_from_slice(bytes);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{BOUNDARY}--\r\n").as_bytes());
    body
}

/// The body through axum's multipart extractor and the service's part reader, as
/// `POST /v1/sessions/{id}/frames` reads it.
fn read_form(
    runtime: &tokio::runtime::Runtime,
    body: Vec<u8>,
) -> Option<mcmot::serve::handlers::frames_form::Timestep> {
    runtime.block_on(async {
        let request = Request::builder()
            .method("POST")
            .header(
                header::CONTENT_TYPE,
                format!("multipart/form-data; boundary={BOUNDARY}"),
            )
            .body(axum::body::Body::from(body))
            .unwrap();
        let multipart = Multipart::from_request(request, &()).await.ok()?;
        read_parts(multipart, &["C1", "C5"]).await.ok()
    })
}

#[test]
fn the_multipart_reader_never_panics_and_reads_a_valid_form() {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .build()
        .unwrap();
    let image = b"\x89PNG\r\n\x1a\n not really".as_slice();
    let valid = vec![
        multipart_body(&[("timestep", b"7"), ("C1", image), ("C5", image)]),
        multipart_body(&[
            ("timestamp", b"1.5"),
            ("timestep", b"-2"),
            ("C5", b""),
            ("C1", image),
        ]),
    ];
    let form = read_form(&runtime, valid[0].clone()).expect("the valid form reads");
    assert_eq!(form.timestep, 7);
    assert_eq!(form.images["C1"].as_ref(), image);
    proptest!(config(), |(bytes in hostile(valid))| {
        let _ = read_form(&runtime, bytes);
    });
    proptest!(config(), |(timestep in any::<i64>(), c1 in prop::collection::vec(any::<u8>(), 0..64), c5 in prop::collection::vec(any::<u8>(), 0..64))| {
        let body = multipart_body(&[("C5", &c5), ("timestep", timestep.to_string().as_bytes()), ("C1", &c1)]);
        let form = read_form(&runtime, body).expect("a valid form reads");
        prop_assert_eq!(form.timestep, timestep);
        prop_assert_eq!(form.images["C1"].as_ref(), c1.as_slice());
        prop_assert_eq!(form.images["C5"].as_ref(), c5.as_slice());
    });
}

#[test]
fn the_session_json_never_panics_and_inline_cameras_round_trip() {
    let catalog = SceneCatalog::load(&repo().join("configs/scenes")).unwrap();
    let limits = ServeConfig::default();
    let mut headers = HeaderMap::new();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    let parse = |bytes: &[u8]| {
        parse_json_body(&headers, bytes).and_then(|request| resolve(request, &catalog, &limits))
    };
    let scene = br#"{"scene": "wildtrack"}"#.to_vec();
    let geometry = parse(&scene).expect("the bundled scene opens a session");
    let inline = CreateSession {
        session_id: None,
        scene: None,
        cameras: Some(
            geometry
                .cameras
                .iter()
                .map(InlineCamera::from_camera)
                .collect(),
        ),
        area: Some(geometry.area),
        ..serde_json::from_str("{}").unwrap()
    };
    let inline_json = serde_json::to_vec(&inline).unwrap();
    let reopened = parse(&inline_json).expect("its cameras inline open the same session");
    assert_eq!(reopened.cameras.len(), geometry.cameras.len());
    for (a, b) in reopened.cameras.iter().zip(&geometry.cameras) {
        assert_eq!(a.name, b.name);
        assert_eq!((a.width, a.height), (b.width, b.height));
    }
    let request: CreateSession = serde_json::from_slice(&inline_json).unwrap();
    assert_eq!(serde_json::to_vec(&request).unwrap(), inline_json);
    proptest!(config(), |(bytes in hostile(vec![scene.clone(), inline_json.clone()]))| {
        let _ = parse(&bytes);
    });
}
