//! A camera served as docs/devices.md's `frame_stream` expects: raw RGB
//! frames (`width x height x 3` bytes, rows top to bottom, nothing
//! between frames) on a Unix socket. It listens, accepts the driver's
//! connection, and writes each new frame its source produces. A client
//! that goes away (or stalls for `WRITE_TIMEOUT`) is dropped and the next
//! one accepted; a newer client replaces an older one. Frames are only
//! asked of the source while someone watches, so an unwatched camera
//! costs nothing.
//!
//! Every frame is written whole or the client is dropped: a raw stream
//! has no markers, and a frame cut short would shift every later one.

use rover::devices::Frame;
use std::io::{self, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often the source is polled for a new frame (and new clients
/// looked for).
const POLL: Duration = Duration::from_millis(10);
/// A client that takes longer than this to take a frame is dropped.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(3);

/// Where frames come from: `poll` returns a frame when a new one is due.
pub trait FrameSource: Send + 'static {
    fn poll(&mut self) -> Option<Frame>;
}

/// A test pattern at a fixed rate (the newest frame when polled late):
/// frame k is filled with a colour that
/// encodes k, so a client can tell frames apart and see none was cut.
#[derive(Debug)]
pub struct TestPattern {
    width: u32,
    height: u32,
    period: Duration,
    started: std::time::Instant,
    next: u64,
}

impl TestPattern {
    pub fn new(width: u32, height: u32, fps: f64) -> Self {
        Self {
            width,
            height,
            period: Duration::from_secs_f64(1.0 / fps),
            started: std::time::Instant::now(),
            next: 0,
        }
    }

    /// The colour of frame `index`.
    pub fn colour(index: u64) -> [u8; 3] {
        [(index % 251) as u8, ((index / 251) % 251) as u8, 0x5A]
    }
}

impl FrameSource for TestPattern {
    fn poll(&mut self) -> Option<Frame> {
        // The newest due frame; frames nobody asked for are skipped.
        let index = (self.started.elapsed().as_secs_f64() / self.period.as_secs_f64()) as u64;
        if index < self.next {
            return None;
        }
        self.next = index + 1;
        Some(Frame::filled(
            self.width,
            self.height,
            Self::colour(index),
            index,
        ))
    }
}

#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StreamStats {
    pub clients_accepted: u32,
    pub clients_dropped: u32,
    pub frames_sent: u64,
    pub connected: bool,
}

/// A running camera stream; dropping it stops the thread and removes the
/// socket.
#[derive(Debug)]
pub struct CameraStream {
    path: PathBuf,
    stop: Arc<AtomicBool>,
    stats: Arc<Mutex<StreamStats>>,
    thread: Option<JoinHandle<()>>,
}

