//! The harder world of the `field` profile: what made White Lake harder
//! than the nominal simulation (thesis chapter 4), each behind a scenario
//! field in `[field]` whose default is off, so the nominal scenarios run
//! exactly as they did before this existed.
//!
//! Two parts:
//! - [`FieldParams`]: the `[field]` section, and [`drawn_for_seed`], which
//!   turns the per-seed draws (wind, sun, camera tilt, hill blob, fault
//!   times, canopy offset) into an ordinary scenario before the world is
//!   built;
//! - [`FieldModel`]: what changes during a run (compass declination,
//!   convergence, tilt and motor errors and resets; GPS multipath, quality
//!   and outages; terrain slope and slip; clouds and the moving sun; grasp
//!   success; canopy drag; basket sensor faults; the CanSat's first fix),
//!   asked by the world as it steps.
//!
//! Every draw comes from streams of its own (`rng::field_stream`), never
//! from the nominal components' streams, so turning one realism on changes
//! neither the nominal streams nor the other realisms' draws.

mod model;
mod params;

pub use model::{aim_fraction, BasketFault, FieldModel};
pub use params::*;

#[cfg(test)]
mod tests {
    use super::model::*;
    use super::params::*;

    use crate::devices::DriveCommand;
    use crate::geo::wrap_angle;
    use crate::geo::{bearing_deg_to_heading, heading_to_bearing_deg};
    use crate::sim::scenario::Scenario;
    use crate::sim::test_support::{white_lake, zone};
    use crate::sim::SimWorld;
    use std::path::Path;

    fn white_lake_field() -> Scenario {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/white_lake_field.toml");
        Scenario::load(&path).expect("white_lake_field.toml loads")
    }

    #[test]
    fn nominal_scenarios_come_back_as_written() {
        let s = white_lake();
        assert!(!s.field.any());
        for seed in [1, 2, 99] {
            assert_eq!(drawn_for_seed(&s, seed, zone()), s);
        }
    }

    #[test]
    fn the_field_profile_draws_per_seed_once() {
        let s = white_lake_field();
        assert!(s.field.any());
        let a = drawn_for_seed(&s, 1, zone());
        let b = drawn_for_seed(&s, 2, zone());
        assert_ne!(a.wind, b.wind);
        assert_ne!(a.lighting, b.lighting);
        assert_ne!(a.camera.tilt_deg, b.camera.tilt_deg);
        assert!((a.camera.tilt_deg - 15.0).abs() <= 2.0);
        assert!((1.0..=6.0).contains(&a.wind.speed_mps));
        // Drawing again changes nothing: the draws are in the scenario now.
        assert_eq!(drawn_for_seed(&a, 1, zone()), a);
        assert_eq!(drawn_for_seed(&s, 1, zone()), a);
    }

    #[test]
    fn keeping_the_landing_moves_the_release_with_the_wind() {
        let s = white_lake_field();
        let landing = |sc: &Scenario| {
            let r = zone().to_point(sc.release_lat_lon()).expect("release");
            let fall = sc.cansat.release_alt_agl_m / sc.cansat.descent_mps;
            r.offset(
                bearing_deg_to_heading(sc.wind.from_deg + 180.0),
                sc.wind.speed_mps * fall,
            )
        };
        let nominal = landing(&s);
        for seed in 1..=5 {
            let d = drawn_for_seed(&s, seed, zone());
            assert!(landing(&d).distance(nominal) < 1.0, "seed {seed}");
        }
    }

    fn compass_error_deg(s: &Scenario, seconds: usize) -> Vec<f64> {
        let w = SimWorld::new(s, 1, zone());
        let mut compass = w.open_compass();
        let truth = heading_to_bearing_deg(w.truth().heading);
        (0..seconds * 10)
            .filter_map(|k| compass.read(k as f64 * 0.1).expect("compass ok"))
            .map(|r| wrap_angle((r.value.bearing_deg - truth).to_radians()).to_degrees())
            .collect()
    }

    #[test]
    fn declination_and_grid_convergence_turn_the_compass() {
        let mut s = white_lake();
        s.compass.noise_sigma_deg = 0.0;
        s.field.compass.declination_deg = 13.0;
        let e = compass_error_deg(&s, 2);
        assert!(e.iter().all(|x| (x + 13.0).abs() < 1e-6), "{e:?}");
        s.field.compass.grid_convergence = true;
        let e = compass_error_deg(&s, 2);
        // West of zone 11's central meridian true North lies east of grid
        // North by about 1.9 degrees at 39.8 N.
        let conv = -e[0] - 13.0;
        assert!((1.7..2.1).contains(&conv), "convergence {conv}");
    }

    #[test]
    fn compass_resets_bias_freeze_or_scramble_it() {
        let mut s = white_lake();
        s.compass.noise_sigma_deg = 0.0;
        s.field.compass.resets_per_hour = 200.0;
        let e = compass_error_deg(&s, 120);
        let model = FieldModel::new(&s, 1, zone());
        assert!(!model.reset_times().is_empty());
        // Clean at first, then a reset shows.
        let first = model.reset_times()[0];
        assert!(e[..((first * 10.0) as usize).saturating_sub(1)]
            .iter()
            .all(|x| x.abs() < 1e-6));
        assert!(e.iter().any(|x| x.abs() > 20.0), "no reset visible");
    }

