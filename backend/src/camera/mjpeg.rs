//! MJPEG over HTTP (`multipart/x-mixed-replace`): one part per frame, each
//! with its own `Content-Type: image/jpeg` and `Content-Length`. Every
//! client is paced on its own, at most `MAX_FPS`; a client that reads
//! slowly is simply not polled by the server until it catches up, and then
//! gets the latest frame: it skips frames and never holds anything up.

use super::feed::Encoded;
use super::tap::StreamGuard;
use axum::body::Bytes;
use futures_util::Stream;
use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::watch;

/// The most frames a second any client gets.
pub const MAX_FPS: f64 = 15.0;

pub const BOUNDARY: &str = "comeback-frame";

pub fn content_type() -> String {
    format!("multipart/x-mixed-replace; boundary={BOUNDARY}")
}

/// One part: boundary, headers, the JPEG, CRLF.
pub fn part(e: &Encoded) -> Bytes {
    let head = format!(
        "--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\nX-Frame-Index: {}\r\nX-Frame-Time: {:.3}\r\n\r\n",
        e.jpeg.len(),
        e.index,
        e.stamp
    );
    let mut out = Vec::with_capacity(head.len() + e.jpeg.len() + 2);
    out.extend_from_slice(head.as_bytes());
    out.extend_from_slice(&e.jpeg);
    out.extend_from_slice(b"\r\n");
    Bytes::from(out)
}

struct State {
    rx: watch::Receiver<Option<Arc<Encoded>>>,
    interval: Duration,
    last: Option<tokio::time::Instant>,
    /// Keeps the loop capturing while the stream lives.
    _demand: StreamGuard,
}

/// The body of a stream of `rx`'s frames at most `fps` a second. The
/// first part goes out as soon as there is a frame.
pub fn stream(
    rx: watch::Receiver<Option<Arc<Encoded>>>,
    fps: f64,
    demand: StreamGuard,
) -> impl Stream<Item = Result<Bytes, Infallible>> {
    let state = State {
        rx,
        interval: Duration::from_secs_f64(1.0 / fps.clamp(0.1, MAX_FPS)),
        last: None,
        _demand: demand,
    };
    futures_util::stream::unfold(state, |mut s| async move {
        if let Some(t) = s.last {
            tokio::time::sleep_until(t + s.interval).await;
        }
        let frame = loop {
            // The encoder's end never closes while the server runs; if it
            // does, the stream ends.
            if s.rx.changed().await.is_err() {
                return None;
            }
            if let Some(f) = s.rx.borrow_and_update().clone() {
                break f;
            }
        };
        s.last = Some(tokio::time::Instant::now());
        Some((Ok(part(&frame)), s))
    })
}
