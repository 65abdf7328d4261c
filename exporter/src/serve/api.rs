//! The routes of `qft serve`'s JSON API. A route that takes a design takes a design file's JSON
//! (`{"controller", "prefilter", "specs"}`, descending powers of s), read by the same reader as
//! `qft --design`, so a bad field gets the program's own message. Work that takes longer than a
//! few milliseconds runs off the server's threads (`spawn_blocking`), on rayon's, one request at
//! a time and within the request time limit ([`computed`]): past it the answer is 503, and a
//! request whose client goes away stops its work.
//!
//! | route | body | answer |
//! |---|---|---|
//! | `GET /api/session` | | plant ranges, the design the server started with, the structures, the chart (templates, bounds, U-contour) |
//! | `POST /api/loop` | design | the nominal loop `G0 K` on the chart, its marks and loop templates |
//! | `POST /api/analyze` | design | the robust analysis: `qft analyze --json`'s object |
//! | `POST /api/response` | design | nominal `|T|`, `|F T|`, `|Bu|`, `|Bl|` (dB) and the 1000 N step (`qft step --json`) |
//! | `POST /api/design` | `{"structure", "seed", "budget"}` (each optional) | `{"design", "outcome"}` (`qft design`'s file and `--json` summary), or 422 `{"error", "outcome"}` |
//! | `POST /api/prefilter` | design | `{"prefilter", "order"}`: the engine's prefilter fit for the design's K, or 422 |
//! | `POST /api/export?folder=NAME[&overwrite=true]` | design | `{"paths"}`: FMUs, SSPs, Modelica, report under `--out/NAME`; an existing folder is 409 `{"error", "exists": true}` unless `overwrite=true` |
//!
//! Every request needs the token and every POST `Content-Type: application/json` ([`super::guard`]).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use axum::Json;
use axum::body::Bytes;
use axum::extract::{Query, State};
use axum::http::StatusCode;
use models::lti::tf::logspace;
use models::qft::QftDesignError;
use models::qft::analysis::{analyze_unless, dense_grid};
use models::qft::design::Design;
use models::qft::engine::{self, BUDGET, Options};
use serde::Deserialize;
use serde_json::{Value, json};

use super::{ApiError, Session};
use crate::cmd::design::{StructureArg, failure_json, summary_json};
use crate::cmd::export::Part;
use crate::cmd::plant::ranges_json;
use crate::write::output::{Staged, WriteError, write_error};

type Shared = State<Arc<Session>>;
type Answer = Result<Json<Value>, ApiError>;

/// The design of a request body, read as `qft --design` reads a file.
fn design_of(body: &Bytes) -> Result<Design, ApiError> {
    let text = std::str::from_utf8(body).map_err(|e| ApiError::bad(format!("request body is not UTF-8: {e}")))?;
    Design::from_json(text).map_err(ApiError::bad)
}

/// Sets its flag when dropped: a request's future is dropped when its client goes away (or the
/// server stops), and the work it started sees the flag and stops.
struct CancelOnDrop(Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Runs `work` on a blocking thread (rayon does the parallel part) once the computations queued
/// before it are done ([`Session::queue`]), within the session's time limit. `work` gets the flag
/// that asks it to stop, set when the request is dropped or the time limit passes, and returns
/// `None` if it stopped on it. The queue's turn goes with the work, so it passes on only when
/// the work has really stopped.
async fn computed<T: Send + 'static>(
    s: &Arc<Session>,
    work: impl FnOnce(Arc<AtomicBool>) -> Option<T> + Send + 'static,
) -> Result<T, ApiError> {
    let cancel = Arc::new(AtomicBool::new(false));
    let _on_drop = CancelOnDrop(cancel.clone());
    let flag = cancel.clone();
    let run = async move {
        let turn = s.queue.clone().acquire_owned().await.expect("the queue is never closed");
        tokio::task::spawn_blocking(move || {
            let _turn = turn;
            work(flag)
        })
        .await
    };
    match tokio::time::timeout(s.time_limit, run).await {
        Ok(Ok(Some(value))) => Ok(value),
        Ok(Ok(None)) | Err(_) => {
            cancel.store(true, Ordering::Relaxed);
            Err(ApiError {
                status: StatusCode::SERVICE_UNAVAILABLE,
                ..ApiError::bad(format!(
                    "the request took longer than the server's time limit ({} s, its wait for earlier \
                     requests included) and was stopped; try again, or start qft serve with a larger \
                     --request-time-limit",
                    s.time_limit.as_secs_f64()
                ))
            })
        }
        Ok(Err(e)) => Err(ApiError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            ..ApiError::bad(format!("the computation failed: {e}"))
        }),
    }
}

