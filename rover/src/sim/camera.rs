//! The simulated camera: a pinhole on the rover's mast that renders the
//! world (see `render`) only when `capture` is called, at most at its frame
//! rate. Frame k is due at k / fps seconds of mission time; a capture
//! returns the latest due frame it has not returned yet, so a slow consumer
//! skips frames rather than falling behind. Noise comes from (seed, frame
//! index), so watching or not watching never changes the rest of the run.

use super::faults::{injected_error, Availability};
use super::render::{RenderTruth, Renderer, SceneSetup};
use super::scenario::{CameraOptions, CameraParams, FaultDevice, LightingParams};
use super::SimWorld;
use crate::devices::{Camera, DeviceError, Frame, MissionTime, Reading};

/// The camera-related parts of a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraSetup {
    pub camera: CameraParams,
    pub lighting: LightingParams,
    pub options: CameraOptions,
    pub seed: u64,
}

#[derive(Debug)]
pub struct SimCamera {
    world: SimWorld,
    setup: CameraSetup,
    renderer: Renderer,
    last_index: Option<u64>,
    last_truth: Option<RenderTruth>,
}

impl SimCamera {
    pub fn new(world: SimWorld, setup: CameraSetup) -> Self {
        Self {
            world,
            renderer: Renderer::new(&setup.camera, setup.seed),
            setup,
            last_index: None,
            last_truth: None,
        }
    }

    /// What the last returned frame really showed.
    pub fn last_truth(&self) -> Option<&RenderTruth> {
        self.last_truth.as_ref()
    }

    /// The scene as the world stands now.
    pub fn scene(&self) -> SceneSetup {
        let s = self.world.lock();
        let (we, wn) = s.wind.velocity();
        let on_ground = s.cansat.landed && !s.cansat.carried && !s.arm.gripping;
        let (mut camera, mut lighting) = (self.setup.camera, self.setup.lighting);
        if s.field_on() {
            // The sun moves and clouds pass; a fixed-gain camera sees it.
            let (light, brightness) = s.field.light_at(lighting, s.time());
            lighting = light;
            camera.exposure *= brightness;
        }
        SceneSetup {
            camera,
            lighting,
            options: self.setup.options,
            rover: s.rover.position,
            heading: s.rover.heading,
            cansat: on_ground.then_some(s.cansat.position),
            wind_mps: we.hypot(wn),
        }
    }
}

