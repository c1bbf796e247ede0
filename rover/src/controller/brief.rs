//! `MissionBrief`: what the team tells the rover about this mission.

use super::*;

/// What the team tells the rover about this mission.
#[derive(Debug, Clone)]
pub struct MissionBrief {
    /// The one UTM zone of the mission (the map's).
    pub zone: UtmZone,
    pub flag: Option<Point>,
    /// The field's elevation, metres above sea level.
    pub ground_alt_m: f64,
    pub map: Option<Arc<Map>>,
    /// The map's file name without `.json`: its name in the API.
    pub map_name: Option<String>,
    /// The run's seed: behaviours that choose at random draw from it.
    pub seed: u64,
    /// Mission time at which the run is stopped, if there is a limit: the
    /// rover heads home in time (`time_budget`).
    pub time_limit_s: Option<f64>,
    /// The bearing the team surveyed the rover facing at the start, map
    /// degrees clockwise from north: the compass is checked against it
    /// before the rover leaves (`start_heading`).
    pub start_bearing_deg: Option<f64>,
}
