//! `bench-eval serve`: the live feedback screen of the chapter's Figs. 7 and 9, as a local web page.
//!
//! One HTTP server (axum on tokio) serves one page (`page.html`, `page.js`, `page.css`, embedded in the
//! binary) and these endpoints:
//! - `GET /ws`: a viewer's WebSocket. The server sends JSON text messages: `hello` first (joints, bones,
//!   thresholds, classes, the replay's state), then `frame` (one a frame of any stream: the `assess`
//!   object that `assess --input -` prints for it, the hip-relative pose, each joint's share of the
//!   feedback, hints in words, the recognised action), `repetition` (a finished repetition's verdict),
//!   `state` (the replay's), `error` (bad input, also in the server log) and `dropped` (frames this viewer
//!   missed because it did not keep up). A viewer sends `{"type":"control","action":"pause"|"play"|
//!   "step"|"speed","speed":x}` to drive the replay.
//! - `GET /input`: an input WebSocket: text messages of skeleton CSV lines (a header first, the format
//!   `assess --input -` reads), each connection its own stream; bad lines get an `error` message back.
//! - `POST /upload?name=FILE`: a recording (skeleton CSV, at most [`replay::MAX_RECORDING_BYTES`]) to
//!   replay instead of the current one; a bad file gets a 400 with the reason.
//! - `GET /stats`: the hub's counters as JSON.
//!
//! Every stream's frames go through [`engine::Engine`] on the stream's own thread or task, are serialised
//! once and go to a tokio broadcast channel ([`Hub`]); each viewer reads the channel at its own pace, with a
//! bounded queue of [`QUEUE`] messages: a viewer that falls further behind loses the oldest messages, for it
//! alone, and is told how many. Nothing a viewer does can block a stream.

pub mod engine;
pub mod load;
pub mod models;
pub mod replay;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};

