//! `AppState`: what every handler shares: the tokens and allowed hosts,
//! the live mission, the data folders, the camera feed and the pool for
//! heavy map work.

use crate::camera::CameraFeed;
use crate::live::Live;
use std::path::PathBuf;
use std::sync::Arc;

/// How long reading one imagery file may take (a 64 MiB GeoTIFF on a
/// loaded ground-station laptop), queueing included.
pub const IMAGERY_BUDGET: std::time::Duration = std::time::Duration::from_secs(60);

#[derive(Debug, Clone)]
pub struct AppState {
    /// The operator's token: everything.
    pub token: Arc<str>,
    /// The viewer's token: watching and the E-STOP (none: no viewers).
    pub viewer_token: Option<Arc<str>>,
    /// Names besides IP addresses and `localhost` that `Host` may carry.
    pub allowed_hosts: Arc<Vec<String>>,
    /// Served over TLS: the cookie gets `Secure`.
    pub tls: bool,
    pub live: Live,
    /// The latest telemetry as JSON, serialised once for all viewers.
    pub telemetry_json: tokio::sync::watch::Receiver<Arc<str>>,
    pub runs_dir: PathBuf,
    pub maps_dir: PathBuf,
    /// Serve the console from this folder instead of the embedded copy.
    pub web_dir: Option<PathBuf>,
    /// Calibration profiles (`<name>.toml`).
    pub calibration_dir: PathBuf,
    /// Camera frames, encoded once for every client.
    pub camera: CameraFeed,
    /// Map work (rasterise, preview, save, import, plan), off the async workers.
    pub heavy: super::heavy::HeavyPool,
    /// Offline imagery: the imagery folder (uploads go there), then the
    /// maps folder and the simulator's picture in `<runs>/imagery`.
    pub imagery: Arc<crate::imagery::Catalog>,
    /// Imagery decoding and re-projection: a pool of the same kind as
    /// `heavy` but its own, so a big picture being read never queues the
    /// Map Tool's previews past their budget.
    pub imagery_pool: super::heavy::HeavyPool,
}

impl AppState {
    /// Must be called inside a tokio runtime (it starts the telemetry
    /// serialiser and the frame encoder). Profiles go to `calibration/`
    /// unless `with_calibration_dir` says otherwise.
    pub fn new(
        token: &str,
        live: Live,
        runs_dir: PathBuf,
        maps_dir: PathBuf,
        web_dir: Option<PathBuf>,
    ) -> Self {
        let telemetry_json = crate::live::spawn_telemetry_json(&live);
        let camera = CameraFeed::spawn(live.frames.clone(), live.frame_demand.clone());
        let imagery = imagery_catalog(PathBuf::from("imagery"), &maps_dir, &runs_dir);
        Self {
            imagery,
            token: token.into(),
            viewer_token: None,
            allowed_hosts: Arc::new(Vec::new()),
            tls: false,
            live,
            telemetry_json,
            runs_dir,
            maps_dir,
            web_dir,
            calibration_dir: PathBuf::from("calibration"),
            camera,
            heavy: super::heavy::HeavyPool::default(),
            imagery_pool: super::heavy::HeavyPool::new(1, super::heavy::QUEUE, IMAGERY_BUDGET),
        }
    }

    pub fn with_calibration_dir(mut self, dir: PathBuf) -> Self {
        self.calibration_dir = dir;
        self
    }

    /// Where uploaded imagery goes (`<data-dir>/imagery`; `imagery/` unless
    /// told).
    pub fn with_imagery_dir(mut self, dir: PathBuf) -> Self {
        self.imagery = imagery_catalog(dir, &self.maps_dir, &self.runs_dir);
        self
    }

    pub fn with_viewer_token(mut self, token: Option<&str>) -> Self {
        self.viewer_token = token.map(Arc::from);
        self
    }

    pub fn with_allowed_hosts(mut self, hosts: Vec<String>) -> Self {
        self.allowed_hosts = Arc::new(hosts);
        self
    }

    pub fn with_tls(mut self, tls: bool) -> Self {
        self.tls = tls;
        self
    }
}

/// The imagery folders in the order a name is looked up: uploads first.
fn imagery_catalog(
    uploads: PathBuf,
    maps_dir: &std::path::Path,
    runs_dir: &std::path::Path,
) -> Arc<crate::imagery::Catalog> {
    Arc::new(crate::imagery::Catalog::new(vec![
        uploads,
        maps_dir.to_path_buf(),
        runs_dir.join("imagery"),
    ]))
}
