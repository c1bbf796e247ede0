//! The encoder: one task that takes each frame the loop publishes, encodes
//! the variants somebody is subscribed to (plain, overlay, mask) once, on a
//! blocking thread, and offers each result in its own `watch` for every
//! client to share. Nobody subscribed: nothing is encoded. Frames that come
//! faster than `MAX_FPS` are skipped, so a fast camera or a sped-up
//! simulation cannot make the encoder busier than the clients can use.

use super::jpeg;
use super::mjpeg::MAX_FPS;
use super::overlay;
use super::tap::{FrameDemand, PublishedView};
use axum::body::Bytes;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::watch;

/// What a client asks to see.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The camera's frame as it is.
    Plain,
    /// With mask tint, blob boxes and the patch outline (`?overlay=1`).
    Overlay,
    /// The mask alone (`?view=mask`).
    Mask,
}

impl Variant {
    pub const ALL: [Variant; 3] = [Variant::Plain, Variant::Overlay, Variant::Mask];

    fn index(self) -> usize {
        self as usize
    }
}

/// One encoded frame.
#[derive(Debug)]
pub struct Encoded {
    pub jpeg: Bytes,
    /// The frame's index in the camera's stream and its mission time.
    pub index: u64,
    pub stamp: f64,
    /// When the loop published the frame (wall clock).
    pub published: Instant,
}

type Slot = watch::Sender<Option<Arc<Encoded>>>;

/// The server's handle on the encoder. Cheap to clone.
#[derive(Debug, Clone)]
pub struct CameraFeed {
    outs: Arc<[Slot; 3]>,
    frames: watch::Receiver<Option<Arc<PublishedView>>>,
    pub demand: Arc<FrameDemand>,
}

impl CameraFeed {
    /// Starts the encoder task (inside a tokio runtime).
    pub fn spawn(
        frames: watch::Receiver<Option<Arc<PublishedView>>>,
        demand: Arc<FrameDemand>,
    ) -> Self {
        let outs: Arc<[Slot; 3]> = Arc::new(std::array::from_fn(|_| watch::channel(None).0));
        tokio::spawn(encode_loop(frames.clone(), outs.clone()));
        Self {
            outs,
            frames,
            demand,
        }
    }

    /// Encoded frames of one variant; holding the receiver keeps it encoded.
    pub fn subscribe(&self, variant: Variant) -> watch::Receiver<Option<Arc<Encoded>>> {
        self.outs[variant.index()].subscribe()
    }

    /// The latest processed frame, if any.
    pub fn latest(&self) -> Option<Arc<PublishedView>> {
        self.frames.borrow().clone()
    }

    /// A receiver of processed frames (for the detection endpoint).
    pub fn frames(&self) -> watch::Receiver<Option<Arc<PublishedView>>> {
        self.frames.clone()
    }
}

/// Encodes `variant` of `p`.
pub fn encode(p: &PublishedView, variant: Variant) -> Result<Encoded, String> {
    let v = &p.view;
    let (w, h) = (v.frame.width(), v.frame.height());
    let jpeg = match variant {
        Variant::Plain => jpeg::encode_rgb(v.frame.pixels(), w, h)?,
        Variant::Overlay => jpeg::encode_rgb(&overlay::overlay(v), w, h)?,
        Variant::Mask => jpeg::encode_gray(&overlay::mask_image(v), w, h)?,
    };
    Ok(Encoded {
        jpeg: Bytes::from(jpeg),
        index: v.frame.index,
        stamp: v.stamp,
        published: p.at,
    })
}

async fn encode_loop(
    mut frames: watch::Receiver<Option<Arc<PublishedView>>>,
    outs: Arc<[Slot; 3]>,
) {
    let interval = Duration::from_secs_f64(1.0 / MAX_FPS);
    let mut last: Option<tokio::time::Instant> = None;
    // Ends when the mission's loop is gone; the last frames stay on offer.
    while frames.changed().await.is_ok() {
        let wanted: Vec<Variant> = Variant::ALL
            .into_iter()
            .filter(|v| outs[v.index()].receiver_count() > 0)
            .collect();
        if wanted.is_empty() {
            frames.borrow_and_update();
            continue;
        }
        if let Some(t) = last {
            tokio::time::sleep_until(t + interval).await;
        }
        let Some(p) = frames.borrow_and_update().clone() else {
            continue;
        };
        last = Some(tokio::time::Instant::now());
        let done = tokio::task::spawn_blocking(move || {
            wanted
                .into_iter()
                .map(|v| (v, encode(&p, v)))
                .collect::<Vec<_>>()
        })
        .await;
        let Ok(done) = done else {
            continue;
        };
        for (v, result) in done {
            match result {
                Ok(e) => {
                    outs[v.index()].send_replace(Some(Arc::new(e)));
                }
                Err(e) => tracing::warn!(target: "camera_feed", error = %e, "frame not encoded"),
            }
        }
    }
}