impl Camera for SimCamera {
    fn capture(&mut self, now: MissionTime) -> Result<Option<Reading<Frame>>, DeviceError> {
        self.world.step_to(now);
        let t = self.world.time();
        match self
            .world
            .lock()
            .faults
            .availability(FaultDevice::Camera, t)
        {
            Availability::Error => return Err(injected_error(FaultDevice::Camera, t)),
            Availability::Silent => return Ok(None),
            Availability::Normal => {}
        }
        let index = ((t + 1e-9) * self.setup.camera.fps).floor() as u64;
        if self.last_index.is_some_and(|last| index <= last) {
            return Ok(None);
        }
        let scene = self.scene();
        let (frame, truth) = self.renderer.render(&scene, index);
        tracing::trace!(target: "camera", index, t, area = truth.parachute_area_px, "frame rendered");
        self.last_index = Some(index);
        self.last_truth = Some(truth);
        Ok(Some(Reading::valid(frame, t)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Point;
    use crate::sim::test_support::{white_lake, zone};

    fn world_with_chute_ahead() -> SimWorld {
        let w = SimWorld::new(&white_lake(), 5, zone());
        let t = w.truth();
        // White Lake's rover starts facing North: 15 m ahead.
        w.place_cansat(Point::new(t.rover.x, t.rover.y + 15.0));
        w
    }

    #[test]
    fn frames_come_at_the_configured_rate_only() {
        let w = world_with_chute_ahead();
        let mut cam = w.open_camera();
        let mut got = Vec::new();
        // Polled at 50 Hz for 2 s: 10 fps gives 20 frames (indices 0..=19).
        for k in 0..100 {
            let now = k as f64 * 0.02;
            if let Some(r) = cam.capture(now).expect("camera ok") {
                got.push((r.value.index, r.stamp));
            }
        }
        assert_eq!(got.len(), 20, "{got:?}");
        assert!(got.iter().enumerate().all(|(i, (idx, _))| *idx == i as u64));
        // Polled slowly it skips frames rather than queueing them.
        let mut slow = w.open_camera();
        let a = slow.capture(3.0).expect("ok").expect("frame");
        assert!(slow.capture(3.05).expect("ok").is_none());
        let b = slow.capture(3.55).expect("ok").expect("frame");
        assert_eq!((a.value.index, b.value.index), (30, 35));
    }

    #[test]
    fn two_worlds_with_one_seed_see_the_same_frames_and_watching_changes_nothing() {
        let (a, b) = (world_with_chute_ahead(), world_with_chute_ahead());
        let (mut ca, mut cb) = (a.open_camera(), b.open_camera());
        let fa = ca.capture(1.0).expect("ok").expect("frame");
        let fb = cb.capture(1.0).expect("ok").expect("frame");
        assert_eq!(fa.value, fb.value);
        // A third world nobody watches ends up in the same state.
        let c = world_with_chute_ahead();
        for k in 0..50 {
            let _ = ca.capture(1.0 + k as f64 * 0.1);
        }
        c.step_to(a.time());
        assert_eq!(a.truth(), c.truth());
    }

    #[test]
    fn a_camera_fault_fails_captures_until_it_ends() {
        use crate::sim::{Fault, FaultKind};
        let mut scenario = white_lake();
        scenario.faults.push(Fault {
            device: FaultDevice::Camera,
            at_s: 1.0,
            duration_s: Some(1.0),
            kind: FaultKind::Error,
            value_deg: None,
        });
        scenario.faults.push(Fault {
            device: FaultDevice::Camera,
            at_s: 3.0,
            duration_s: Some(1.0),
            kind: FaultKind::Silence,
            value_deg: None,
        });
        let w = SimWorld::new(&scenario, 5, zone());
        let mut cam = w.open_camera();
        assert!(cam.capture(0.5).expect("before the fault").is_some());
        let e = cam.capture(1.5).expect_err("cable pulled");
        assert_eq!(e.device, "camera");
        assert!(cam.capture(2.5).expect("back").is_some());
        assert!(cam.capture(3.5).expect("silent, not failed").is_none());
        assert!(cam.capture(4.5).expect("back again").is_some());
    }

    #[test]
    fn the_parachute_ahead_is_in_the_truth() {
        let w = world_with_chute_ahead();
        let mut cam = SimCamera::new(w.clone(), w.camera_setup());
        cam.capture(0.0).expect("ok").expect("frame");
        let truth = cam.last_truth().expect("truth");
        assert!(truth.parachute_area_px > 100, "{truth:?}");
        let (cx, _) = truth.parachute_centroid.expect("centroid");
        assert!((cx - 319.5).abs() < 5.0, "{cx}");
    }

    #[test]
    fn short_game_starts_with_the_parachute_landed_at_the_edge_of_view() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/short_game.toml");
        let scenario = crate::sim::Scenario::load(&path).expect("short_game.toml loads");
        let w = SimWorld::new(&scenario, scenario.seed, zone());
        let truth = w.truth();
        assert!(truth.cansat_landed);
        let d = truth.rover.distance(truth.cansat);
        assert!((d - 20.0).abs() < 0.5, "{d} m");
        let right = crate::geo::wrap_angle(truth.heading - truth.rover.heading_to(truth.cansat));
        assert!(
            (right.to_degrees() - 31.0).abs() < 2.5,
            "{} deg",
            right.to_degrees()
        );
        let mut cam = SimCamera::new(w.clone(), w.camera_setup());
        cam.capture(0.0).expect("ok").expect("frame");
        let seen = cam.last_truth().expect("truth").parachute_area_px;
        // Turned towards it, the rover sees it in the middle.
        let mut scene = cam.scene();
        scene.heading -= right;
        let (_, t) = crate::sim::render_scene(&scene, 0, 1);
        let (cx, _) = t.parachute_centroid.expect("facing it");
        assert!((cx - 319.5).abs() < 4.0, "{cx}");
        assert!(
            t.parachute_area_px > seen + 50,
            "{seen} at the edge, {} facing it",
            t.parachute_area_px
        );
    }
}
