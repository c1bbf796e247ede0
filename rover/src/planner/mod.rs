//! The path planner (thesis 3.2.2.3, `aStarSearchMap`): a grid map of no-go
//! cells, rasterised from the zones drawn in the Map Tool, searched with an
//! optimal 8-connected A*, then smoothed into the few waypoints that
//! `waypoint_attract` steers to.

pub mod astar;
pub mod grid;
pub mod movingai;

pub use astar::{astar, path_cost, GridPath, PlanError, SearchWorkspace};
pub use grid::{Cell, Grid, GridError};
pub use movingai::{MovingAiError, Scenario};
