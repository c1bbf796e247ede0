//! The path planner (thesis 3.2.2.3, `aStarSearchMap`): a grid map of no-go
//! cells rasterised from the zones drawn in the Map Tool, searched with an
//! optimal 8-connected A* (jump-point search, which gives plain A*'s costs
//! on this uniform-cost grid), then smoothed into the few waypoints that
//! `waypoint_attract` steers to.
//!
//! - [`grid`]: the occupancy grid, its bit rows/columns and packed bitset
//! - [`jps`]: the search the product runs ([`SearchWorkspace::search`])
//! - [`astar`]: plain A*, the reference it is tested against, and the
//!   node pool, open list and errors both share
//! - [`smooth`]: line-of-sight smoothing and the segment/cell test
//! - [`map_file`]: the map file format v1 and the validated [`Map`]
//! - [`rasterize`]: zones -> blocked cells, [`Map::build`]
//! - [`limits`]: what a map built from client input may cost
//! - [`zone_check`]: every problem of every zone against the map's bounds
//! - [`interchange`]: zones in and out of GeoJSON and QGroundControl `.plan`
//! - [`route`]: planning on a map in UTM metres
//! - [`movingai`]: the Moving AI benchmark reader (conformance tests)

pub mod astar;
pub mod grid;
pub mod interchange;
pub mod jps;
pub mod limits;
pub mod map_file;
pub mod movingai;
pub mod rasterize;
pub mod route;
pub mod smooth;
pub mod zone_check;

pub use astar::{astar, path_cost, GridPath, PlanError, SearchWorkspace};
pub use grid::{Cell, Grid, GridError};
pub use jps::jps;
pub use map_file::{Bounds, Map, MapError, MapFile, Origin, Zone, ZoneShape};
pub use movingai::{MovingAiError, MovingAiScenario};
pub use rasterize::rasterize_zone;
pub use route::{plan, plan_with, Route, RouteError};
pub use smooth::{segment_clear, smooth_path, CellPoint};
pub use zone_check::{check_zones, ZoneProblem};