    #[test]
    fn gps_outages_leave_gaps_and_the_sky_changes() {
        let mut s = white_lake();
        s.field.gps.outages_per_hour = 60.0;
        s.field.gps.outage_s = 10.0;
        s.field.gps.quality_varies = true;
        let w = SimWorld::new(&s, 3, zone());
        let mut gps = w.open_gps();
        let fixes: Vec<_> = (0..36_000)
            .filter_map(|k| gps.read(k as f64 * 0.1).expect("gps ok"))
            .collect();
        // 2 Hz for an hour is 7201 fixes; about a sixth are lost.
        assert!((5000..7100).contains(&fixes.len()), "{} fixes", fixes.len());
        let longest_gap = fixes
            .windows(2)
            .map(|p| p[1].stamp - p[0].stamp)
            .fold(0.0, f64::max);
        assert!(longest_gap > 5.0, "gap {longest_gap}");
        let sats: std::collections::BTreeSet<u8> = fixes.iter().map(|f| f.value.sats).collect();
        assert!(
            sats.len() >= 3 && sats.iter().all(|n| (4..=11).contains(n)),
            "{sats:?}"
        );
        assert!(fixes
            .iter()
            .all(|f| (f.value.hdop - 8.0 / f64::from(f.value.sats)).abs() < 1e-9));
    }

    #[test]
    fn slip_shortens_the_way_over_the_ground() {
        let drive = |s: &Scenario| {
            let w = SimWorld::new(s, 1, zone());
            let mut d = w.open_drive();
            for k in 0..600 {
                d.command(
                    DriveCommand {
                        speed: 1.0,
                        turn: 0.0,
                    },
                    k as f64 * 0.1,
                )
                .expect("drive ok");
            }
            w.step_to(60.0);
            let path = w.rover_path();
            path[0].distance(w.truth().rover)
        };
        let flat = drive(&white_lake());
        let mut s = white_lake();
        s.field.terrain.slip = 0.1;
        let slipping = drive(&s);
        let ratio = slipping / flat;
        assert!((0.84..0.96).contains(&ratio), "ratio {ratio}");
    }

    #[test]
    fn the_cansat_gps_needs_a_first_fix() {
        let mut s = white_lake();
        s.field.beacon.first_fix_s = 100.0;
        let w = SimWorld::new(&s, 1, zone());
        let mut beacon = w.open_beacon();
        let first = (0..400)
            .find(|k| beacon.read(f64::from(*k)).expect("ok").is_some())
            .expect("heard eventually");
        assert!((50..=160).contains(&first), "first report at {first} s");
    }

    #[test]
    fn a_failed_basket_sensor_lies_or_dies() {
        let mut s = white_lake();
        s.field.basket.fault_probability = 1.0;
        let mut kinds = std::collections::BTreeSet::new();
        for seed in 1..40 {
            let m = FieldModel::new(&s, seed, zone());
            let (at, kind) = m.basket_fault().expect("always fails");
            let after = m.basket_read(at + 1.0, true);
            match kind {
                BasketFault::StuckOpen => assert!(!after.expect("reads")),
                BasketFault::StuckClosed => assert!(m.basket_read(at + 1.0, false).expect("reads")),
                BasketFault::Dead => assert!(after.is_err()),
            }
            assert_eq!(m.basket_read(at - 1.0, true).ok(), Some(true));
            kinds.insert(format!("{kind:?}"));
        }
        assert_eq!(kinds.len(), 3);
    }

    #[test]
    fn the_grip_fails_more_off_axis_and_in_wind() {
        let mut s = white_lake();
        s.field.pickup.grasp_base = 0.95;
        s.field.pickup.grasp_wind_per_mps = 0.05;
        let mut m = FieldModel::new(&s, 1, zone());
        let rate = |m: &mut FieldModel, aim, wind| {
            (0..4000).filter(|_| m.grasp_holds(aim, wind)).count() as f64 / 4000.0
        };
        let centred = rate(&mut m, 0.0, 0.0);
        let off = rate(&mut m, 1.0, 0.0);
        let windy = rate(&mut m, 0.0, 8.0);
        assert!((centred - 0.95).abs() < 0.02, "{centred}");
        assert!((off - 0.475).abs() < 0.03, "{off}");
        assert!((windy - 0.55).abs() < 0.03, "{windy}");
    }

    #[test]
    fn out_of_range_field_values_are_named() {
        let mut s = white_lake();
        s.field.compass.declination_deg = 400.0;
        assert_eq!(
            s.field.check().expect_err("refused").0,
            "field.compass.declination_deg"
        );
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/white_lake_field.toml"),
        )
        .expect("reads");
        let bad = text.replace("tilt_error_deg = 2.0", "tilt_error_deg = 20.0");
        let e = Scenario::from_toml(&bad, "x.toml").expect_err("refused");
        assert_eq!(e.field(), Some("field.camera.tilt_error_deg"));
        let typo = text.replace("tilt_error_deg = 2.0", "tilt_eror_deg = 2.0");
        assert!(Scenario::from_toml(&typo, "x.toml").is_err());
    }
}
