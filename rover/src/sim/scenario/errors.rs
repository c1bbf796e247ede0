//! Scenario errors, each naming the file, the field and, for a parse
//! error, the line and column; and the checks behind them.

use super::*;

/// A scenario that could not be loaded; every variant names the file, and
/// the field or line at fault.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: line {line}, column {column}: {message}")]
    Parse {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{file}: {field}: {message}")]
    Invalid {
        file: String,
        field: String,
        message: String,
    },
}

impl ScenarioError {
    /// The field a validation error is about (`gps.rate_hz`, `faults[0].kind`).
    pub fn field(&self) -> Option<&str> {
        match self {
            ScenarioError::Invalid { field, .. } => Some(field),
            _ => None,
        }
    }
}

/// 1-based line and column of a byte offset.
pub(super) fn line_and_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rfind('\n')
        .map_or(before.len(), |nl| before.len() - nl - 1)
        + 1;
    (line, column)
}

/// Collects the first validation failure, so checks read as a flat list.
pub(super) struct Validator<'a> {
    pub(super) file: &'a str,
    pub(super) error: Option<ScenarioError>,
}

impl Validator<'_> {
    pub(super) fn fail(&mut self, field: &str, message: String) {
        if self.error.is_none() {
            self.error = Some(ScenarioError::Invalid {
                file: self.file.to_string(),
                field: field.to_string(),
                message,
            });
        }
    }

    pub(super) fn range(&mut self, field: &str, value: f64, lo: f64, hi: f64) {
        if !value.is_finite() || value < lo || value > hi {
            self.fail(field, format!("{value} is out of range {lo}..={hi}"));
        }
    }

    pub(super) fn lat_lon(&mut self, section: &str, lat: f64, lon: f64) {
        self.lat_lon_named(
            &format!("{section}.lat"),
            &format!("{section}.lon"),
            lat,
            lon,
        );
    }

    pub(super) fn lat_lon_named(&mut self, lat_field: &str, lon_field: &str, lat: f64, lon: f64) {
        // UTM (the internal frame) covers -80..84 degrees of latitude.
        self.range(lat_field, lat, -80.0, 84.0);
        self.range(lon_field, lon, -180.0, 180.0);
    }

    pub(super) fn camera(&mut self, c: &CameraParams) {
        for (field, value) in [("camera.width", c.width), ("camera.height", c.height)] {
            if !(16..=4096).contains(&value) {
                self.fail(field, format!("{value} is out of range 16..=4096"));
            }
        }
        self.range("camera.hfov_deg", c.hfov_deg, 10.0, 170.0);
        self.range("camera.fps", c.fps, 0.1, 60.0);
        self.range("camera.mount_height_m", c.mount_height_m, 0.05, 5.0);
        self.range("camera.tilt_deg", c.tilt_deg, -45.0, 60.0);
        self.range("camera.noise_sigma", c.noise_sigma, 0.0, 64.0);
        self.range("camera.exposure", c.exposure, 0.01, 100.0);
        let [x0, y0, x1, y1] = c.patch_rect;
        if x0 >= x1 || y0 >= y1 || x1 > c.width || y1 > c.height {
            self.fail(
                "camera.patch_rect",
                format!(
                    "[{x0}, {y0}, {x1}, {y1}] is not a non-empty rectangle inside the {}x{} frame",
                    c.width, c.height
                ),
            );
        }
    }

    pub(super) fn fault(&mut self, i: usize, f: &Fault) {
        let field = |name: &str| format!("faults[{i}].{name}");
        self.range(&field("at_s"), f.at_s, 0.0, 86_400.0);
        if let Some(d) = f.duration_s {
            self.range(&field("duration_s"), d, 0.0, 86_400.0);
        }
        let allowed = match f.kind {
            FaultKind::Error | FaultKind::Silence => true,
            FaultKind::Stuck => matches!(f.device, FaultDevice::Gps | FaultDevice::Compass),
            FaultKind::Bias => f.device == FaultDevice::Compass,
        };
        if !allowed {
            self.fail(
                &field("kind"),
                format!("{:?} does not apply to {}", f.kind, f.device.name()).to_lowercase(),
            );
        }
        match (f.kind, f.value_deg) {
            (FaultKind::Bias, None) => {
                self.fail(&field("value_deg"), "bias needs value_deg".into())
            }
            (FaultKind::Bias, Some(d)) => self.range(&field("value_deg"), d, -360.0, 360.0),
            (_, Some(_)) => self.fail(
                &field("value_deg"),
                "only a bias fault takes value_deg".into(),
            ),
            (_, None) => {}
        }
    }
}
