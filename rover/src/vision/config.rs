//! Vision settings: where the sample patch sits in the image, how wide the
//! colour box around its statistics is, which blobs count, and the
//! calibration reference. `validate()` names the field that is wrong, so a
//! calibration file or a web request gets a message it can act on.

use super::patch::PatchStats;
use super::VisionError;
use serde::{Deserialize, Serialize};

/// A pixel rectangle: columns `x .. x + width`, rows `y .. y + height`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl Rect {
    pub fn new(x: u32, y: u32, width: u32, height: u32) -> Self {
        Self {
            x,
            y,
            width,
            height,
        }
    }

    /// One past the last column (u64 so a huge rect cannot overflow).
    pub fn right(&self) -> u64 {
        u64::from(self.x) + u64::from(self.width)
    }

    /// One past the last row.
    pub fn bottom(&self) -> u64 {
        u64::from(self.y) + u64::from(self.height)
    }

    pub fn contains(&self, x: u32, y: u32) -> bool {
        x >= self.x && u64::from(x) < self.right() && y >= self.y && u64::from(y) < self.bottom()
    }

    pub fn area(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }
}

/// How far around the patch's mean chromaticity a pixel may lie on one
/// channel: `max(sigmas * std, min_half_width)`. The minimum matters on a
/// clean patch, whose spread can be far narrower than the parachute's
/// folds and shading, and on a compressed frame: JPEG keeps colour at half
/// resolution and quantises it hardest, so a far parachute's few pixels
/// come out paler than the patch. The default 0.06 is what every shipped
/// config uses; on the vision set it finds 469 of 489 parachutes where
/// 0.04 found 460, with the same one false detection (`bench_vision`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelMargin {
    pub sigmas: f64,
    pub min_half_width: f64,
}

impl Default for ChannelMargin {
    fn default() -> Self {
        Self {
            sigmas: 3.0,
            min_half_width: 0.06,
        }
    }
}

/// Clean-up of the mask between segmentation and labelling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Morphology {
    None,
    /// Erode then dilate: removes specks smaller than 3x3 (sensor noise,
    /// glints) without shrinking what survives.
    #[default]
    Open3x3,
    /// Dilate then erode: fills pinholes and one-pixel cracks (parachute
    /// seams, cords) without growing the blob.
    Close3x3,
}

/// Everything the detector needs; `Default` is the thesis's Creative webcam
/// at 640x480 with the patch in the lower-right corner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VisionConfig {
    /// The frame size this configuration was made for; other sizes are
    /// refused because the patch rectangle would point elsewhere.
    pub frame_width: u32,
    pub frame_height: u32,
    /// Where the fabric sample appears in the image.
    pub patch: Rect,
    /// Box half-width on r = R/(R+G+B).
    pub margin_r: ChannelMargin,
    /// Box half-width on g = G/(R+G+B).
    pub margin_g: ChannelMargin,
    /// Pixels with R+G+B below this are never foreground: their
    /// chromaticity is mostly quantisation noise.
    pub min_brightness: u16,
    /// A pixel's R+G+B must lie within the patch's mean sum divided or
    /// multiplied by this. Loose on purpose (directional light makes the
    /// parachute brighter or darker than the patch); it only stops dark
    /// brown rocks and shadows that share the hue.
    pub max_brightness_ratio: f64,
    /// Blobs smaller than this (pixels) are dropped.
    pub min_area: u32,
    /// Blobs larger than this (pixels) are dropped.
    pub max_area: u32,
    pub morphology: Morphology,
    /// Rows above this one (the horizon and the hills beyond it) are never
    /// segmented: a landed parachute lies on the ground, and an orange
    /// patch on a distant hill once sent the 2007 rover home empty-handed.
    pub ignore_above_row: Option<u32>,
    /// Patch statistics captured at calibration, with the scene around it.
    pub reference: Option<PatchStats>,
    /// How far (largest per-channel change of ln(patch / scene), see
    /// `patch::drift`) the live patch may move from the reference before it
    /// is taken as shaded or occluded and the reference is used instead.
    pub max_patch_drift: f64,
    /// Fraction of patch pixels that must be above `min_brightness` for the
    /// live patch to be usable at all.
    pub min_patch_valid_fraction: f64,
    /// Keep the cleaned mask in each `Detection` (for overlays); off by
    /// default because it costs a copy per frame.
    pub keep_mask: bool,
}

