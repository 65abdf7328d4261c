//! `qft serve`: interactive loop shaping in the browser. A local web server (axum on hyper)
//! serving one page ([`PAGE`], its script [`SCRIPT`] and style [`STYLE`]: nothing fetched from
//! anywhere else) and a small JSON API over the same core as the command line ([`api`]).
//!
//! What depends only on the plant and the specs (the plant grid, the templates, the bounds, the
//! U-contour) is computed once when the server starts ([`Session`]); each request computes only
//! what the controller changes.
//!
//! It is written to be safe against the other pages a user's browser has open and against
//! careless clients:
//! - every request passes the [`guard`] (the `Host`, the token of this start, JSON bodies from the
//!   server's own origin only; a Content-Security-Policy on every answer);
//! - a request body is at most [`guard::BODY_LIMIT`] bytes; the design reader bounds the order
//!   and frequencies of what it accepts ([`models::qft::design::MAX_ORDER`]);
//! - the computing routes run one at a time ([`Session::queue`]), each within the request time
//!   limit ([`Session::time_limit`]), and stop when their client goes away;
//! - a connection must send its headers within [`HEADER_TIMEOUT`] and its body within
//!   [`guard::BODY_TIMEOUT`]; at most [`MAX_CONNECTIONS`] are open at once;
//! - Ctrl-C stops the server within [`STOP_GRACE`] and a little more, even mid-analysis;
//! - exports are written under `--out` only, staged and moved into place, never through a
//!   symbolic link.

pub mod api;
pub mod guard;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::http::{StatusCode, header};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use models::plant::{Param, Plant, UncertaintyBox, grid};
use models::qft::design::Design;
use tokio::sync::Semaphore;
use tokio::task::JoinSet;

use crate::nichols::Chart;
use guard::Guard;

/// The page; its script and style are [`SCRIPT`] and [`STYLE`] (the CSP allows no inline code).
pub const PAGE: &str = include_str!("page.html");
pub const SCRIPT: &str = include_str!("page.js");
pub const STYLE: &str = include_str!("page.css");

/// How long a connection may take to send a request's headers (counted from when the server
/// waits for them, idle keep-alive time included).
pub const HEADER_TIMEOUT: Duration = Duration::from_secs(10);

/// Connections open at once; past it a new connection is closed at once.
pub const MAX_CONNECTIONS: usize = 64;

/// The request time limit unless `--request-time-limit` gives one, seconds.
pub const REQUEST_TIME_LIMIT: f64 = 300.0;

/// How long requests in flight get to finish after Ctrl-C before the server exits anyway.
pub const STOP_GRACE: Duration = Duration::from_millis(500);

/// What every request works on: the plant set, the design the server was started with (its
/// specs are the specs of every request) and the chart data they fix.
pub struct Session {
    pub uncertainty: UncertaintyBox,
    /// The 3^10 grid the analysis and the design run on.
    pub plants: Vec<Plant>,
    pub nominal: Plant,
    pub design: Design,
    pub chart: Chart,
    /// The folder exports are written under.
    pub out: PathBuf,
    /// One computation at a time (analysis, design, prefilter, export), first come first served:
    /// each already runs on every core, and computations side by side only finish later. The same
    /// design request therefore gives the same design however many clients ask at once.
    pub queue: Arc<Semaphore>,
    /// What a request may take, its wait in the queue included, before it is stopped and answered 503.
    pub time_limit: Duration,
}

impl Session {
    pub fn new(uncertainty: UncertaintyBox, design: Design, out: PathBuf, time_limit: Duration) -> Session {
        let plants = grid(&uncertainty, &Param::ALL, 3).expect("3 points per parameter is a valid grid");
        let nominal = uncertainty.nominal();
        let chart = Chart::new(&uncertainty, &plants, &design.specs);
        let queue = Arc::new(Semaphore::new(1));
        Session { uncertainty, plants, nominal, design, chart, out, queue, time_limit }
    }
}

/// A request the API refuses: its status and a message naming the field.
#[derive(Debug)]
pub struct ApiError {
    pub status: StatusCode,
    pub message: String,
    /// The engine's account of a failed design (`qft design --json`'s `"error"`), sent as `"outcome"`.
    pub outcome: Option<serde_json::Value>,
    /// Sent as `"exists": true`: the export folder exists (the page then offers to replace it).
    pub exists: bool,
}

