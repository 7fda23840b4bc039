//! Event streams on the real binary: 200 viewers that open `GET /v1/sessions/{id}/events` and
//! never read cannot take the server's connections. At most `max_event_streams` (32, below
//! `max_connections`, 128) are admitted; the others are refused (429 `too_many_event_streams`,
//! Retry-After) on a connection the server closes, so `/healthz` and `POST .../frames` are
//! still answered at once; a stream that ends frees its place.
mod serve_support;

use reqwest::blocking::Client;
use serve_support::*;
use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

const VIEWERS: usize = 200;
const SESSIONS: usize = 5;
/// The defaults of `max_event_streams` and `max_event_streams_per_session`.
const MAX_STREAMS: usize = 32;
/// What a client waits for an answer before it calls the service down.
const CLIENT_TIMEOUT: Duration = Duration::from_secs(5);

fn open_stream(address: &str, session: &str) -> TcpStream {
    let mut stream = TcpStream::connect(address).unwrap();
    write!(
        stream,
        "GET /v1/sessions/{session}/events HTTP/1.1\r\nHost: mcmot\r\n\
         Accept: text/event-stream\r\n\r\n"
    )
    .unwrap();
    stream
}

/// The head of the answer on `stream` (status line and headers), lower-cased.
fn read_head(stream: &mut TcpStream) -> String {
    stream
        .set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    let mut received = Vec::new();
    let mut byte = [0u8; 1];
    while !received.ends_with(b"\r\n\r\n") {
        let n = stream.read(&mut byte).expect("an answer");
        assert_eq!(n, 1, "closed before the headers: {received:?}");
        received.push(byte[0]);
    }
    String::from_utf8(received).unwrap().to_lowercase()
}

/// Whether the server closes `stream` (after what it has sent): a refused viewer holds no
/// connection.
fn closed_by_server(stream: &mut TcpStream) -> bool {
    let mut buffer = [0u8; 4096];
    loop {
        match stream.read(&mut buffer) {
            Ok(0) => return true,
            Ok(_) => continue,
            Err(e) if e.kind() == ErrorKind::ConnectionReset => return true,
            Err(_) => return false,
        }
    }
}

fn frame(client: &Client, url: &str, session: &str, fixture: &Fixture, timestep: usize) -> u16 {
    let images = frame_images(&fixture.dataset(), timestep as u32);
    post_frame(client, url, session, form(&timestep.to_string(), &images))
        .status()
        .as_u16()
}

#[test]
fn viewers_that_never_read_leave_health_and_frames_answered() {
    let fixture = Fixture::new();
    let server = fixture.serve(&[]);
    let client = client();
    let body = inline_session(&fixture.dataset());
    let sessions: Vec<String> = (0..SESSIONS)
        .map(|_| open_session(&client, &server.url, &body))
        .collect();
    let address = server.url.strip_prefix("http://").unwrap();
    let mut viewers: Vec<TcpStream> = (0..VIEWERS)
        .map(|i| open_stream(address, &sessions[i % SESSIONS]))
        .collect();

    let impatient = Client::builder().timeout(CLIENT_TIMEOUT).build().unwrap();
    let health = impatient
        .get(format!("{}/healthz", server.url))
        .send()
        .expect("/healthz answers while viewers hold streams");
    assert_eq!(health.status(), 200);
    assert_eq!(
        frame(&impatient, &server.url, &sessions[0], &fixture, 0),
        200
    );

    let mut admitted = 0;
    for viewer in &mut viewers {
        let head = read_head(viewer);
        if head.starts_with("http/1.1 200") {
            admitted += 1;
            continue;
        }
        assert!(head.starts_with("http/1.1 429"), "{head}");
        assert!(head.contains("retry-after:"), "{head}");
        assert!(head.contains("connection: close"), "{head}");
        viewer
            .set_read_timeout(Some(Duration::from_secs(30)))
            .unwrap();
        let mut rest = Vec::new();
        let _ = viewer.read_to_end(&mut rest);
        let rest = String::from_utf8_lossy(&rest);
        assert!(rest.contains("too_many_event_streams"), "{rest}");
        assert!(rest.contains("`max_event_streams"), "names its cap: {rest}");
    }
    assert_eq!(admitted, MAX_STREAMS);

    // Sessions that close end their streams, and their places go to new viewers.
    for session in &sessions {
        let response = client
            .delete(format!("{}/v1/sessions/{session}", server.url))
            .send()
            .unwrap();
        assert_eq!(response.status(), 204);
    }
    let session = open_session(&client, &server.url, &body);
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let mut viewer = open_stream(address, &session);
        let head = read_head(&mut viewer);
        if head.starts_with("http/1.1 200") {
            break;
        }
        assert!(closed_by_server(&mut viewer), "a refusal closes: {head}");
        assert!(Instant::now() < deadline, "no place was freed: {head}");
        std::thread::sleep(Duration::from_millis(50));
    }
}
