//! JSON schemas of the record's channels. The three Foxglove ones are
//! written from the fields Foxglove documents for `foxglove.Log`,
//! `foxglove.LocationFix` and `foxglove.CompressedImage`, so the Foxglove
//! app's log, map and image panels open the channels; ours describe the
//! top-level fields (docs/runs.md has the rest).

use serde_json::{json, Value};

fn timestamp() -> Value {
    json!({
        "type": "object",
        "title": "time",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
        }
    })
}

/// `foxglove.Log`: one run-log record.
pub fn foxglove_log() -> Value {
    json!({
        "title": "foxglove.Log",
        "description": "A log message",
        "type": "object",
        "properties": {
            "timestamp": timestamp(),
            "level": {
                "title": "foxglove.LogLevel",
                "description": "Log level: 0 unknown, 1 debug, 2 info, 3 warning, 4 error, 5 fatal",
                "oneOf": [
                    {"title": "UNKNOWN", "const": 0},
                    {"title": "DEBUG", "const": 1},
                    {"title": "INFO", "const": 2},
                    {"title": "WARNING", "const": 3},
                    {"title": "ERROR", "const": 4},
                    {"title": "FATAL", "const": 5}
                ]
            },
            "message": {"type": "string"},
            "name": {"type": "string", "description": "The component that logged it"},
            "file": {"type": "string"},
            "line": {"type": "integer", "minimum": 0}
        }
    })
}

/// `foxglove.LocationFix`: a position on the globe.
pub fn foxglove_location_fix() -> Value {
    json!({
        "title": "foxglove.LocationFix",
        "description": "A navigation satellite fix",
        "type": "object",
        "properties": {
            "timestamp": timestamp(),
            "frame_id": {"type": "string"},
            "latitude": {"type": "number", "description": "degrees"},
            "longitude": {"type": "number", "description": "degrees"},
            "altitude": {"type": "number", "description": "metres"},
            "position_covariance": {
                "type": "array",
                "items": {"type": "number"},
                "minItems": 9,
                "maxItems": 9,
                "description": "m^2, East-North-Up, row-major"
            },
            "position_covariance_type": {
                "title": "foxglove.PositionCovarianceType",
                "oneOf": [
                    {"title": "UNKNOWN", "const": 0},
                    {"title": "APPROXIMATED", "const": 1},
                    {"title": "DIAGONAL_KNOWN", "const": 2},
                    {"title": "KNOWN", "const": 3}
                ]
            }
        }
    })
}

/// `foxglove.CompressedImage`: one JPEG frame, its bytes base64 in JSON.
pub fn foxglove_compressed_image() -> Value {
    json!({
        "title": "foxglove.CompressedImage",
        "description": "A compressed image",
        "type": "object",
        "properties": {
            "timestamp": timestamp(),
            "frame_id": {"type": "string"},
            "data": {"type": "string", "contentEncoding": "base64"},
            "format": {"type": "string", "description": "jpeg"}
        }
    })
}

/// One of our own channels: an object with the named top-level fields.
pub fn comeback(name: &str, description: &str, fields: &[(&str, &str)]) -> Value {
    let properties: serde_json::Map<String, Value> = fields
        .iter()
        .map(|(f, ty)| {
            let schema = match *ty {
                "any" => json!({}),
                ty => json!({"type": ty}),
            };
            (f.to_string(), schema)
        })
        .collect();
    json!({
        "title": name,
        "description": description,
        "type": "object",
        "properties": properties
    })
}

pub fn controller_input() -> Value {
    comeback(
        "comeback.ControllerInput",
        "Everything the controller was given in one tick",
        &[
            ("tick", "integer"),
            ("t", "number"),
            ("sensors", "object"),
            ("health", "array"),
            ("controls", "array"),
            ("hold", "boolean"),
            ("abort", "boolean"),
        ],
    )
}

pub fn controller_output() -> Value {
    comeback(
        "comeback.ControllerOutput",
        "What the controller decided in one tick",
        &[
            ("tick", "integer"),
            ("t", "number"),
            ("drive", "object"),
            ("arm", "any"),
            ("wants_camera", "boolean"),
            ("end", "any"),
            ("active_behavior", "any"),
        ],
    )
}

pub fn telemetry() -> Value {
    comeback(
        "comeback.Telemetry",
        "The controller's telemetry snapshot, as the API's telemetry stream",
        &[
            ("t", "number"),
            ("mission_state", "string"),
            ("active_behavior", "any"),
            ("preconditions", "object"),
            ("rover", "any"),
            ("beacon", "object"),
            ("planner", "object"),
            ("behaviors", "array"),
            ("fused", "object"),
            ("actuator", "object"),
            ("devices", "array"),
            ("distances", "object"),
            ("estop", "boolean"),
        ],
    )
}

pub fn summary() -> Value {
    comeback(
        "comeback.Summary",
        "The run's summary (summary.json)",
        &[
            ("run_id", "string"),
            ("seed", "integer"),
            ("outcome", "string"),
            ("reason", "string"),
            ("mission_time_s", "number"),
        ],
    )
}
