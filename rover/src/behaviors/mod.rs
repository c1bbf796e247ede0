//! Primitive behaviours (the thesis's "agents", 3.2.2.1), one file each.
//!
//! Each is a plain struct updated once per tick from `Sensors` and values
//! the controller relays (a pose, a goal); none reads a clock or a device
//! itself. Behaviours that drive output a trajectory; the others output data
//! (a state, an estimate, a route). A missing input gives a zero trajectory
//! or an error data state, never a panic (thesis: the nil proxy policy).

pub mod arm_pickup;
pub mod astar_search_map;
pub mod camera_attract;
pub mod descent_wind;
pub mod heading_check;
pub mod landing_forecast;
pub mod pose_estimator;
pub mod sonar_wander;
pub mod start_heading;
pub mod waypoint_attract;
pub mod waypoint_tracker;
