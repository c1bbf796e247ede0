//! The controller's telemetry: what each primitive behaviour said this
//! tick, with its weight, and the snapshot the ground station shows, built
//! once from the tick's `TickReport`, the controller's state and the
//! loop's own facts (`LoopFacts`).

use super::*;

impl Controller {
    /// What each primitive behaviour said this tick, with its weight in the
    /// active abstract behaviour (thesis 3.2.2.2 compositions). `behavior`
    /// is the abstract behaviour that ran this tick (none: held or ended,
    /// and every driving behaviour is inactive). The observing behaviours
    /// report their output on every tick (`Controller::observe`); one is
    /// marked active, with its weight, only when the active abstract
    /// behaviour fused it, and inactive (weight 0) otherwise.
    pub(super) fn behavior_reports(
        &self,
        behavior: Option<AbstractBehavior>,
        outputs: &PrimitiveOutputs,
    ) -> Vec<BehaviorTelemetry> {
        let weights = behavior.map(|b| self.weights_for(b));
        let in_2 = behavior == Some(AbstractBehavior::ShortGame);
        let in_1_or_3 = behavior.is_some() && !in_2;
        // Without an abstract behaviour that ran to a command, nothing was
        // fused, whatever an update that ended the mission had marked.
        let fused = match behavior {
            Some(_) => outputs.fused,
            None => Fused::default(),
        };
        let report =
            |name: &'static str, active: bool, v: Vector2, state: &str| BehaviorTelemetry {
                name,
                active,
                magnitude: v.magnitude,
                direction_deg: v.direction.to_degrees(),
                weight: match weights {
                    Some(weights) if active => Weights::weight(weights, name),
                    _ => 0.0,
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
                    self.short_game.phase().name()
                }
            )
        } else {
            self.camera_attract.state().name().to_string()
        };
        vec![
            report(
                "waypoint_attract",
                fused.attract,
                outputs.attract,
                attract_state,
            ),
            report("sonar_wander", fused.wander, outputs.wander, wander_state),
            report(
                "camera_attract",
                fused.camera,
                outputs.camera,
                &camera_state,
            ),
            report(
                "arm_pickup",
                in_2 && self.tasks.pickup_with_arm,
                Vector2::ZERO,
                self.arm_pickup.state().name(),
            ),
            // The tracker updates on every tick (thesis 3.2.1) and is used
            // by every abstract behaviour.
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

    /// The snapshot of this tick: built once, from the tick's report, the
    /// controller's state and what only the loop knows. Nothing fills it in
    /// afterwards.
    pub fn telemetry(
        &self,
        report: &TickReport,
        devices: Vec<DeviceHealth>,
        facts: LoopFacts,
    ) -> Telemetry {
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
        let status = self.status(&devices, facts.loop_state);
        Telemetry {
            t: self.now,
            mission_state: match (self.end, facts.loop_state) {
                (Some(_), _) => MissionState::Ended,
                (None, LoopState::WaitingForStart) => MissionState::Ready,
                (None, LoopState::Paused) => MissionState::Paused,
                (None, LoopState::Running) => MissionState::Running,
            },
            active_behavior: self.active.map(|b| b.number()),
            preconditions: report.preconditions.named().into_iter().collect(),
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
            behaviors: report.behaviors.clone(),
            fused: FusedTelemetry {
                magnitude: report.fused.magnitude,
                direction_deg: report.fused.direction.to_degrees(),
            },
            actuator: report.output.drive,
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
            tick_overruns: facts.tick_overruns,
            last_tick_ms: facts.last_tick_ms,
            published_unix_ms: facts.published_unix_ms,
            sim: facts.sim,
            vision: facts.vision,
            status,
            phases: self.phases.clone(),
            time_limit_s: facts.time_limit_s,
            tick_period_ms: facts.tick_period_ms,
            worst_tick_ms: facts.worst_tick_ms,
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
