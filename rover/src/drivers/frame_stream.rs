//! A camera served by another process (`ffmpeg -f rawvideo -pix_fmt rgb24`
//! from a V4L2 device, a simulator, a recording): raw RGB frames of the
//! `[vision]` frame size over a Unix socket (the driver connects) or a FIFO
//! (the driver reads). The thread keeps only the newest whole frame, so a
//! camera faster than the controller costs nothing; no frame for the
//! timeout (2 s) is a timeout, and the stream is reconnected every second.

use super::device_thread::{Exchange, Turn};
use super::link_stats::LinkStats;
use super::serial::{io_error, read_some, READ_SLICE};
use crate::devices::{DeviceError, DeviceErrorKind, Frame};
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::os::unix::net::UnixStream;
use std::sync::Arc;
use std::time::{Duration, Instant};

const DEVICE: &str = "blobfinder";
/// The default silence limit.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(2);
/// One turn reads for at most this long, so a fast stream still lets the
/// thread hand over frames and see a stop.
const TURN_BUDGET: Duration = Duration::from_millis(50);

/// Where the frames come from.
#[derive(Debug)]
pub enum FrameSource {
    Socket(UnixStream),
    Fifo(File),
}

impl Read for FrameSource {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self {
            FrameSource::Socket(s) => s.read(buf),
            FrameSource::Fifo(f) => match f.read(buf) {
                // Opened non-blocking (a FIFO would otherwise block the open
                // until a writer came): wait a little, as a port would.
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    std::thread::sleep(Duration::from_millis(2));
                    Err(e)
                }
                other => other,
            },
        }
    }
}

impl Write for FrameSource {
    fn write(&mut self, _: &[u8]) -> io::Result<usize> {
        Err(io::Error::new(
            io::ErrorKind::Unsupported,
            "a camera stream is read only",
        ))
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// Connects to the socket or opens the FIFO at `path`.
pub fn open_frame_source(path: &str) -> Result<FrameSource, DeviceError> {
    let io = |what: &str, e: io::Error| io_error(DEVICE, &format!("{what} {path}"), &e);
    let meta = std::fs::metadata(path).map_err(|e| io("cannot open", e))?;
    let kind = meta.file_type();
    if kind.is_socket() {
        let s = UnixStream::connect(path).map_err(|e| io("cannot connect to", e))?;
        s.set_read_timeout(Some(READ_SLICE))
            .map_err(|e| io("cannot set a read timeout on", e))?;
        Ok(FrameSource::Socket(s))
    } else if kind.is_fifo() {
        let f = OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(path)
            .map_err(|e| io("cannot open", e))?;
        Ok(FrameSource::Fifo(f))
    } else {
        Err(DeviceError::new(
            DEVICE,
            DeviceErrorKind::Io,
            format!("{path} is neither a Unix socket nor a FIFO"),
        ))
    }
}

/// The stream core, generic over its transport.
#[derive(Debug)]
pub struct FrameStream<T> {
    io: Option<T>,
    width: u32,
    height: u32,
    frame: Vec<u8>,
    filled: usize,
    index: u64,
    timeout: Duration,
    last_frame: Instant,
    stats: Arc<LinkStats>,
}

impl<T: Read + Write + Send + 'static> FrameStream<T> {
    pub fn new(
        transport: T,
        width: u32,
        height: u32,
        stats: Arc<LinkStats>,
        timeout: Duration,
    ) -> Self {
        let len = width as usize * height as usize * 3;
        Self {
            io: Some(transport),
            width,
            height,
            frame: vec![0; len],
            filled: 0,
            index: 0,
            timeout,
            last_frame: Instant::now(),
            stats,
        }
    }
}

impl<T: Read + Write + Send + 'static> Exchange for FrameStream<T> {
    type Transport = T;
    type Command = ();
    type Reading = Frame;

    fn attach(&mut self, transport: T, now: Instant) {
        self.io = Some(transport);
        // A frame cut off by the old connection would shift every later one.
        self.stats.discard(self.filled);
        self.filled = 0;
        self.last_frame = now;
    }

    fn detach(&mut self) {
        self.io = None;
    }

