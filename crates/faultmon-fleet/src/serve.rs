//! `faultmon-fleet serve --listen ADDR`: the fleet's table as a web page, live through
//! server-sent events, with a link per robot that downloads its newest black box.
//!
//! - `GET /`: the page (`web/index.html`, no framework; every value is set as text, so a
//!   robot's strings cannot inject markup);
//! - `GET /events`: the rows as JSON, every 250 ms (server-sent events);
//! - `GET /rows`: the rows once, for scripts;
//! - `GET /stops/<robot>`: the robot's recordings (its `stops` queryable);
//! - `GET /stops/<robot>/<id>` and `/stops/<robot>/latest`: one recording's MCAP bytes, as a
//!   download (opens in Foxglove).
//!
//! The same [`Board`] as `view`: a robot that cannot be heard is UNKNOWN with its last word and
//! its age. The robot and id of a URL are checked (`robot.name`'s rule,
//! [`stops::is_recording_id`]) before they become a zenoh key.

use crate::board::{Board, Row};
use crate::stops;
use crate::view::{apply, listen};
use crate::{unix_ms, FleetError};
use axum::extract::{Path, State};
use axum::http::{header, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use faultmon_config::is_robot_name;
use faultmon_config::signals::Signals;
use serde::Serialize;
use std::convert::Infallible;
use std::net::SocketAddr;
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;
use zenoh::Wait;

/// The page.
pub const PAGE: &str = include_str!("../web/index.html");

/// One row as the page shows it.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct WebRow {
    /// The robot.
    pub robot: String,
    /// What is shown: its state, or UNKNOWN.
    pub shown: String,
    /// Its last word's state, if any.
    pub state: Option<String>,
    /// The cause column.
    pub cause: String,
    /// The wheel column.
    pub wheel: String,
    /// Since when (UNIX ms).
    pub since_unix_ms: Option<u64>,
    /// The last stop's time to standstill (s).
    pub last_stop_time_s: Option<f64>,
    /// Its liveliness token is present.
    pub alive: bool,
    /// Age of its last word (ms).
    pub age_ms: Option<u64>,
}

impl From<&Row> for WebRow {
    fn from(r: &Row) -> WebRow {
        WebRow {
            robot: r.robot.clone(),
            shown: r.shown.clone(),
            state: r.last.as_ref().map(|l| l.state.clone()),
            cause: r.cause(),
            wheel: r.wheel(),
            since_unix_ms: r.last.as_ref().map(|l| l.since_unix_ms),
            last_stop_time_s: r.last.as_ref().and_then(|l| l.last_stop_time_s),
            alive: r.alive,
            age_ms: r.age_ms,
        }
    }
}

/// What the page gets: the rows, stopped robots first.
#[derive(Debug, Clone, Serialize)]
pub struct WebBoard {
    /// The rows.
    pub rows: Vec<WebRow>,
    /// The server's clock (UNIX ms).
    pub now_unix_ms: u64,
}

#[derive(Clone)]
struct Shared {
    board: Arc<Mutex<Board>>,
    session: zenoh::Session,
}

impl Shared {
    fn snapshot(&self) -> WebBoard {
        let now = unix_ms();
        let rows = self
            .board
            .lock()
            .map(|b| b.rows(now).iter().map(WebRow::from).collect())
            .unwrap_or_default();
        WebBoard {
            rows,
            now_unix_ms: now,
        }
    }
}

/// The first reply to `key` (its payload), or the error a queryable answered, or none within
/// the timeout.
fn query(session: &zenoh::Session, key: &str) -> Result<Vec<u8>, String> {
    let replies = session
        .get(key)
        .timeout(Duration::from_secs(10))
        .wait()
        .map_err(|e| e.to_string())?;
    match replies.recv() {
        Ok(reply) => match reply.result() {
            Ok(s) => Ok(s.payload().to_bytes().into_owned()),
            Err(e) => Err(String::from_utf8_lossy(&e.payload().to_bytes()).into_owned()),
        },
        Err(_) => Err(format!("no answer from {key}: the robot is not reachable")),
    }
}

