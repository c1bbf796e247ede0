//! The camera as the ground station serves it: frames leave the control
//! loop through a `watch` (`tap`), are encoded once per frame for every
//! client on the server's own threads (`feed`, `jpeg`, with the overlays
//! drawn by `overlay`), and go out as single JPEGs or MJPEG streams
//! (`mjpeg`), each client paced on its own.

pub mod feed;
pub mod jpeg;
pub mod mjpeg;
pub mod overlay;
pub mod tap;

pub use feed::{CameraFeed, Encoded, Variant};
pub use tap::{FrameDemand, PublishedView, StreamGuard};
