//! Connection limits on the real binary, with raw sockets playing the bad clients: headers that
//! never finish, a body shorter than its Content-Length, more connections than the cap, and an
//! idle kept-alive connection. Each is closed (or held back) while other clients are served.
//! Also: the process metrics, and unknown `MCMOT_SERVE_*` variables that are not ours.
mod serve_support;

use serde_json::Value;
use serve_support::spec::Spec;
use serve_support::*;
use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::time::Duration;

/// Far longer than any timeout set below: a read that outlives it means the server held on.
const PATIENCE: Duration = Duration::from_secs(30);

fn connect(url: &str) -> TcpStream {
    let address = url.strip_prefix("http://").unwrap();
    let stream = TcpStream::connect(address).unwrap();
    stream.set_read_timeout(Some(PATIENCE)).unwrap();
    stream
}

/// Everything the server sends until it closes the connection; panics if it never does.
fn read_until_closed(stream: &mut TcpStream) -> Vec<u8> {
    let mut received = Vec::new();
    let mut buffer = [0u8; 4096];
    loop {
        match stream.read(&mut buffer) {
            Ok(0) => return received,
            Ok(n) => received.extend_from_slice(&buffer[..n]),
            Err(e) if e.kind() == ErrorKind::ConnectionReset => return received,
            Err(e) => panic!("the server kept the connection open ({e}); got {received:?}"),
        }
    }
}

/// One answer on a kept-alive connection: its status and body (the body has a Content-Length).
fn read_answer(stream: &mut TcpStream) -> (u16, Vec<u8>) {
    let mut received = Vec::new();
    let mut byte = [0u8; 1];
    while !received.ends_with(b"\r\n\r\n") {
        let n = stream.read(&mut byte).expect("an answer");
        assert_eq!(n, 1, "closed before the headers: {received:?}");
        received.push(byte[0]);
    }
    let head = String::from_utf8(received).unwrap();
    let status = head[9..12].parse().unwrap();
    let length: usize = head
        .lines()
        .find_map(|l| {
            let (name, value) = l.split_once(':')?;
            name.eq_ignore_ascii_case("content-length")
                .then(|| value.trim().parse().unwrap())
        })
        .unwrap_or(0);
    let mut body = vec![0u8; length];
    stream.read_exact(&mut body).unwrap();
    (status, body)
}

fn healthz_request() -> &'static [u8] {
    b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
}

/// Another client is answered while the bad one is held.
fn others_are_served(url: &str) {
    let (status, health) = get_json(&client(), &format!("{url}/healthz"));
    assert_eq!((status, health["status"].as_str()), (200, Some("ok")));
}

#[test]
fn headers_that_never_finish_are_cut_off_after_the_header_timeout() {
    let fixture = Fixture::new();
    let server = fixture.serve(&[
        ("header_read_timeout_s", "1"),
        ("keep_alive_timeout_s", "60"),
    ]);
    let url = server.url.as_str();
    let mut slow = connect(url);
    slow.write_all(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n")
        .unwrap();
    others_are_served(url);
    let received = read_until_closed(&mut slow);
    let text = String::from_utf8_lossy(&received);
    assert!(
        received.is_empty() || text.starts_with("HTTP/1.1 408"),
        "{text}"
    );
    // A connection that never sends a byte goes the same way.
    let mut silent = connect(url);
    read_until_closed(&mut silent);
    others_are_served(url);
}

#[test]
fn a_body_shorter_than_its_content_length_is_answered_408_and_closed() {
    let fixture = Fixture::new();
    let server = fixture.serve(&[("body_read_timeout_s", "1"), ("keep_alive_timeout_s", "60")]);
    let url = server.url.as_str();
    let spec = Spec::load();
    let mut short = connect(url);
    short
        .write_all(
            b"POST /v1/sessions HTTP/1.1\r\nHost: 127.0.0.1\r\n\
              Content-Type: application/json\r\nContent-Length: 1000\r\n\r\n{\"scene\":",
        )
        .unwrap();
    others_are_served(url);
    let (status, body) = read_answer(&mut short);
    let body: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(status, 408, "{body}");
    spec.check_json("POST", "/v1/sessions", status, &body);
    assert_eq!(error_of(&body).0, "body_timeout");
    read_until_closed(&mut short);
    others_are_served(url);
}

#[test]
fn connections_beyond_the_cap_wait_until_one_closes() {
    let fixture = Fixture::new();
    let server = fixture.serve(&[("max_connections", "2"), ("keep_alive_timeout_s", "60")]);
    let url = server.url.as_str();
    // Two kept-alive connections, each answered once, hold both slots.
    let mut held: Vec<TcpStream> = (0..2)
        .map(|_| {
            let mut stream = connect(url);
            stream.write_all(healthz_request()).unwrap();
            assert_eq!(read_answer(&mut stream).0, 200);
            stream
        })
        .collect();
    let mut third = connect(url);
    third.write_all(healthz_request()).unwrap();
    third
        .set_read_timeout(Some(Duration::from_millis(1500)))
        .unwrap();
    let mut byte = [0u8; 1];
    let waited = third.read(&mut byte);
    assert!(
        matches!(&waited, Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut)),
        "a third connection was served while two were open: {waited:?}"
    );
    // The held ones are still served, and closing one lets the third in.
    held[0].write_all(healthz_request()).unwrap();
    assert_eq!(read_answer(&mut held[0]).0, 200);
    drop(held.remove(0));
    third.set_read_timeout(Some(PATIENCE)).unwrap();
    assert_eq!(read_answer(&mut third).0, 200);
}

#[test]
fn an_idle_kept_alive_connection_is_closed_after_the_keep_alive_timeout() {
    let fixture = Fixture::new();
    let server = fixture.serve(&[
        ("keep_alive_timeout_s", "1"),
        ("header_read_timeout_s", "60"),
        // Not config keys: a shared environment (Kubernetes) sets such variables.
        ("service_host", "10.0.0.1"),
        ("service_port", "80"),
    ]);
    let url = server.url.as_str();
    let mut idle = connect(url);
    idle.write_all(healthz_request()).unwrap();
    assert_eq!(read_answer(&mut idle).0, 200);
    others_are_served(url);
    assert!(read_until_closed(&mut idle).is_empty());
    others_are_served(url);

    let metrics = client()
        .get(format!("{url}/metrics"))
        .send()
        .unwrap()
        .text()
        .unwrap();
    for name in [
        "process_resident_memory_bytes",
        "process_cpu_seconds_total",
        "process_open_fds",
        "process_start_time_seconds",
    ] {
        let value: f64 = metrics
            .lines()
            .find_map(|l| l.strip_prefix(&format!("{name} ")))
            .unwrap_or_else(|| panic!("no {name} in /metrics"))
            .parse()
            .unwrap();
        assert!(value >= 0.0, "{name} {value}");
    }
    let resident: f64 = metrics
        .lines()
        .find_map(|l| l.strip_prefix("process_resident_memory_bytes "))
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        resident > 1e6,
        "a server with a model resides in more than 1 MB: {resident}"
    );
}
