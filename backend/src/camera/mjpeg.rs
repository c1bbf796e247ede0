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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::FrameDemand;
    use futures_util::StreamExt;
    use std::time::Instant;

    fn encoded(index: u64) -> Arc<Encoded> {
        Arc::new(Encoded {
            jpeg: Bytes::from_static(b"\xff\xd8jpeg\xff\xd9"),
            index,
            stamp: index as f64 / 100.0,
            published: Instant::now(),
        })
    }

    #[test]
    fn a_part_carries_its_type_and_length() {
        let p = part(&encoded(7));
        let text = String::from_utf8_lossy(&p);
        assert!(text
            .starts_with("--comeback-frame\r\nContent-Type: image/jpeg\r\nContent-Length: 8\r\n"));
        assert!(text.contains("X-Frame-Index: 7\r\n"));
        assert!(p.ends_with(b"\xff\xd8jpeg\xff\xd9\r\n"));
    }

    /// A camera at 100 frames a second (virtual time): the client gets at
    /// most `fps` of them each second, always the latest, and its stream
    /// holds the loop's demand until it is dropped.
    #[tokio::test(start_paused = true)]
    async fn each_client_is_paced_and_gets_the_latest_frame() {
        let (tx, rx) = watch::channel(None);
        let demand = Arc::new(FrameDemand::default());
        let camera = tokio::spawn(async move {
            for i in 0..300u64 {
                tx.send_replace(Some(encoded(i)));
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
            tx
        });
        for fps in [MAX_FPS, 4.0] {
            let mut s = Box::pin(stream(rx.clone(), fps, demand.stream()));
            assert_eq!(demand.streams(), 1);
            let start = tokio::time::Instant::now();
            let mut indices = Vec::new();
            while start.elapsed() < Duration::from_secs(1) {
                let p = s.next().await.expect("a part").expect("infallible");
                let text = String::from_utf8_lossy(&p).into_owned();
                let index: u64 = text
                    .split("X-Frame-Index: ")
                    .nth(1)
                    .and_then(|t| t.split("\r\n").next())
                    .and_then(|t| t.parse().ok())
                    .expect("index header");
                indices.push(index);
            }
            assert!(
                indices.len() as f64 <= fps + 1.0,
                "{fps} fps: {} parts in a second",
                indices.len()
            );
            assert!(indices.len() as f64 >= fps - 1.0, "{fps} fps: {indices:?}");
            // Frames in between are skipped, never queued.
            assert!(indices.windows(2).all(|w| w[1] > w[0]), "{indices:?}");
            drop(s);
            assert_eq!(demand.streams(), 0);
        }
        drop(camera);
    }
}