/// A design as its file's JSON object.
fn design_value(d: &Design) -> Value {
    serde_json::from_str(&d.to_json()).expect("a design's JSON parses")
}

fn json_of(value: impl serde::Serialize) -> Value {
    serde_json::to_value(value).expect("API answers serialise")
}

/// `GET /api/session`.
pub async fn session(State(s): Shared) -> Json<Value> {
    let (ranges, design) = (ranges_json(&s.uncertainty), design_value(&s.design));
    Json(json!({ "plant": ranges, "design": design, "structures": StructureArg::names(), "chart": json_of(&s.chart) }))
}

/// `POST /api/loop`.
pub async fn nominal_loop(State(s): Shared, body: Bytes) -> Answer {
    let d = design_of(&body)?;
    Ok(Json(json_of(s.chart.loop_of(&s.nominal, &d.controller))))
}

/// `POST /api/analyze`: over the 3^10 grid and 2000 dense frequencies, as `qft analyze --json`.
pub async fn analyze(State(s): Shared, body: Bytes) -> Answer {
    let d = design_of(&body)?;
    let session = s.clone();
    let a =
        computed(&s, move |cancel| analyze_unless(&session.plants, &session.nominal, &d, &dense_grid(2000), &cancel))
            .await?;
    Ok(Json(json_of(a)))
}

/// `POST /api/response`: the nominal closed loop's magnitude (0.01..1000 rad/s) against the
/// tracking bounds, and its step response.
pub async fn response(State(s): Shared, body: Bytes) -> Answer {
    let d = design_of(&body)?;
    let w = logspace(0.01, 1000.0, 300);
    let t = s.nominal.tf().series(&d.controller).feedback(&models::lti::tf::Tf::gain(1.0));
    let ft = t.series(&d.prefilter);
    let mag = |tf: &models::lti::tf::Tf| w.iter().map(|&w| tf.mag_db(w)).collect::<Vec<f64>>();
    let step = crate::step::linear(&d, &s.nominal, 1000.0, 3.0, 1e-3).map_err(ApiError::bad)?;
    Ok(Json(json!({
        "w": w, "t_db": mag(&t), "ft_db": mag(&ft), "bu_db": mag(&d.specs.upper), "bl_db": mag(&d.specs.lower),
        "t": step.0, "force": step.1,
    })))
}

/// The body of `POST /api/design`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DesignRequest {
    structure: Option<String>,
    seed: Option<u64>,
    budget: Option<usize>,
}

/// A small JSON body of type `T`; an error names the field (`budget: ...`).
fn body_of<T: serde::de::DeserializeOwned>(body: &Bytes) -> Result<T, ApiError> {
    let text = if body.is_empty() { &b"{}"[..] } else { body };
    let mut de = serde_json::Deserializer::from_slice(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let at = e.path().to_string();
        ApiError::bad(if at == "." { format!("request body: {}", e.inner()) } else { format!("{at}: {}", e.inner()) })
    })
}

/// `POST /api/design`: the engine on the session's plant and specs.
pub async fn design(State(s): Shared, body: Bytes) -> Answer {
    let r: DesignRequest = body_of(&body)?;
    let name = r.structure.as_deref().unwrap_or("auto");
    let structure = StructureArg::named(name)
        .ok_or_else(|| ApiError::bad(format!("structure: {name:?} is none of the library's (see /api/session)")))?;
    // The engine checks the options (a budget below its least, ...) before any work: a bad one
    // is the request's fault.
    let budget = r.budget.unwrap_or(BUDGET);
    let options = Options {
        structure: structure.0,
        seed: r.seed.unwrap_or(0),
        budget,
        time_limit: s.time_limit.as_secs_f64(),
        ..Options::default()
    };
    let session = s.clone();
    let outcome = computed(&s, move |cancel| {
        let options = Options { cancel: Some(cancel.clone()), ..options };
        let outcome = engine::design(&session.uncertainty, &session.design.specs, &options);
        (!cancel.load(Ordering::Relaxed)).then_some(outcome)
    })
    .await?;
    match outcome {
        Ok(o) => Ok(Json(json!({ "design": design_value(&o.design), "outcome": summary_json(&o) }))),
        Err(e @ QftDesignError::BadOption { .. }) => Err(ApiError::bad(e)),
        Err(e) => Err(ApiError { outcome: Some(failure_json(&e)["error"].clone()), ..ApiError::unmet(&e) }),
    }
}

/// `POST /api/prefilter`: the engine's prefilter step for the design's controller.
pub async fn prefilter(State(s): Shared, body: Bytes) -> Answer {
    let d = design_of(&body)?;
    let session = s.clone();
    let fit = computed(&s, move |_| {
        Some(engine::fit_prefilter(&session.plants, &session.nominal, &d.controller, &d.specs, 3))
    })
    .await?;
    let fit = fit.map_err(ApiError::unmet)?;
    Ok(Json(json!({ "prefilter": fit.prefilter.to_data(), "order": fit.order })))
}