impl CameraStream {
    /// Listens on `path` (replacing a stale socket file).
    pub fn spawn(path: &Path, source: Box<dyn FrameSource>) -> io::Result<Self> {
        let _ = std::fs::remove_file(path);
        let listener = UnixListener::bind(path)?;
        listener.set_nonblocking(true)?;
        let stop = Arc::new(AtomicBool::new(false));
        let stats = Arc::new(Mutex::new(StreamStats::default()));
        let thread = std::thread::Builder::new()
            .name("emu-camera".into())
            .spawn({
                let (stop, stats) = (stop.clone(), stats.clone());
                move || serve(listener, source, &stop, &stats)
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            stop,
            stats,
            thread: Some(thread),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn stats(&self) -> StreamStats {
        self.stats.lock().map(|s| s.clone()).unwrap_or_default()
    }

    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

impl Drop for CameraStream {
    fn drop(&mut self) {
        self.stop();
    }
}

fn update(stats: &Mutex<StreamStats>, f: impl FnOnce(&mut StreamStats)) {
    if let Ok(mut s) = stats.lock() {
        f(&mut s);
    }
}

fn serve(
    listener: UnixListener,
    mut source: Box<dyn FrameSource>,
    stop: &AtomicBool,
    stats: &Mutex<StreamStats>,
) {
    let mut client: Option<UnixStream> = None;
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, _)) => {
                if stream.set_nonblocking(false).is_ok()
                    && stream.set_write_timeout(Some(WRITE_TIMEOUT)).is_ok()
                {
                    if client.replace(stream).is_some() {
                        update(stats, |s| s.clients_dropped += 1);
                    }
                    update(stats, |s| {
                        s.clients_accepted += 1;
                        s.connected = true;
                    });
                }
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
            Err(_) => {}
        }
        if let Some(stream) = client.as_mut() {
            if let Some(frame) = source.poll() {
                if stream.write_all(frame.pixels()).is_ok() {
                    update(stats, |s| s.frames_sent += 1);
                } else {
                    client = None;
                    update(stats, |s| {
                        s.clients_dropped += 1;
                        s.connected = false;
                    });
                }
            }
        }
        std::thread::sleep(POLL);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulators::test_support::scratch;
    use std::io::Read;

    fn read_frame(s: &mut UnixStream, size: usize) -> Vec<u8> {
        let mut buf = vec![0u8; size];
        s.read_exact(&mut buf).expect("a whole frame");
        buf
    }

    fn index_of(frame: &[u8]) -> u64 {
        u64::from(frame[0]) + 251 * u64::from(frame[1])
    }

    fn wait_for(stream: &CameraStream, what: impl Fn(&StreamStats) -> bool) {
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        while !what(&stream.stats()) {
            assert!(
                std::time::Instant::now() < deadline,
                "timed out waiting for the stream: {:?}",
                stream.stats()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    #[test]
    fn serves_whole_frames_in_order_and_survives_the_client_coming_back() {
        let dir = scratch("camera");
        let (w, h) = (64, 48);
        let size = (w * h * 3) as usize;
        let stream = CameraStream::spawn(
            &dir.join("camera.sock"),
            Box::new(TestPattern::new(w, h, 20.0)),
        )
        .expect("listening");
        let mut a = UnixStream::connect(stream.path()).expect("connect");
        a.set_read_timeout(Some(Duration::from_secs(10)))
            .expect("timeout");
        let first = read_frame(&mut a, size);
        let k = index_of(&first);
        assert!(
            first.chunks(3).all(|p| p == TestPattern::colour(k)),
            "one colour per frame"
        );
        let second = read_frame(&mut a, size);
        let k2 = index_of(&second);
        assert!(k2 > k, "frame {k2} after {k}");
        assert!(
            second.chunks(3).all(|p| p == TestPattern::colour(k2)),
            "whole"
        );
        // The client goes away; the stream notices and takes the next one.
        drop(a);
        wait_for(&stream, |s| !s.connected);
        let mut b = UnixStream::connect(stream.path()).expect("reconnect");
        b.set_read_timeout(Some(Duration::from_secs(10)))
            .expect("timeout");
        let again = read_frame(&mut b, size);
        let k3 = index_of(&again);
        assert!(
            again.chunks(3).all(|p| p == TestPattern::colour(k3)),
            "aligned on a frame"
        );
        assert!(k3 > k2, "a newer frame: {k3} after {k2}");
        // Counted once written, which may be just after the client read it.
        wait_for(&stream, |s| s.frames_sent >= 3);
        let s = stream.stats();
        assert_eq!((s.clients_accepted, s.clients_dropped), (2, 1));
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn no_frames_are_made_while_nobody_watches() {
        struct Counting(Arc<Mutex<u32>>);
        impl FrameSource for Counting {
            fn poll(&mut self) -> Option<Frame> {
                *self.0.lock().expect("count") += 1;
                Some(Frame::filled(4, 4, [1, 2, 3], 0))
            }
        }
        let dir = scratch("camera-idle");
        let polls = Arc::new(Mutex::new(0));
        let stream = CameraStream::spawn(&dir.join("cam.sock"), Box::new(Counting(polls.clone())))
            .expect("listening");
        std::thread::sleep(Duration::from_millis(200));
        assert_eq!(*polls.lock().expect("count"), 0);
        let mut c = UnixStream::connect(stream.path()).expect("connect");
        c.set_read_timeout(Some(Duration::from_secs(10)))
            .expect("timeout");
        assert_eq!(read_frame(&mut c, 48)[..3], [1, 2, 3]);
        drop(stream);
        assert!(!dir.join("cam.sock").exists(), "the socket is removed");
        let _ = std::fs::remove_dir_all(dir);
    }
}
