//! The one error body of the API: `{"error": {"code", "message", "field"}}`
//! with 400 for bodies that do not parse (unknown fields, wrong types), 422
//! for well-formed but invalid values, 401, 404, 409, 413 and 503.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::json;

#[derive(Debug, Clone, PartialEq)]
pub struct ApiError {
    pub status: StatusCode,
    pub code: &'static str,
    pub message: String,
    pub field: Option<String>,
}

impl ApiError {
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        Self {
            status,
            code,
            message: message.into(),
            field: None,
        }
    }

    pub fn with_field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into());
        self
    }

    pub fn bad_request(message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, "bad_request", message)
    }

    pub fn invalid(field: &str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid", message).with_field(field)
    }

    pub fn not_found(message: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, "not_found", message)
    }

    pub fn conflict(message: impl Into<String>) -> Self {
        Self::new(StatusCode::CONFLICT, "conflict", message)
    }

    pub fn unauthorized() -> Self {
        Self::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            "a valid token is required (cookie or Authorization: Bearer)",
        )
    }

    pub fn unavailable(message: impl Into<String>) -> Self {
        Self::new(StatusCode::SERVICE_UNAVAILABLE, "unavailable", message)
    }

    pub fn internal(message: impl Into<String>) -> Self {
        Self::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", message)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body =
            json!({ "error": { "code": self.code, "message": self.message, "field": self.field } });
        (self.status, Json(body)).into_response()
    }
}

/// The field a serde message names, between backticks.
fn field_in(message: &str) -> Option<String> {
    let start = message.find('`')? + 1;
    let len = message[start..].find('`')?;
    Some(message[start..start + len].to_string())
}

/// The raw body, or 413 past the limit / 400 when it could not be read.
pub fn body_bytes(
    body: Result<axum::body::Bytes, axum::extract::rejection::BytesRejection>,
) -> Result<axum::body::Bytes, ApiError> {
    body.map_err(|e| {
        if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "too_large",
                "the body is larger than 1 MiB",
            )
        } else {
            ApiError::bad_request(e.body_text())
        }
    })
}

/// Parses a JSON body: 400 naming the field for unknown fields, wrong
/// types and bad syntax. `field` is the JSON path to the offending place
/// (`vision.margin_r.sigmas`, `zones[2]`), never a value from the body.
pub fn parse_json<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let de = &mut serde_json::Deserializer::from_slice(bytes);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = inner.to_string();
        let err = ApiError::bad_request(format!("body: {message}"));
        match field_path(&path, &message) {
            Some(f) => err.with_field(f),
            None => err,
        }
    })
}

/// The field to name: the path, with the unknown key appended when serde
/// refused one (the path then stops at the object that holds it).
fn field_path(path: &str, message: &str) -> Option<String> {
    let at = (path != ".").then(|| path.to_string());
    let unknown = message
        .starts_with("unknown field")
        .then(|| field_in(message))
        .flatten();
    match (at, unknown) {
        (Some(p), Some(k)) if p == k || p.ends_with(&format!(".{k}")) => Some(p),
        (Some(p), Some(k)) => Some(format!("{p}.{k}")),
        (None, Some(k)) => Some(k),
        (p, None) => p,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_names_come_out_of_serde_messages() {
        assert_eq!(
            field_in("unknown field `wobble`, expected one of"),
            Some("wobble".into())
        );
        assert_eq!(field_in("no backticks"), None);
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Outer {
        inner: Inner,
        list: Vec<u8>,
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Inner {
        sigmas: f64,
    }

    fn field_of(body: &str) -> Option<String> {
        parse_json::<Outer>(body.as_bytes()).expect_err(body).field
    }

    #[test]
    fn the_field_is_the_json_path_never_a_value() {
        assert_eq!(
            field_of(r#"{"inner": {"sigmas": "secret"}, "list": []}"#).as_deref(),
            Some("inner.sigmas")
        );
        assert_eq!(
            field_of(r#"{"inner": {"sigmas": 1, "wobble": 2}, "list": []}"#).as_deref(),
            Some("inner.wobble")
        );
        assert_eq!(
            field_of(r#"{"inner": {"sigmas": 1}, "list": [1, "`x`"]}"#).as_deref(),
            Some("list[1]")
        );
    }
}
