//! The routes: the page (three files built into the binary) and the JSON API under `/api/`
//! (docs/serve.md describes each with curl examples).
//!
//! Every piece of work runs on a blocking thread holding one of the server's render slots;
//! a request that finds none free within [`SLOT_WAIT`] is answered 503, so a burst of
//! requests is never queued without bound. A render whose client goes away (the page moved a slider again and
//! aborted it) is asked to stop between its planes and layers.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, JsonRejection};
use axum::extract::{DefaultBodyLimit, Path, Query, State as AxState};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde_json::{json, Value};

use super::request::{RenderRequest, SideRequest, CHARTS, SCENES};
use super::state::State;
use super::{animate, jobs, upload};

const INDEX_HTML: &str = include_str!("page/index.html");
const APP_JS: &str = include_str!("page/app.js");
const STYLE_CSS: &str = include_str!("page/style.css");

/// An answer other than success: a status and one line saying why, sent as `{"error": ...}`.
#[derive(Debug)]
pub struct ApiError {
    status: StatusCode,
    message: String,
}

impl ApiError {
    fn new(status: StatusCode, message: impl Into<String>) -> ApiError {
        ApiError {
            status,
            message: message.into(),
        }
    }
}

impl From<anyhow::Error> for ApiError {
    fn from(e: anyhow::Error) -> ApiError {
        let status = if crate::exit::code(&e) == crate::exit::BAD_INPUT {
            StatusCode::BAD_REQUEST
        } else {
            StatusCode::INTERNAL_SERVER_ERROR
        };
        ApiError::new(status, crate::exit::one_line(&e))
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.status, Json(json!({"error": self.message}))).into_response()
    }
}

/// A body the server would not take: too large (413), or not the JSON asked for (400).
fn body_error(status: StatusCode, text: String, limit: usize) -> ApiError {
    if status == StatusCode::PAYLOAD_TOO_LARGE {
        ApiError::new(
            status,
            format!(
                "the request body is larger than the {} MB this server takes (vsi serve --max-upload-mb)",
                limit >> 20
            ),
        )
    } else if status == StatusCode::UNSUPPORTED_MEDIA_TYPE {
        ApiError::new(status, text)
    } else {
        // Syntax, types and unknown fields alike are bad input: 400, as the API promises.
        ApiError::new(StatusCode::BAD_REQUEST, text)
    }
}

type Shared = Arc<State>;

/// The router of the page and the API.
pub fn router(state: Shared) -> Router {
    let limit = state.max_body_bytes;
    Router::new()
        .route(
            "/",
            get(|| async { page(INDEX_HTML, "text/html; charset=utf-8") }),
        )
        .route(
            "/app.js",
            get(|| async { page(APP_JS, "text/javascript; charset=utf-8") }),
        )
        .route(
            "/style.css",
            get(|| async { page(STYLE_CSS, "text/css; charset=utf-8") }),
        )
        .route("/api/catalog", get(catalog))
        .route("/api/upload", post(upload))
        .route("/api/render", post(render))
        .route("/api/eye", post(eye))
        .route("/api/report", post(report))
        .route("/api/animate", post(animate))
        .route("/api/results/{id}/{file}", get(result))
        .fallback(|| async { ApiError::new(StatusCode::NOT_FOUND, "no such page or API route") })
        .layer(DefaultBodyLimit::max(limit))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            refuse_large,
        ))
        .with_state(state)
}

/// Answers 413 to a body whose Content-Length is over the limit before any of it is read
/// (a client that sent `Expect: 100-continue` then sends none); bodies of unknown length are
/// cut at the limit as they arrive, by [`DefaultBodyLimit`].
async fn refuse_large(
    AxState(state): AxState<Shared>,
    req: axum::extract::Request,
    next: axum::middleware::Next,
) -> Response {
    let length = req
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    let limit = state.max_body_bytes;
    if length.is_some_and(|n| n > limit as u64) {
        return body_error(StatusCode::PAYLOAD_TOO_LARGE, String::new(), limit).into_response();
    }
    next.run(req).await
}

fn page(text: &'static str, kind: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, kind),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        text,
    )
        .into_response()
}

/// How long a request waits for a render slot before it is answered 503: long enough for
/// the page's own requests (a preview ending as the slider is let go), short enough that a
/// burst of requests is turned away rather than queued.
const SLOT_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// Runs `work` on a blocking thread in one of the render slots, waiting at most [`SLOT_WAIT`]
/// for one, else answering 503. `work` is told to stop (its flag set) if this request is dropped first.
async fn in_slot<T: Send + 'static>(
    state: &Shared,
    work: impl FnOnce(&State, &AtomicBool) -> anyhow::Result<T> + Send + 'static,
) -> Result<T, ApiError> {
    let busy = || {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!(
                "busy: {} renders are in flight, the most this server runs at once (vsi serve --max-renders), and none ended within {} s; try again",
                state.max_renders, SLOT_WAIT.as_secs()
            ),
        )
    };
    let permit = tokio::time::timeout(SLOT_WAIT, state.slots.clone().acquire_owned())
        .await
        .map_err(|_| busy())?
        .map_err(|_| busy())?;
    let cancel = Arc::new(AtomicBool::new(false));
    // Set when this future is dropped, which is how hyper tells of a client gone away.
    struct OnDrop(Arc<AtomicBool>);
    impl Drop for OnDrop {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Relaxed);
        }
    }
    let _guard = OnDrop(cancel.clone());
    let state = state.clone();
    let job = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        work(&state, &cancel)
    });
    match job.await {
        Ok(done) => done.map_err(ApiError::from),
        Err(e) => Err(ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("the render failed: {e}"),
        )),
    }
}