    fn turn(&mut self, _: Option<()>, now: Instant) -> Result<Turn<Frame>, DeviceError> {
        let io = self
            .io
            .as_mut()
            .ok_or_else(|| DeviceError::new(DEVICE, DeviceErrorKind::Io, "stream closed"))?;
        let started = Instant::now();
        let mut newest = None;
        while started.elapsed() < TURN_BUDGET {
            let n = read_some(io, &mut self.frame[self.filled..])
                .map_err(|e| io_error(DEVICE, "read", &e))?;
            if n == 0 {
                break;
            }
            self.filled += n;
            if self.filled == self.frame.len() {
                let pixels = std::mem::replace(&mut self.frame, vec![0; self.filled]);
                self.filled = 0;
                if newest.is_some() {
                    // Overtaken by a newer one before anyone looked.
                    self.stats.ignore();
                }
                newest = Some(pixels);
                self.stats.good();
            }
        }
        match newest {
            Some(pixels) => {
                self.last_frame = now;
                let frame =
                    Frame::from_rgb(self.width, self.height, pixels, self.index).map_err(|e| {
                        DeviceError::new(DEVICE, DeviceErrorKind::Protocol, e.to_string())
                    })?;
                self.index += 1;
                Ok(Turn::Reading {
                    value: frame,
                    valid: true,
                })
            }
            None if now.saturating_duration_since(self.last_frame) > self.timeout => {
                Err(DeviceError::new(
                    DEVICE,
                    DeviceErrorKind::Timeout,
                    format!(
                        "no {}x{} frame for {:.1} s",
                        self.width,
                        self.height,
                        self.timeout.as_secs_f64()
                    ),
                ))
            }
            None => Ok(Turn::Quiet),
        }
    }

    fn idle(&self, _now: Instant) -> Duration {
        Duration::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::net::UnixListener;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("comeback-frames-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn turn_until_frame(s: &mut FrameStream<FrameSource>) -> Frame {
        for _ in 0..500 {
            if let Turn::Reading { value, .. } = s.turn(None, Instant::now()).unwrap() {
                return value;
            }
        }
        panic!("no frame");
    }

    #[test]
    fn socket_frames_arrive_whole_and_only_the_newest_is_kept() {
        let dir = scratch("socket");
        let path = dir.join("cam.sock");
        let listener = UnixListener::bind(&path).unwrap();
        let writer = std::thread::spawn(move || {
            let (mut conn, _) = listener.accept().unwrap();
            // Three 4x2 frames in one go, then half of a fourth.
            let mut bytes = Vec::new();
            for shade in [10u8, 20, 30] {
                bytes.extend(vec![shade; 4 * 2 * 3]);
            }
            bytes.extend(vec![40u8; 12]);
            conn.write_all(&bytes).unwrap();
            conn
        });
        let source = open_frame_source(path.to_str().unwrap()).unwrap();
        let stats = Arc::new(LinkStats::new());
        let mut s = FrameStream::new(source, 4, 2, Arc::clone(&stats), DEFAULT_TIMEOUT);
        let conn = writer.join().unwrap();
        let f = turn_until_frame(&mut s);
        assert_eq!((f.width(), f.height()), (4, 2));
        assert_eq!(f.get(3, 1), Some([30, 30, 30]), "the newest whole frame");
        let snap = stats.snapshot();
        assert_eq!((snap.good, snap.ignored), (3, 2));
        // The writer goes away: the end of the stream is an I/O error.
        drop(conn);
        let mut end = None;
        for _ in 0..100 {
            if let Err(e) = s.turn(None, Instant::now()) {
                end = Some(e);
                break;
            }
        }
        assert_eq!(end.expect("hung up").kind(), DeviceErrorKind::Io);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn fifo_frames_arrive_and_silence_is_a_timeout() {
        let dir = scratch("fifo");
        let path = dir.join("cam.fifo");
        nix::unistd::mkfifo(&path, nix::sys::stat::Mode::S_IRWXU).unwrap();
        let source = open_frame_source(path.to_str().unwrap()).unwrap();
        let mut writer = OpenOptions::new().write(true).open(&path).unwrap();
        let mut s = FrameStream::new(source, 2, 2, Arc::new(LinkStats::new()), DEFAULT_TIMEOUT);
        writer.write_all(&[7u8; 12]).unwrap();
        assert_eq!(turn_until_frame(&mut s).get(1, 1), Some([7, 7, 7]));
        let later = Instant::now() + Duration::from_secs(3);
        let e = s.turn(None, later).unwrap_err();
        assert_eq!(e.kind(), DeviceErrorKind::Timeout);
        assert!(e.message.contains("2x2"), "{e}");
        drop(writer);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_plain_file_or_nothing_is_refused_at_open() {
        let dir = scratch("plain");
        let file = dir.join("frames.raw");
        std::fs::write(&file, b"rgb").unwrap();
        let e = open_frame_source(file.to_str().unwrap()).unwrap_err();
        assert!(
            e.message.contains("neither a Unix socket nor a FIFO"),
            "{e}"
        );
        let e = open_frame_source(dir.join("missing").to_str().unwrap()).unwrap_err();
        assert_eq!(e.kind(), DeviceErrorKind::Io);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
