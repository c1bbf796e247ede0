//! The controller's telemetry: what each primitive behaviour said this
//! tick, with its weight, and the snapshot the ground station shows.

use super::*;

impl Controller {
    /// What each primitive behaviour said this tick, with its weight in the
    /// active abstract behaviour (thesis 3.2.2.2 compositions).
    pub(super) fn behavior_reports(&self, behavior: AbstractBehavior) -> Vec<BehaviorTelemetry> {
        let weights = self.weights_for(behavior);
        let in_1_or_3 = behavior != AbstractBehavior::ShortGame;
        let in_2 = behavior == AbstractBehavior::ShortGame;
        let report =
            |name: &'static str, active: bool, v: Vector2, state: &str| BehaviorTelemetry {
                name,
                active,
                magnitude: v.magnitude,
                direction_deg: v.direction.to_degrees(),
                weight: if active {
                    Weights::weight(weights, name)
                } else {
                    0.0
                },
                state: state.to_string(),
            };
        let attract_state = self.waypoint_attract.state().name();
        let wander_state = self.sonar_wander.state().name();
        let camera_state = if in_2 {
            format!(
                "{} {}",
                self.camera_attract.state().name(),
                if self.camera_attract.searching() {
                    "SEARCHING"
                } else {
                    self.short_phase.name()
                }
            )
        } else {
            self.camera_attract.state().name().to_string()
        };
        vec![
            report("waypoint_attract", true, self.out_attract, attract_state),
            report(
                "sonar_wander",
                in_1_or_3 && self.tasks.sonar_avoidance,
                self.out_wander,
                wander_state,
            ),
            report("camera_attract", in_2, self.out_camera, &camera_state),
            report(
                "arm_pickup",
                in_2 && self.tasks.pickup_with_arm,
                Vector2::ZERO,
                self.arm_pickup.state().name(),
            ),
            report(
                "waypoint_tracker",
                true,
                Vector2::ZERO,
                self.waypoint_tracker.state().name(),
            ),
            report(
                "astar_search_map",
                in_1_or_3 && self.tasks.planner,
                Vector2::ZERO,
                self.astar.status().name(),
            ),
        ]
    }

    /// The snapshot of this tick.
    pub fn telemetry(&self, devices: Vec<DeviceHealth>) -> Telemetry {
        let zone = self.mission.zone;
        let latlon = |p: Point| zone.to_lat_lon(p).ok().map(|ll| [ll.lat, ll.lon]);
        let rover = self.pose.map(|p| {
            let ll = zone.to_lat_lon(p.position).ok();
            RoverTelemetry {
                lat: ll.map_or(f64::NAN, |l| l.lat),
                lon: ll.map_or(f64::NAN, |l| l.lon),
                easting: p.position.x,
                northing: p.position.y,
                bearing_deg: heading_to_bearing_deg(p.heading),
                speed_mps: p.speed_mps,
            }
        });
        let last = self.waypoint_tracker.last_known();
        let beacon_ll = last.and_then(|e| latlon(e.position));
        let estimate = self.waypoint_tracker.goal();
        let status = self.status(&devices);
        Telemetry {
            t: self.now,
            mission_state: if self.end.is_some() {
                MissionState::Ended
            } else {
                MissionState::Running
            },
            active_behavior: self.active.map(|b| b.number()),
            preconditions: self.pre.named().into_iter().collect(),
            rover,
            beacon: BeaconTelemetry {
                state: self.waypoint_tracker.state().name().into(),
                lat: beacon_ll.map(|l| l[0]),
                lon: beacon_ll.map(|l| l[1]),
                alt_m: last.map(|e| e.alt_agl_m + self.mission.ground_alt_m),
                age_s: last.map(|e| self.now - e.stamp),
            },
            planner: PlannerTelemetry {
                path: self
                    .waypoint_attract
                    .route()
                    .iter()
                    .filter_map(|p| latlon(*p))
                    .collect(),
                waypoint: self.waypoint_attract.current_waypoint().and_then(latlon),
                status: self.astar.status().name().into(),
                age_s: self.astar.planned_at().map(|t| self.now - t),
            },
            behaviors: self.reports.clone(),
            fused: FusedTelemetry {
                magnitude: self.fused.magnitude,
                direction_deg: self.fused.direction.to_degrees(),
            },
            actuator: self.last_cmd,
            devices,
            distances: Distances {
                to_cansat_m: self
                    .pose
                    .zip(estimate)
                    .map(|(p, e)| p.position.distance(e.position)),
                to_flag_m: self
                    .pose
                    .zip(self.mission.flag)
                    .map(|(p, f)| p.position.distance(f)),
            },
            estop: self.estop,
            outcome: self.verdict(),
            given_up: self.given_up(),
            heading: HeadingTelemetry {
                source: self.pose_estimator.heading_source().name(),
                compass_offset_deg: self.pose_estimator.compass_offset_deg(),
            },
            fence: self.fence.state().name(),
            tick_overruns: 0,
            last_tick_ms: 0.0,
            published_unix_ms: 0.0,
            sim: None,
            vision: None,
            status,
            phases: self.phases.clone(),
            time_limit_s: None,
            tick_period_ms: None,
            worst_tick_ms: 0.0,
            flag: self.mission.flag.and_then(latlon),
            map: self.mission.map.as_ref().map(|m| MapTelemetry {
                name: self
                    .mission
                    .map_name
                    .clone()
                    .unwrap_or_else(|| m.name.clone()),
                title: m.name.clone(),
                version: m.version,
            }),
        }
    }
}