async fn catalog(AxState(state): AxState<Shared>) -> Json<Value> {
    let presets: Vec<Value> = optics::presets::PRESETS
        .iter()
        .map(|p| {
            json!({
                "name": p.name,
                "pupil_mm": p.pupil_diameter_mm,
                "wavelength_nm": p.wavelength_nm,
                "description": p.description,
            })
        })
        .collect();
    Json(json!({
        "vsi_version": env!("CARGO_PKG_VERSION"),
        "presets": presets,
        "scenes": SCENES.iter().map(|s| s.0).collect::<Vec<_>>(),
        "charts": CHARTS,
        "max_upload_bytes": state.max_body_bytes,
        "max_renders": state.max_renders,
    }))
}

async fn upload(
    AxState(state): AxState<Shared>,
    query: Result<Query<upload::UploadQuery>, axum::extract::rejection::QueryRejection>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<Value>, ApiError> {
    let Query(q) = query.map_err(|e| ApiError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    let limit = state.max_body_bytes;
    let bytes = body.map_err(|e| body_error(e.status(), e.body_text(), limit))?;
    if bytes.is_empty() {
        return Err(ApiError::new(
            StatusCode::BAD_REQUEST,
            format!("upload {:?}: the body is empty", q.name),
        ));
    }
    let done = in_slot(&state, move |s, _| upload::upload(s, &q, &bytes)).await?;
    Ok(Json(done))
}

async fn render(
    AxState(state): AxState<Shared>,
    body: Result<Json<RenderRequest>, JsonRejection>,
) -> Result<Json<Value>, ApiError> {
    let limit = state.max_body_bytes;
    let Json(req) = body.map_err(|e| body_error(e.status(), e.body_text(), limit))?;
    let done = in_slot(&state, move |s, cancel| jobs::render(s, &req, cancel)).await?;
    Ok(Json(done))
}

async fn eye(
    AxState(state): AxState<Shared>,
    body: Result<Json<SideRequest>, JsonRejection>,
) -> Result<Json<Value>, ApiError> {
    let limit = state.max_body_bytes;
    let Json(side) = body.map_err(|e| body_error(e.status(), e.body_text(), limit))?;
    let done = in_slot(&state, move |s, _| jobs::eye_numbers(s, &side)).await?;
    Ok(Json(done))
}

/// The body of `POST /api/report`.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ReportRequest {
    sides: Vec<SideRequest>,
}

async fn report(
    AxState(state): AxState<Shared>,
    body: Result<Json<ReportRequest>, JsonRejection>,
) -> Result<Response, ApiError> {
    let limit = state.max_body_bytes;
    let Json(req) = body.map_err(|e| body_error(e.status(), e.body_text(), limit))?;
    let html = in_slot(&state, move |s, _| jobs::report(s, &req.sides)).await?;
    Ok((
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (
                header::CONTENT_DISPOSITION,
                "attachment; filename=\"vsi-report.html\"",
            ),
        ],
        html,
    )
        .into_response())
}

async fn animate(
    AxState(state): AxState<Shared>,
    body: Result<Json<animate::AnimateRequest>, JsonRejection>,
) -> Result<Response, ApiError> {
    let limit = state.max_body_bytes;
    let Json(req) = body.map_err(|e| body_error(e.status(), e.body_text(), limit))?;
    let (bytes, ext) = in_slot(&state, move |s, cancel| animate::animate(s, &req, cancel)).await?;
    let kind = if ext == "mp4" {
        "video/mp4"
    } else {
        "image/apng"
    };
    Ok((
        [
            (header::CONTENT_TYPE, kind.to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"vsi-animation.{ext}\""),
            ),
        ],
        bytes,
    )
        .into_response())
}

async fn result(
    AxState(state): AxState<Shared>,
    Path((id, file)): Path<(String, String)>,
) -> Result<Response, ApiError> {
    let found = state.result(&id).ok_or_else(|| {
        ApiError::new(
            StatusCode::NOT_FOUND,
            format!(
                "result {id:?}: not kept (the server keeps its last {} pictures)",
                super::state::MAX_RESULTS
            ),
        )
    })?;
    let attach = |name: &str| format!("attachment; filename=\"vsi-{name}\"");
    match file.as_str() {
        "picture.png" => Ok((
            [(header::CONTENT_TYPE, "image/png".to_string())],
            found.png.clone(),
        )
            .into_response()),
        "picture.exr" => {
            let exr = in_slot(&state, move |_, _| {
                let img = &found.image;
                let meta = vsi_io::image_file::ImageMeta {
                    arcmin_per_px: Some(img.arcmin_per_px()),
                    ..Default::default()
                };
                vsi_io::image_file::encode_image(
                    std::path::Path::new("picture.exr"),
                    img.width(),
                    img.height(),
                    img.channels(),
                    vsi_io::image_file::PngDepth::Eight,
                    &meta,
                )
                .map_err(|e| anyhow::Error::new(crate::exit::Failure(e.to_string())))
            })
            .await?;
            Ok((
                [
                    (header::CONTENT_TYPE, "image/x-exr".to_string()),
                    (header::CONTENT_DISPOSITION, attach("picture.exr")),
                ],
                exr,
            )
                .into_response())
        }
        "settings.json" => Ok((
            [
                (header::CONTENT_TYPE, "application/json".to_string()),
                (header::CONTENT_DISPOSITION, attach("settings.json")),
            ],
            serde_json::to_string_pretty(&found.settings).unwrap_or_default(),
        )
            .into_response()),
        other => Err(ApiError::new(
            StatusCode::NOT_FOUND,
            format!("{other:?}: a result has picture.png, picture.exr and settings.json"),
        )),
    }
}