impl ApiError {
    /// 400: the request cannot be used.
    pub fn bad(message: impl std::fmt::Display) -> ApiError {
        ApiError { status: StatusCode::BAD_REQUEST, message: message.to_string(), outcome: None, exists: false }
    }

    /// 422: the request is sound but the engine finds no answer (`message` says why).
    pub fn unmet(message: impl std::fmt::Display) -> ApiError {
        ApiError { status: StatusCode::UNPROCESSABLE_ENTITY, ..ApiError::bad(message) }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut body = serde_json::json!({ "error": self.message });
        if let Some(outcome) = self.outcome {
            body["outcome"] = outcome;
        }
        if self.exists {
            body["exists"] = true.into();
        }
        (self.status, axum::Json(body)).into_response()
    }
}

/// `body` with its content type.
fn file(content_type: &'static str, body: &'static str) -> Response {
    ([(header::CONTENT_TYPE, content_type)], body).into_response()
}

/// The routes: the page and the API, behind the guard.
pub fn router(session: Arc<Session>, guard: Arc<Guard>) -> Router {
    Router::new()
        .route("/", get(|| async { Html(PAGE) }))
        .route("/page.js", get(|| async { file("text/javascript; charset=utf-8", SCRIPT) }))
        .route("/page.css", get(|| async { file("text/css; charset=utf-8", STYLE) }))
        .route("/favicon.ico", get(|| async { StatusCode::NO_CONTENT }))
        .route("/api/session", get(api::session))
        .route("/api/loop", post(api::nominal_loop))
        .route("/api/analyze", post(api::analyze))
        .route("/api/response", post(api::response))
        .route("/api/design", post(api::design))
        .route("/api/prefilter", post(api::prefilter))
        .route("/api/export", post(api::export))
        .with_state(session)
        .layer(axum::middleware::from_fn_with_state(guard, guard::guard))
}

/// Serves `session` on `addr` until Ctrl-C (or SIGTERM), printing the URL to open (with the
/// token of this start).
pub fn serve(session: Session, addr: SocketAddr) -> std::io::Result<()> {
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    let served = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(addr).await?;
        let bound = listener.local_addr()?;
        let guard = Arc::new(Guard::new(bound)?);
        println!("qft serve: open http://{bound}/?token={} (Ctrl-C stops)", guard.token);
        accept(listener, router(Arc::new(session), guard)).await;
        println!("qft serve: stopped");
        Ok(())
    });
    // Work a request left on a blocking thread is not waited for: the analyses stop on their own
    // once their requests are dropped, and the process is leaving anyway.
    runtime.shutdown_timeout(Duration::from_millis(100));
    served
}

/// Accepts connections until Ctrl-C or SIGTERM, each served with the timeouts and within the
/// connection limit of the module docs; then gives those in flight [`STOP_GRACE`].
async fn accept(listener: tokio::net::TcpListener, app: Router) {
    let slots = Arc::new(Semaphore::new(MAX_CONNECTIONS));
    let mut connections = JoinSet::new();
    let stop = stopped();
    tokio::pin!(stop);
    loop {
        let stream = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => stream,
                Err(_) => continue,
            },
            _ = &mut stop => break,
        };
        // Over the limit the connection is dropped, which closes it.
        let Ok(slot) = slots.clone().try_acquire_owned() else { continue };
        let service = TowerToHyperService::new(app.clone());
        connections.spawn(async move {
            let mut http = hyper::server::conn::http1::Builder::new();
            http.timer(TokioTimer::new()).header_read_timeout(HEADER_TIMEOUT);
            let _ = http.serve_connection(TokioIo::new(stream), service).await;
            drop(slot);
        });
        while connections.try_join_next().is_some() {}
    }
    drop(listener);
    let _ = tokio::time::timeout(STOP_GRACE, async { while connections.join_next().await.is_some() {} }).await;
    // Dropping a connection drops its request, which cancels its work.
    connections.abort_all();
}

/// Resolves on Ctrl-C or SIGTERM.
async fn stopped() {
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
    let term = async move {
        match term.as_mut() {
            Some(t) => {
                t.recv().await;
            }
            None => std::future::pending().await,
        }
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = term => {}
    }
}
