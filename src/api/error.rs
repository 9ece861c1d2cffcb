//! The one error type of the HTTP boundary: validation is 422 with the field named, missing or
//! wrong credentials 401, and a 5xx never shows internals (they go to the log).

use axum::extract::rejection::{JsonRejection, PathRejection, QueryRejection};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Serialize;

/// An error answer.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// The request's content is invalid.
    #[error("{field}: {message}")]
    Validation {
        /// The offending field (dotted path, or `body`).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// Credentials are missing or wrong.
    #[error("{0}")]
    Unauthorized(&'static str),
    /// No such resource.
    #[error("{0}")]
    NotFound(String),
    /// The request conflicts with the resource's state.
    #[error("{0}")]
    Conflict(String),
    /// A dependency (the database) is unavailable.
    #[error("service unavailable")]
    Unavailable(#[source] anyhow::Error),
    /// Anything else: logged, answered with a generic message.
    #[error("internal error")]
    Internal(#[from] anyhow::Error),
}

#[derive(Serialize)]
struct ErrorBody<'a> {
    error: &'a str,
    message: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    field: Option<&'a str>,
}

impl ApiError {
    /// A validation error for `field`.
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Validation {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let (status, code, field) = match &self {
            Self::Validation { field, .. } => (
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid_input",
                Some(field.as_str()),
            ),
            Self::Unauthorized(_) => (StatusCode::UNAUTHORIZED, "unauthorized", None),
            Self::NotFound(_) => (StatusCode::NOT_FOUND, "not_found", None),
            Self::Conflict(_) => (StatusCode::CONFLICT, "conflict", None),
            Self::Unavailable(e) => {
                tracing::error!(error = %format!("{e:#}"), "request failed: dependency unavailable");
                (StatusCode::SERVICE_UNAVAILABLE, "unavailable", None)
            }
            Self::Internal(e) => {
                tracing::error!(error = %format!("{e:#}"), "request failed");
                (StatusCode::INTERNAL_SERVER_ERROR, "internal", None)
            }
        };
        let message = match &self {
            Self::Validation { message, .. } => message.clone(),
            other => other.to_string(),
        };
        let mut response = (
            status,
            Json(ErrorBody {
                error: code,
                message,
                field,
            }),
        )
            .into_response();
        if status == StatusCode::UNAUTHORIZED {
            response
                .headers_mut()
                .insert("www-authenticate", axum::http::HeaderValue::from_static("Bearer"));
        }
        response
    }
}

impl From<JsonRejection> for ApiError {
    fn from(rejection: JsonRejection) -> Self {
        match rejection {
            JsonRejection::JsonDataError(e) => {
                // serde's message names the field ("missing field `t_in`", "… at line 1 column 9").
                let message = std::error::Error::source(&e).map_or_else(|| e.body_text(), |s| s.to_string());
                let field = field_of(&message).unwrap_or("body").to_owned();
                Self::invalid(field, message)
            }
            JsonRejection::JsonSyntaxError(e) => {
                Self::invalid("body", format!("malformed JSON: {}", e.body_text()))
            }
            JsonRejection::MissingJsonContentType(_) => Self::invalid(
                "content-type",
                "expected a JSON body with content-type: application/json",
            ),
            JsonRejection::BytesRejection(e) => Self::invalid("body", e.body_text()),
            other => Self::invalid("body", other.body_text()),
        }
    }
}

impl From<PathRejection> for ApiError {
    fn from(rejection: PathRejection) -> Self {
        Self::invalid("path", rejection.body_text())
    }
}

impl From<QueryRejection> for ApiError {
    fn from(rejection: QueryRejection) -> Self {
        Self::invalid("query", rejection.body_text())
    }
}

/// The field a serde message names between backticks, if any.
fn field_of(message: &str) -> Option<&str> {
    let start = message.find('`')? + 1;
    let end = start + message[start..].find('`')?;
    Some(&message[start..end])
}

/// A JSON body whose rejections are [`ApiError`]s.
#[derive(Debug, Clone, Copy, Default, axum::extract::FromRequest)]
#[from_request(via(axum::Json), rejection(ApiError))]
pub struct ValidJson<T>(pub T);

/// Checks that `value` is finite and inside `lo..=hi`.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, ApiError> {
    if !value.is_finite() {
        return Err(ApiError::invalid(field, "must be a finite number"));
    }
    if !(lo..=hi).contains(&value) {
        return Err(ApiError::invalid(
            field,
            format!("{value} is outside {lo}..{hi} {unit}"),
        ));
    }
    Ok(value)
}