/// The query of `POST /api/export`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExportQuery {
    folder: String,
    /// Replace an existing folder of that name (else 409).
    #[serde(default)]
    overwrite: bool,
    /// The token may come in the query ([`super::guard`]); it is checked there.
    #[serde(default, rename = "token")]
    _token: Option<String>,
}

/// `folder` as a folder of `out`: one plain name (letters, digits, `.`, `_`, `-`; not `.` or `..`).
fn export_folder(out: &Path, folder: &str) -> Result<PathBuf, ApiError> {
    let plain = !folder.is_empty()
        && folder.len() <= 64
        && folder != "."
        && folder != ".."
        && !folder.starts_with(".qft-")
        && folder.chars().all(|c| c.is_ascii_alphanumeric() || "._-".contains(c));
    if !plain {
        return Err(ApiError::bad(format!(
            "folder: {folder:?} is not a plain folder name; give 1 to 64 letters, digits, '.', '_' or '-' \
             (exports are written under the server's --out folder only)"
        )));
    }
    Ok(out.join(folder))
}

/// Refuses an export into `target` when it is a symbolic link (never followed), or exists and
/// `overwrite` is not set (409, with `"exists": true` so that the page can ask).
fn export_target_free(target: &Path, folder: &str, overwrite: bool) -> Result<(), ApiError> {
    let Ok(meta) = std::fs::symlink_metadata(target) else { return Ok(()) };
    if meta.file_type().is_symlink() {
        return Err(ApiError::bad(format!(
            "folder: {folder:?} in --out is a symbolic link; exports never follow links: give another name"
        )));
    }
    if !meta.is_dir() {
        return Err(ApiError {
            status: StatusCode::CONFLICT,
            ..ApiError::bad(format!("folder: {folder:?} in --out is a file; give another name"))
        });
    }
    if !overwrite {
        return Err(ApiError {
            status: StatusCode::CONFLICT,
            exists: true,
            ..ApiError::bad(format!(
                "folder: {folder:?} already exists in --out; give another name, or overwrite=true to replace it whole"
            ))
        });
    }
    Ok(())
}

/// `POST /api/export?folder=NAME`: every part of the design, as `qft export`, written into a
/// staged folder inside `--out` and moved into place whole ([`Staged`]).
pub async fn export(
    State(s): Shared,
    query: Result<Query<ExportQuery>, axum::extract::rejection::QueryRejection>,
    body: Bytes,
) -> Answer {
    static EXPORTS: AtomicUsize = AtomicUsize::new(0);
    let Query(q) = query.map_err(|e| ApiError::bad(format!("query: {e}; give ?folder=NAME")))?;
    let d = design_of(&body)?;
    let target = export_folder(&s.out, &q.folder)?;
    export_target_free(&target, &q.folder, q.overwrite)?;
    let session = s.clone();
    let written = computed(&s, move |cancel| {
        let staged = Staged::new(&session.out, &format!("export-{}", EXPORTS.fetch_add(1, Ordering::Relaxed)));
        let written = staged.and_then(|staged| {
            let dir = staged.path().join(&q.folder);
            std::fs::create_dir(&dir).map_err(write_error(&dir))?;
            let mut written = Vec::new();
            for part in Part::ALL {
                if cancel.load(Ordering::Relaxed) {
                    return Ok(None);
                }
                let paths = part.write_design(&d, &session.uncertainty, &dir)?;
                written.extend(paths.into_iter().map(|p| target.join(p.strip_prefix(&dir).unwrap_or(&p))));
            }
            staged.publish(&[q.folder.as_str()])?;
            Ok(Some(written))
        });
        written.transpose()
    })
    .await?
    .map_err(|e: WriteError| ApiError { status: StatusCode::INTERNAL_SERVER_ERROR, ..ApiError::bad(e) })?;
    Ok(Json(json!({ "paths": written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>() })))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_export_folder_is_one_plain_name_under_out() {
        let out = Path::new("/srv/out");
        assert_eq!(export_folder(out, "my-design_2.v1").unwrap(), out.join("my-design_2.v1"));
        for bad in ["", ".", "..", "../x", "/etc", "a/b", "a\\b", "~", "a b", &"x".repeat(65)] {
            let e = export_folder(out, bad).unwrap_err();
            assert_eq!(e.status, StatusCode::BAD_REQUEST);
            assert!(e.message.starts_with("folder: "), "{}", e.message);
        }
    }
}