impl Default for VisionConfig {
    fn default() -> Self {
        Self {
            frame_width: 640,
            frame_height: 480,
            patch: Rect::new(560, 400, 60, 60),
            margin_r: ChannelMargin::default(),
            margin_g: ChannelMargin::default(),
            min_brightness: 45,
            max_brightness_ratio: 4.0,
            min_area: 20,
            max_area: 640 * 480,
            morphology: Morphology::Open3x3,
            ignore_above_row: None,
            reference: None,
            max_patch_drift: 0.5,
            min_patch_valid_fraction: 0.5,
            keep_mask: false,
        }
    }
}

fn invalid(field: &str, message: String) -> VisionError {
    VisionError::Config {
        field: field.to_string(),
        message,
    }
}

fn positive(field: &str, v: f64) -> Result<(), VisionError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be a positive number, got {v}"),
        ))
    }
}

impl VisionConfig {
    /// Parses a TOML calibration file and validates it.
    pub fn from_toml(text: &str) -> Result<Self, VisionError> {
        let cfg: VisionConfig = toml::from_str(text).map_err(|e| VisionError::Parse {
            message: e.to_string().trim_end().to_string(),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every value; the error names the first bad field.
    pub fn validate(&self) -> Result<(), VisionError> {
        if self.frame_width == 0 || self.frame_width > 16384 {
            return Err(invalid(
                "frame_width",
                format!("must be 1..=16384, got {}", self.frame_width),
            ));
        }
        if self.frame_height == 0 || self.frame_height > 16384 {
            return Err(invalid(
                "frame_height",
                format!("must be 1..=16384, got {}", self.frame_height),
            ));
        }
        let p = &self.patch;
        if p.width == 0 || p.height == 0 {
            return Err(invalid(
                "patch",
                format!("is empty ({}x{})", p.width, p.height),
            ));
        }
        if p.right() > u64::from(self.frame_width) || p.bottom() > u64::from(self.frame_height) {
            return Err(invalid(
                "patch",
                format!(
                    "x {}..{}, y {}..{} is not inside the {}x{} frame",
                    p.x,
                    p.right(),
                    p.y,
                    p.bottom(),
                    self.frame_width,
                    self.frame_height
                ),
            ));
        }
        for (name, m) in [("margin_r", &self.margin_r), ("margin_g", &self.margin_g)] {
            positive(&format!("{name}.sigmas"), m.sigmas)?;
            positive(&format!("{name}.min_half_width"), m.min_half_width)?;
            if m.min_half_width >= 0.5 {
                return Err(invalid(
                    &format!("{name}.min_half_width"),
                    format!(
                        "{} would accept every colour (chromaticity spans 0..1)",
                        m.min_half_width
                    ),
                ));
            }
        }
        if self.min_brightness > 765 {
            return Err(invalid(
                "min_brightness",
                format!(
                    "is a sum of three 8-bit channels (0..=765), got {}",
                    self.min_brightness
                ),
            ));
        }
        if !(self.max_brightness_ratio.is_finite() && self.max_brightness_ratio >= 1.0) {
            return Err(invalid(
                "max_brightness_ratio",
                format!("must be at least 1, got {}", self.max_brightness_ratio),
            ));
        }
        if self.min_area == 0 {
            return Err(invalid("min_area", "must be at least 1".to_string()));
        }
        if self.min_area > self.max_area {
            return Err(invalid(
                "min_area",
                format!("{} is above max_area {}", self.min_area, self.max_area),
            ));
        }
        if let Some(row) = self.ignore_above_row {
            if row >= self.frame_height {
                return Err(invalid(
                    "ignore_above_row",
                    format!(
                        "{row} would ignore the whole {}-row frame",
                        self.frame_height
                    ),
                ));
            }
        }
        positive("max_patch_drift", self.max_patch_drift)?;
        let f = self.min_patch_valid_fraction;
        if !(f.is_finite() && f > 0.0 && f <= 1.0) {
            return Err(invalid(
                "min_patch_valid_fraction",
                format!("must be in (0, 1], got {f}"),
            ));
        }
        if let Some(r) = &self.reference {
            r.validate()
                .map_err(|(field, message)| invalid(&format!("reference.{field}"), message))?;
        }
        Ok(())
    }
}
