//! An in-memory transport for the protocol tests: what the driver writes
//! goes to a responder (a closure playing the device), what the responder
//! or the test feeds comes back on reads. An empty input reads as the
//! port's timeout, and the link can be broken to play a pulled cable.

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

type Responder = Box<dyn FnMut(&[u8]) -> Vec<u8> + Send>;

#[derive(Default)]
struct Shared {
    input: Mutex<VecDeque<u8>>,
    written: Mutex<Vec<u8>>,
    broken: AtomicBool,
}

/// The driver's end.
pub struct Scripted {
    shared: Arc<Shared>,
    responder: Responder,
}

impl std::fmt::Debug for Scripted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scripted").finish_non_exhaustive()
    }
}

/// The test's end.
#[derive(Clone)]
pub struct ScriptCtl {
    shared: Arc<Shared>,
}

impl Scripted {
    pub fn new(responder: impl FnMut(&[u8]) -> Vec<u8> + Send + 'static) -> (Self, ScriptCtl) {
        let shared = Arc::new(Shared::default());
        (
            Self {
                shared: Arc::clone(&shared),
                responder: Box::new(responder),
            },
            ScriptCtl { shared },
        )
    }
}

impl ScriptCtl {
    /// Bytes the device sends on its own.
    pub fn feed(&self, bytes: &[u8]) {
        self.shared
            .input
            .lock()
            .expect("input")
            .extend(bytes.iter().copied());
    }

    /// Everything the driver has written so far.
    pub fn written(&self) -> Vec<u8> {
        self.shared.written.lock().expect("written").clone()
    }

    pub fn clear_written(&self) {
        self.shared.written.lock().expect("written").clear();
    }

    /// From now on every read and write fails, as on a pulled cable.
    pub fn break_link(&self) {
        self.shared.broken.store(true, Ordering::SeqCst);
    }
}

impl Read for Scripted {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.shared.broken.load(Ordering::SeqCst) {
            return Err(io::Error::new(io::ErrorKind::BrokenPipe, "cable pulled"));
        }
        let mut input = self.shared.input.lock().expect("input");
        if input.is_empty() {
            drop(input);
            // What a port does when nothing comes within its timeout
            // (shortened: the tests' timeouts are counted in turns).
            std::thread::sleep(Duration::from_millis(1));
            return Err(io::ErrorKind::TimedOut.into());
        }
        let n = buf.len().min(input.len());
        for (slot, b) in buf.iter_mut().zip(input.drain(..n)) {
            *slot = b;
        }
        Ok(n)
    }
}

impl Write for Scripted {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.shared.broken.load(Ordering::SeqCst) {
            return Err(io::Error::new(io::ErrorKind::BrokenPipe, "cable pulled"));
        }
        self.shared
            .written
            .lock()
            .expect("written")
            .extend_from_slice(buf);
        let reply = (self.responder)(buf);
        self.shared.input.lock().expect("input").extend(reply);
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// What a 7E1 line looks like to a port set to 8N1: every character with
/// an odd number of one bits gains the even-parity bit as its high bit.
pub fn as_7e1_read_as_8n1(bytes: &[u8]) -> Vec<u8> {
    bytes
        .iter()
        .map(|b| {
            if b.count_ones() % 2 == 1 {
                b | 0x80
            } else {
                *b
            }
        })
        .collect()
}