fn refused(code: StatusCode, why: String) -> Response {
    (
        code,
        [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
        why,
    )
        .into_response()
}

/// The page with the board of this instant in it, so that it shows the fleet at once (the
/// event stream then keeps it live). The JSON sits in a `<script type="application/json">`
/// with every `<` escaped, so no string in it can close the element.
async fn page(State(s): State<Shared>) -> Html<String> {
    let board = serde_json::to_string(&s.snapshot())
        .unwrap_or_else(|_| "{\"rows\":[]}".into())
        .replace('<', "\\u003c");
    Html(PAGE.replace("/*INITIAL*/", &board))
}

async fn rows(State(s): State<Shared>) -> Response {
    axum_json(&s.snapshot())
}

fn axum_json<T: Serialize>(v: &T) -> Response {
    match serde_json::to_vec(v) {
        Ok(b) => ([(header::CONTENT_TYPE, "application/json")], b).into_response(),
        Err(e) => refused(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

async fn events(
    State(s): State<Shared>,
) -> Sse<impl futures_util::Stream<Item = Result<Event, Infallible>>> {
    let stream = futures_util::stream::unfold((s, true), |(s, first)| async move {
        if !first {
            tokio::time::sleep(Duration::from_millis(250)).await;
        }
        let data = serde_json::to_string(&s.snapshot()).unwrap_or_else(|_| "{\"rows\":[]}".into());
        Some((Ok(Event::default().data(data)), (s, false)))
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

async fn list(State(s): State<Shared>, Path(robot): Path<String>) -> Response {
    if !is_robot_name(&robot) {
        return refused(
            StatusCode::BAD_REQUEST,
            format!("{robot:?} is not a robot's name"),
        );
    }
    let session = s.session.clone();
    let key = format!("faultmon/{robot}/stops");
    match tokio::task::spawn_blocking(move || query(&session, &key)).await {
        Ok(Ok(bytes)) => ([(header::CONTENT_TYPE, "application/json")], bytes).into_response(),
        Ok(Err(e)) => refused(StatusCode::BAD_GATEWAY, e),
        Err(e) => refused(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

async fn fetch(State(s): State<Shared>, Path((robot, id)): Path<(String, String)>) -> Response {
    if !is_robot_name(&robot) {
        return refused(
            StatusCode::BAD_REQUEST,
            format!("{robot:?} is not a robot's name"),
        );
    }
    if id != "latest" && !stops::is_recording_id(&id) {
        return refused(
            StatusCode::BAD_REQUEST,
            format!("{id:?} is not a recording's id"),
        );
    }
    let session = s.session.clone();
    let got = tokio::task::spawn_blocking(move || -> Result<(String, Vec<u8>), String> {
        let id = if id == "latest" {
            let list: Vec<serde_json::Value> =
                serde_json::from_slice(&query(&session, &format!("faultmon/{robot}/stops"))?)
                    .map_err(|e| e.to_string())?;
            list.first()
                .and_then(|s| s["id"].as_str())
                .map(str::to_string)
                .ok_or_else(|| format!("{robot} has no recording"))?
        } else {
            id
        };
        let bytes = query(&session, &format!("faultmon/{robot}/stops/{id}"))?;
        Ok((id, bytes))
    })
    .await;
    match got {
        Ok(Ok((id, bytes))) => (
            [
                (header::CONTENT_TYPE, "application/octet-stream".to_string()),
                (
                    header::CONTENT_DISPOSITION,
                    format!("attachment; filename=\"{id}\""),
                ),
            ],
            bytes,
        )
            .into_response(),
        Ok(Err(e)) => refused(StatusCode::BAD_GATEWAY, e),
        Err(e) => refused(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

/// Serves the page on `listen` until SIGTERM/SIGINT.
pub fn run(
    session: zenoh::Session,
    listen_on: SocketAddr,
    silent_ms: u64,
    signals: &Signals,
) -> Result<(), FleetError> {
    let board = Arc::new(Mutex::new(Board::new(silent_ms)));
    let (tx, rx) = mpsc::channel();
    let _listening = listen(&session, tx)?;
    let b = Arc::clone(&board);
    std::thread::spawn(move || {
        for heard in rx {
            if let Ok(mut b) = b.lock() {
                apply(&mut b, heard, unix_ms());
            }
        }
    });
    let shared = Shared { board, session };
    let app = axum::Router::new()
        .route("/", get(page))
        .route("/rows", get(rows))
        .route("/events", get(events))
        .route("/stops/{robot}", get(list))
        .route("/stops/{robot}/{id}", get(fetch))
        .with_state(shared);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| FleetError::Config(format!("the web server's runtime: {e}")))?;
    let stop = signals.clone();
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::bind(listen_on)
            .await
            .map_err(|e| FleetError::Config(format!("--listen {listen_on}: {e}")))?;
        tracing::info!("faultmon-fleet serve on http://{listen_on}/");
        eprintln!("faultmon-fleet serve: http://{listen_on}/");
        // Not a graceful shutdown: an open page's event stream never ends by itself.
        let stopped = Box::pin(async move {
            while !stop.stop_requested() {
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        });
        let serving = Box::pin(async move { axum::serve(listener, app).await });
        match futures_util::future::select(serving, stopped).await {
            futures_util::future::Either::Left((Err(e), _)) => {
                Err(FleetError::Config(format!("the web server: {e}")))
            }
            _ => Ok(()),
        }
    })?;
    Ok(())
}