use anyhow::{bail, Context as _, Result};
use axum::extract::ws::{Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::extract::{DefaultBodyLimit, Query, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use clap::Args;
use futures_util::{SinkExt as _, StreamExt as _};
use serde::Deserialize;
use serde_json::{json, Value};
use tokio::sync::broadcast;

use engine::{Engine, Kind, Models, Msg};
use replay::{Control, Recording, ReplayOptions, MAX_RECORDING_BYTES};

/// Messages a viewer may fall behind before it loses the oldest (about 3 seconds of 5 streams at 30
/// frames a second).
pub const QUEUE: usize = 512;

/// The longest text message an input socket accepts.
pub const MAX_INPUT_MESSAGE: usize = 1024 * 1024;

const PAGE_HTML: &str = include_str!("page.html");
const PAGE_JS: &str = include_str!("page.js");
const PAGE_CSS: &str = include_str!("page.css");

/// `bench-eval serve`.
#[derive(Debug, Clone, Args)]
pub struct ServeCmd {
    /// The assessment model (from `assess-train`); without it, `--demo` trains one.
    #[arg(long, required_unless_present = "demo")]
    pub assessor: Option<PathBuf>,
    /// An action recogniser (from `recognise-train`): the page then shows the recognised action.
    #[arg(long)]
    pub recogniser: Option<PathBuf>,
    /// Recognise each repetition as if its first pose had been held for the recogniser's warm-up, as the
    /// recognition protocols score every frame: its first frame already names an action (without it,
    /// the first frames of each repetition name none until the recogniser's windows have filled).
    #[arg(long)]
    pub from_first_pose: bool,
    /// A recording (skeleton CSV, as `assess` reads) to replay at its frame rate.
    #[arg(long, conflicts_with = "input")]
    pub replay: Option<PathBuf>,
    /// The replay's speed factor (0.05 to 20).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Replay the recording again and again.
    #[arg(long = "loop")]
    pub looped: bool,
    /// `-`: skeleton CSV lines from standard input, as `assess --input -` reads them.
    #[arg(long)]
    pub input: Option<String>,
    /// The address to listen on (port 0 picks a free one; the address is printed).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// Steps of predicted continuation drawn a frame, 0 to 100.
    #[arg(long, default_value_t = 30,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=100))]
    pub predict: usize,
    /// Train an assessor and a recogniser first (on UI-PRMD's deep squat when SOM_DATASETS has it,
    /// otherwise on synthetic squats) and replay a held-out person's repetitions in a loop.
    #[arg(long)]
    pub demo: bool,
    /// Where `--demo` keeps its models and its recording (reused when present).
    #[arg(long, default_value = "target/serve-demo")]
    pub demo_dir: PathBuf,
    /// Seed of the demo's training.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
}

/// The hub's counters.
#[derive(Debug, Default)]
pub struct Stats {
    /// Frames assessed (all streams).
    pub frames: AtomicU64,
    /// Messages handed to the broadcast channel.
    pub messages: AtomicU64,
    /// Messages dropped for slow viewers (summed over viewers).
    pub dropped: AtomicU64,
    /// Viewers connected now.
    pub viewers: AtomicU64,
    /// Bad-input messages.
    pub errors: AtomicU64,
    /// Input sockets opened so far.
    pub inputs: AtomicU64,
}

struct HubInner {
    tx: broadcast::Sender<Utf8Bytes>,
    replay_state: Mutex<Value>,
    stats: Stats,
}

/// Where every stream's messages go: a broadcast channel that never blocks a sender.
#[derive(Clone)]
pub struct Hub {
    inner: Arc<HubInner>,
}

impl Hub {
    /// A hub whose viewers may each fall `queue` messages behind.
    pub fn new(queue: usize) -> Self {
        let (tx, _) = broadcast::channel(queue);
        Hub {
            inner: Arc::new(HubInner {
                tx,
                replay_state: Mutex::new(Value::Null),
                stats: Stats::default(),
            }),
        }
    }

    /// The counters.
    pub fn stats(&self) -> &Stats {
        &self.inner.stats
    }

    /// Sends a text to every viewer (nobody listening is fine).
    pub fn send_text(&self, text: String) {
        self.inner.stats.messages.fetch_add(1, Ordering::Relaxed);
        let _ = self.inner.tx.send(Utf8Bytes::from(text));
    }

    /// Sends one engine message.
    pub fn send(&self, m: Msg) {
        let counter = match m.kind {
            Kind::Frame => &self.inner.stats.frames,
            Kind::Error => &self.inner.stats.errors,
            Kind::Repetition => &self.inner.stats.messages,
        };
        if m.kind != Kind::Repetition {
            counter.fetch_add(1, Ordering::Relaxed);
        }
        self.send_text(m.text);
    }

    /// Sends engine messages in order.
    pub fn send_all(&self, messages: Vec<Msg>) {
        for m in messages {
            self.send(m);
        }
    }

    fn subscribe(&self) -> broadcast::Receiver<Utf8Bytes> {
        self.inner.tx.subscribe()
    }

    /// Records the replay's latest state (for the `hello` of new viewers).
    pub fn set_replay_state(&self, state: Value) {
        if let Ok(mut s) = self.inner.replay_state.lock() {
            *s = state;
        }
    }

    fn replay_state(&self) -> Value {
        self.inner
            .replay_state
            .lock()
            .map(|s| s.clone())
            .unwrap_or(Value::Null)
    }

    fn stats_json(&self) -> Value {
        let s = &self.inner.stats;
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        json!({"frames": g(&s.frames), "messages": g(&s.messages), "dropped": g(&s.dropped),
            "viewers": g(&s.viewers), "errors": g(&s.errors), "inputs": g(&s.inputs)})
    }
}

#[derive(Clone)]
struct App {
    models: Arc<Models>,
    hub: Hub,
    controls: mpsc::Sender<Control>,
    /// Becomes true when the server stops: every socket task then ends.
    stopping: tokio::sync::watch::Receiver<bool>,
}

/// A running server: its address, and the handle to stop it.
pub struct Server {
    /// The address it listens on.
    pub addr: SocketAddr,
    /// The hub (for counters).
    pub hub: Hub,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    stopping: tokio::sync::watch::Sender<bool>,
    task: tokio::task::JoinHandle<std::io::Result<()>>,
    replay: Option<std::thread::JoinHandle<()>>,
    controls: Option<mpsc::Sender<Control>>,
}

impl Server {
    /// Stops the server (its open sockets are closed) and the replay thread.
    pub async fn stop(mut self) -> Result<()> {
        let _ = self.stopping.send(true);
        if let Some(s) = self.shutdown.take() {
            let _ = s.send(());
        }
        match tokio::time::timeout(std::time::Duration::from_secs(10), &mut self.task).await {
            Ok(done) => done??,
            Err(_) => self.task.abort(),
        }
        drop(self.controls.take());
        if let Some(r) = self.replay.take() {
            tokio::task::spawn_blocking(move || r.join())
                .await?
                .map_err(|_| anyhow::anyhow!("the replay thread panicked"))?;
        }
        Ok(())
    }
}

/// Starts serving on `addr` (inside a tokio runtime): the replay thread, the HTTP server.
pub async fn start(
    models: Arc<Models>,
    addr: SocketAddr,
    recording: Option<Recording>,
    options: ReplayOptions,
) -> Result<Server> {
    let hub = Hub::new(QUEUE);
    let (controls, rx) = mpsc::channel();
    let (stopping, stop_rx) = tokio::sync::watch::channel(false);
    let replay = {
        let (models, hub) = (models.clone(), hub.clone());
        std::thread::Builder::new()
            .name("replay".into())
            .spawn(move || replay::run(models, hub, rx, recording, options))?
    };
    let app = App {
        models,
        hub: hub.clone(),
        controls: controls.clone(),
        stopping: stop_rx,
    };
    let router = Router::new()
        .route(
            "/",
            get(|| async { page(PAGE_HTML, "text/html; charset=utf-8") }),
        )
        .route(
            "/page.js",
            get(|| async { page(PAGE_JS, "text/javascript; charset=utf-8") }),
        )
        .route(
            "/page.css",
            get(|| async { page(PAGE_CSS, "text/css; charset=utf-8") }),
        )
        .route("/ws", get(viewer))
        .route("/input", get(input))
        .route("/upload", post(upload))
        .route(
            "/stats",
            get(|State(app): State<App>| async move { Json(app.hub.stats_json()) }),
        )
        .layer(DefaultBodyLimit::max(MAX_RECORDING_BYTES))
        .with_state(app);
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .with_context(|| format!("listening on {addr}"))?;
    let addr = listener.local_addr()?;
    // Small messages go out at once (Nagle's algorithm would hold them for the previous one's ACK).
    let listener = axum::serve::ListenerExt::tap_io(listener, |tcp| {
        if let Err(e) = tcp.set_nodelay(true) {
            eprintln!("serve: TCP_NODELAY: {e}");
        }
    });
    let (shutdown, wait) = tokio::sync::oneshot::channel::<()>();
    let task = tokio::spawn(async move {
        axum::serve(listener, router)
            .with_graceful_shutdown(async {
                let _ = wait.await;
            })
            .await
    });
    Ok(Server {
        addr,
        hub,
        shutdown: Some(shutdown),
        stopping,
        task,
        replay: Some(replay),
        controls: Some(controls),
    })
}

fn page(body: &'static str, kind: &'static str) -> Response {
    ([(header::CONTENT_TYPE, kind)], body).into_response()
}

async fn viewer(ws: WebSocketUpgrade, State(app): State<App>) -> Response {
    ws.max_message_size(64 * 1024)
        .on_upgrade(move |socket| viewer_loop(socket, app))
}

#[derive(Deserialize)]
struct ControlMessage {
    #[serde(rename = "type")]
    kind: String,
    action: String,
    #[serde(default)]
    speed: Option<f64>,
}

fn control(app: &App, text: &str) -> Result<()> {
    let m: ControlMessage = serde_json::from_str(text).context("not a control message")?;
    if m.kind != "control" {
        bail!("unknown message type '{}' (expected control)", m.kind);
    }
    let c = match (m.action.as_str(), m.speed) {
        ("pause", _) => Control::Pause,
        ("play", _) => Control::Play,
        ("step", _) => Control::Step,
        ("speed", Some(s)) if s.is_finite() && s > 0.0 => Control::Speed(s),
        ("speed", _) => bail!("speed: expected a number > 0 in \"speed\""),
        (other, _) => bail!("unknown action '{other}' (pause, play, step, speed)"),
    };
    app.controls
        .send(c)
        .map_err(|_| anyhow::anyhow!("the replay has stopped"))
}

async fn viewer_loop(socket: WebSocket, app: App) {
    let stats = app.hub.stats();
    stats.viewers.fetch_add(1, Ordering::Relaxed);
    let mut rx = app.hub.subscribe();
    let (mut sink, mut incoming) = socket.split();
    let hello = app.models.hello(&app.hub.replay_state(), QUEUE).to_string();
    let mut dropped = 0u64;
    let mut stopping = app.stopping.clone();
    if sink.send(Message::Text(hello.into())).await.is_ok() {
        loop {
            tokio::select! {
                _ = stopping.changed() => break,
                m = rx.recv() => match m {
                    Ok(text) => if sink.send(Message::Text(text)).await.is_err() { break },
                    Err(broadcast::error::RecvError::Lagged(n)) => {
                        dropped += n;
                        stats.dropped.fetch_add(n, Ordering::Relaxed);
                        let notice = json!({"type": "dropped", "count": n, "total": dropped});
                        if sink.send(Message::Text(notice.to_string().into())).await.is_err() {
                            break;
                        }
                    }
                    Err(broadcast::error::RecvError::Closed) => break,
                },
                m = incoming.next() => match m {
                    None | Some(Err(_)) | Some(Ok(Message::Close(_))) => break,
                    Some(Ok(Message::Text(text))) => {
                        if let Err(e) = control(&app, &text) {
                            eprintln!("serve: viewer message refused: {e:#}");
                            let m = json!({"type": "error", "stream": null, "line": 0,
                                "error": format!("viewer message refused: {e:#}")});
                            if sink.send(Message::Text(m.to_string().into())).await.is_err() {
                                break;
                            }
                        }
                    }
                    Some(Ok(_)) => {}
                },
            }
        }
    }
    let _ = sink.close().await;
    stats.viewers.fetch_sub(1, Ordering::Relaxed);
}

async fn input(ws: WebSocketUpgrade, State(app): State<App>) -> Response {
    ws.max_message_size(MAX_INPUT_MESSAGE)
        .on_upgrade(move |socket| input_loop(socket, app))
}

async fn input_loop(socket: WebSocket, app: App) {
    let n = app.hub.stats().inputs.fetch_add(1, Ordering::Relaxed) + 1;
    let id = format!("input-{n}");
    let models = app.models.clone();
    let mut engine = Engine::new(&id, &models);
    let (mut sink, mut incoming) = socket.split();
    let mut line_number = 0usize;
    let mut stopping = app.stopping.clone();
    loop {
        let m = tokio::select! {
            _ = stopping.changed() => break,
            m = incoming.next() => match m {
                Some(Ok(m)) => m,
                _ => break,
            },
        };
        let text = match m {
            Message::Text(t) => t,
            Message::Close(_) => break,
            Message::Binary(_) => {
                let e = engine.error(line_number, "expected text (skeleton CSV lines)");
                let back = e.text.clone();
                app.hub.send(e);
                if sink.send(Message::Text(back.into())).await.is_err() {
                    break;
                }
                continue;
            }
            _ => continue,
        };
        let mut failed = false;
        for line in text.as_str().split('\n') {
            line_number += 1;
            let line = line.strip_suffix('\r').unwrap_or(line);
            let messages = if line.len() > crate::assess_cli::MAX_LINE_BYTES {
                vec![engine.error(
                    line_number,
                    &format!(
                        "line longer than {} bytes",
                        crate::assess_cli::MAX_LINE_BYTES
                    ),
                )]
            } else {
                engine.push_line(line, line_number, &id)
            };
            for m in messages {
                if m.kind == Kind::Error {
                    let back = m.text.clone();
                    failed |= sink.send(Message::Text(back.into())).await.is_err();
                }
                app.hub.send(m);
            }
        }
        if failed {
            break;
        }
    }
    let _ = sink.close().await;
    app.hub.send_all(engine.finish());
}

#[derive(Deserialize)]
struct UploadQuery {
    #[serde(default)]
    name: Option<String>,
}

async fn upload(
    State(app): State<App>,
    Query(q): Query<UploadQuery>,
    body: std::result::Result<axum::body::Bytes, axum::extract::rejection::BytesRejection>,
) -> Response {
    let name = q.name.unwrap_or_else(|| "upload.csv".into());
    let fail = |status: StatusCode, error: String| {
        eprintln!("serve: upload {name} refused: {error}");
        (status, Json(json!({"error": error}))).into_response()
    };
    let bytes = match body {
        Ok(b) => b,
        Err(e) => {
            return fail(
                e.status(),
                format!("{e} (a recording may be at most {MAX_RECORDING_BYTES} bytes)"),
            )
        }
    };
    let parse_name = name.clone();
    let parsed = tokio::task::spawn_blocking(move || Recording::parse(&bytes, &parse_name)).await;
    match parsed {
        Ok(Ok(r)) => {
            let summary = json!({"ok": true, "recording": r.name, "repetitions": r.sequences.len(),
                "frames": r.frames(), "frame_rate": r.frame_rate});
            match app.controls.send(Control::Load(Box::new(r))) {
                Ok(()) => Json(summary).into_response(),
                Err(_) => fail(
                    StatusCode::SERVICE_UNAVAILABLE,
                    "the replay has stopped".into(),
                ),
            }
        }
        Ok(Err(e)) => fail(StatusCode::BAD_REQUEST, format!("{e:#}")),
        Err(e) => fail(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

fn read_stdin(models: Arc<Models>, hub: Hub) {
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let mut engine = Engine::new("stdin", &models);
    let mut raw = Vec::new();
    let mut line_number = 0;
    loop {
        line_number += 1;
        match crate::assess_cli::read_line(&mut input, &mut raw) {
            Ok(None) => break,
            Ok(Some(Ok(line))) => {
                hub.send_all(engine.push_line(&line, line_number, "standard input"))
            }
            Ok(Some(Err(problem))) => hub.send(engine.error(line_number, &problem)),
            Err(e) => {
                hub.send(engine.error(line_number, &format!("reading standard input: {e}")));
                break;
            }
        }
    }
    hub.send_all(engine.finish());
    eprintln!(
        "serve: standard input ended after {} lines; still serving",
        line_number - 1
    );
}

/// Runs `serve` until interrupted.
pub fn run_serve(cmd: &ServeCmd) -> Result<()> {
    if cmd.input.as_deref().is_some_and(|i| i != "-") {
        bail!("--input: only '-' (standard input) is accepted; replay a file with --replay");
    }
    if !(cmd.speed.is_finite() && cmd.speed > 0.0) {
        bail!("--speed: expected a number > 0, got {}", cmd.speed);
    }
    let (models, mut recording) = models::prepare(cmd)?;
    if let Some(path) = &cmd.replay {
        let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        recording = Some(Recording::parse(&bytes, &path.display().to_string())?);
    }
    let models = Arc::new(models);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    runtime.block_on(async {
        let options = ReplayOptions {
            speed: cmd.speed,
            looped: cmd.looped || cmd.demo,
        };
        let server = start(models.clone(), cmd.addr, recording, options).await?;
        eprintln!(
            "serve: open http://{}/ in a browser ({}); Ctrl-C stops",
            server.addr, models.description
        );
        if cmd.input.is_some() {
            let hub = server.hub.clone();
            std::thread::Builder::new()
                .name("stdin".into())
                .spawn(move || read_stdin(models, hub))?;
        }
        tokio::signal::ctrl_c().await?;
        eprintln!("serve: stopping");
        server.stop().await
    })
}
