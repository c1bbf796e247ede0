//! The ground station: the axum HTTP/WebSocket API and the browser console,
//! served from the controller's own process, and the glue that runs the
//! control loop on its own thread beside it. `app(state)` builds the whole
//! router, so tests drive it without a socket.

pub mod api;
pub mod camera;
pub mod campaign;
pub mod command_gate;
pub mod data_dir;
pub mod doctor;
pub mod foxglove_live;
pub mod imagery;
pub mod listen;
pub mod live;
pub mod profiles;
pub mod server;
pub mod shipped;
pub mod tls;
pub mod untrusted;

pub use server::{app, AppState};
