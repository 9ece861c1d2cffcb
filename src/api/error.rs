//! The one error type of the HTTP boundary: validation is 422 with the field named, missing or
//! wrong credentials 401, and a 5xx never shows internals (they go to the log).

use axum::extract::rejection::{PathRejection, QueryRejection};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::de::DeserializeOwned;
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
    /// The request body is larger than the configured limit.
    #[error("the request body is larger than the limit of this service")]
    TooLarge,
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
            Self::TooLarge => (StatusCode::PAYLOAD_TOO_LARGE, "too_large", None),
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

impl From<PathRejection> for ApiError {
    fn from(rejection: PathRejection) -> Self {
        Self::invalid("path", rejection.body_text())
    }
}

impl From<QueryRejection> for ApiError {
    fn from(rejection: QueryRejection) -> Self {
        // axum's message is "Failed to deserialize query string: <path>: <what>", or names an
        // unknown parameter between backticks.
        let text = rejection.body_text();
        let detail = text
            .split_once("query string: ")
            .map_or(text.as_str(), |(_, d)| d);
        let field = field_of(detail)
            .or_else(|| detail.split_once(": ").map(|(path, _)| path))
            .filter(|f| !f.is_empty() && f.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or("query");
        Self::invalid(field, sane_numbers(detail))
    }
}

/// The field a serde message names between backticks, if any.
fn field_of(message: &str) -> Option<&str> {
    let start = message.find('`')? + 1;
    let end = start + message[start..].find('`')?;
    Some(&message[start..end])
}

/// Parses a JSON body into `T`; a data error names the JSON path of the offending value
/// (`requests[1].t_in`), with the missing or unknown field appended where serde names it.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let mut deserializer = serde_json::Deserializer::from_slice(bytes);
    let value: T = serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if !inner.is_data() {
            return ApiError::invalid("body", format!("malformed JSON: {inner}"));
        }
        let message = sane_numbers(&inner.to_string());
        // The path of a missing or unknown field is the object holding it; name the field.
        let named = (message.starts_with("missing field") || message.starts_with("unknown field"))
            .then(|| field_of(&message))
            .flatten();
        let path = if path == "." { String::new() } else { path };
        let field = match named {
            Some(name) if path.is_empty() => name.to_owned(),
            Some(name) if !path.ends_with(name) => format!("{path}.{name}"),
            _ if path.is_empty() => "body".to_owned(),
            _ => path,
        };
        ApiError::invalid(field, message)
    })?;
    deserializer
        .end()
        .map_err(|e| ApiError::invalid("body", format!("malformed JSON: {e}")))?;
    Ok(value)
}

/// Whether `content-type` is JSON (`application/json` or `application/*+json`).
fn is_json(headers: &axum::http::HeaderMap) -> bool {
    let Some(value) = headers
        .get(axum::http::header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
    else {
        return false;
    };
    let essence = value.split(';').next().unwrap_or("").trim().to_ascii_lowercase();
    essence == "application/json"
        || essence
            .strip_prefix("application/")
            .is_some_and(|sub| sub.ends_with("+json"))
}

/// A JSON body whose rejections are [`ApiError`]s naming the JSON path of the bad value.
#[derive(Debug, Clone, Copy, Default)]
pub struct ValidJson<T>(pub T);

impl<S, T> axum::extract::FromRequest<S> for ValidJson<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request(request: axum::extract::Request, state: &S) -> Result<Self, ApiError> {
        if !is_json(request.headers()) {
            return Err(ApiError::invalid(
                "content-type",
                "expected a JSON body with content-type: application/json",
            ));
        }
        let bytes = axum::body::Bytes::from_request(request, state)
            .await
            .map_err(|e| {
                if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
                    ApiError::TooLarge
                } else {
                    ApiError::invalid("body", e.body_text())
                }
            })?;
        parse_json(&bytes).map(ValidJson)
    }
}

/// A number for a message: plain when short, in scientific notation when plain would be long
/// (`1e308`, not 309 digits).
pub fn sane_number(value: f64) -> String {
    let plain = value.to_string();
    if plain.len() > 24 {
        format!("{value:e}")
    } else {
        plain
    }
}

/// `message` with every long number (serde writes `1e308` as 309 digits) in scientific notation.
fn sane_numbers(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        out.push_str(&rest[..start]);
        let len = rest[start..]
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len() - start);
        let token = &rest[start..start + len];
        match token.parse::<f64>() {
            Ok(v) if token.len() > 24 => out.push_str(&sane_number(v)),
            _ => out.push_str(token),
        }
        rest = &rest[start + len..];
    }
    out.push_str(rest);
    out
}

/// Checks that `value` is finite and inside `lo..=hi`.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, ApiError> {
    if !value.is_finite() {
        return Err(ApiError::invalid(field, "must be a finite number"));
    }
    if !(lo..=hi).contains(&value) {
        return Err(ApiError::invalid(
            field,
            format!("{} is outside {lo}..{hi} {unit}", sane_number(value)),
        ));
    }
    Ok(value)
}

/// Runs a query, answering 503 when the database fails or does not answer within
/// `http.database_timeout_ms` (well inside the request timeout, so that the answer is a 503 with
/// a body rather than the request timing out).
pub async fn from_db<T>(
    state: &crate::service::AppState,
    query: impl std::future::Future<Output = Result<T, crate::sim::bridge::BridgeError>>,
) -> Result<T, ApiError> {
    let limit = std::time::Duration::from_millis(state.config.http.database_timeout_ms);
    match tokio::time::timeout(limit, query).await {
        Ok(result) => result.map_err(|e| ApiError::Unavailable(e.into())),
        Err(_) => Err(ApiError::Unavailable(anyhow::anyhow!(
            "the database did not answer within {} ms",
            limit.as_millis()
        ))),
    }
}
