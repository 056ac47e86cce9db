//! `bench-eval serve-load`: a load test of `serve` on the loopback interface, bounded in count and time.
//!
//! It starts `bench-eval serve` as a child process (so that its memory is measured alone), connects
//! `--viewers` viewer sockets and `--inputs` input sockets, and has every input send skeleton CSV rows of
//! the demo recording at `--fps` for `--seconds`. Latency is from the moment an input row is handed to its
//! socket to the moment a viewer has read the frame's message (both in this process, one clock). Optional
//! slow viewers read one message every 50 ms, to show that their losses are theirs alone.

use std::collections::HashMap;
use std::net::{SocketAddr, TcpListener};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use clap::Args;
use futures_util::{SinkExt as _, StreamExt as _};
use serde::Serialize;
use tokio_tungstenite::tungstenite::Message;

use super::replay::Recording;
use super::ServeCmd;
use crate::assess_cli::write_skeleton_csv;

/// `bench-eval serve-load`.
#[derive(Debug, Clone, Args)]
pub struct LoadCmd {
    /// Viewers that read as fast as they can, 1 to 200.
    #[arg(long, default_value_t = 20,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=200))]
    pub viewers: usize,
    /// Slow viewers (one message every 50 ms), 0 to 20.
    #[arg(long, default_value_t = 1,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=20))]
    pub slow_viewers: usize,
    /// Input streams, 1 to 50.
    #[arg(long, default_value_t = 5,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=50))]
    pub inputs: usize,
    /// Frames a second per input, 1 to 240.
    #[arg(long, default_value_t = 30,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=240))]
    pub fps: usize,
    /// Seconds of input, 1 to 600.
    #[arg(long, default_value_t = 60,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=600))]
    pub seconds: usize,
    /// Steps of predicted continuation in each message (as `serve --predict`).
    #[arg(long, default_value_t = 30,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=100))]
    pub predict: usize,
    /// Where the demo models are (trained there first if missing; see `serve --demo`).
    #[arg(long, default_value = "target/serve-demo")]
    pub demo_dir: PathBuf,
}

/// Latency statistics, milliseconds.
#[derive(Debug, Clone, Serialize)]
pub struct LatencyMs {
    /// Median.
    pub median: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

/// What one group of viewers saw.
#[derive(Debug, Clone, Serialize)]
pub struct ViewerGroup {
    /// Viewers in the group.
    pub viewers: usize,
    /// Frame messages they should have got (frames sent x viewers).
    pub expected: u64,
    /// Frame messages they got.
    pub delivered: u64,
    /// Messages the server said it dropped for them.
    pub dropped: u64,
    /// Frame in to message out.
    pub latency_ms: Option<LatencyMs>,
    /// Of that, the server's own work on a frame (parse, assess, predict, recognise, serialise: the
    /// message's `assess.latency_us`).
    pub server_ms: Option<LatencyMs>,
}

/// The load test's report.
#[derive(Debug, Clone, Serialize)]
pub struct LoadReport {
    /// Inputs, frames a second each, seconds.
    pub inputs: usize,
    /// Frames a second per input.
    pub fps: usize,
    /// Seconds of input.
    pub seconds: usize,
    /// Frames sent (all inputs).
    pub frames_sent: u64,
    /// Average size of a frame message, bytes.
    pub message_bytes: u64,
    /// Viewers that keep up.
    pub fast: ViewerGroup,
    /// Slow viewers.
    pub slow: ViewerGroup,
    /// The server's resident memory (KiB) at the start, every 10 s, and at the end.
    pub rss_kib: Vec<u64>,
    /// Error messages the server sent.
    pub errors: u64,
}

type Sent = Arc<Mutex<HashMap<(String, u64), Instant>>>;

#[derive(Default)]
struct Seen {
    delivered: u64,
    dropped: u64,
    bytes: u64,
    errors: u64,
    latencies: Vec<f64>,
    server: Vec<f64>,
}

fn rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

/// The value after `"key":` in a JSON text (a string without its quotes, or a number), found without
/// parsing the whole message.
fn field<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    let pattern = format!("\"{key}\":");
    let start = text.find(&pattern)? + pattern.len();
    let rest = &text[start..];
    if let Some(s) = rest.strip_prefix('"') {
        s.find('"').map(|end| &s[..end])
    } else {
        let end = rest.find([',', '}']).unwrap_or(rest.len());
        Some(&rest[..end])
    }
}

fn stats(mut v: Vec<f64>) -> Option<LatencyMs> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    Some(LatencyMs {
        median: q(0.5),
        p99: q(0.99),
        max: v[v.len() - 1],
    })
}

async fn viewer(addr: SocketAddr, sent: Sent, slow: bool, stop: Instant) -> Result<Seen> {
    let (mut ws, _) =
        tokio_tungstenite::connect_async_with_config(format!("ws://{addr}/ws"), None, true)
            .await
            .context("viewer: connecting")?;
    let mut seen = Seen::default();
    loop {
        let left = stop.saturating_duration_since(Instant::now());
        let m = match tokio::time::timeout(left, ws.next()).await {
            Err(_) => break,
            Ok(None) => break,
            Ok(Some(m)) => m.context("viewer: reading")?,
        };
        let now = Instant::now();
        let Message::Text(text) = m else { continue };
        let text = text.as_str();
        match field(text, "type") {
            Some("frame") => {
                seen.delivered += 1;
                seen.bytes += text.len() as u64;
                if let Some(us) = field(text, "latency_us").and_then(|v| v.parse::<f64>().ok()) {
                    seen.server.push(us / 1e3);
                }
                if let (Some(seq), Some(frame)) = (field(text, "sequence"), field(text, "frame")) {
                    let key = (seq.to_string(), frame.parse().unwrap_or(u64::MAX));
                    let t0 = sent.lock().ok().and_then(|m| m.get(&key).copied());
                    if let Some(t0) = t0 {
                        seen.latencies
                            .push(now.saturating_duration_since(t0).as_secs_f64() * 1e3);
                    }
                }
            }
            Some("dropped") => {
                seen.dropped += field(text, "count")
                    .and_then(|c| c.parse().ok())
                    .unwrap_or(0);
            }
            Some("error") => seen.errors += 1,
            _ => {}
        }
        if slow {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
    let _ = ws.close(None).await;
    Ok(seen)
}

async fn input(
    addr: SocketAddr,
    index: usize,
    recording: Arc<Recording>,
    sent: Sent,
    fps: usize,
    frames: u64,
) -> Result<u64> {
    let (mut ws, _) =
        tokio_tungstenite::connect_async_with_config(format!("ws://{addr}/input"), None, true)
            .await
            .context("input: connecting")?;
    let mut header = Vec::new();
    write_skeleton_csv(
        &mut header,
        true,
        "x",
        0,
        "",
        &recording.sequences[0].1.slice_frames(0, 0),
    )?;
    ws.send(Message::Text(String::from_utf8(header)?.trim_end().into()))
        .await?;
    let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / fps as f64));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut count = 0u64;
    let mut pass = 0usize;
    'outer: loop {
        for (k, (_, seq)) in recording.sequences.iter().enumerate() {
            let name = format!("in{index}-p{pass}-r{k}");
            for t in 0..seq.frames() {
                if count >= frames {
                    break 'outer;
                }
                let mut line = Vec::new();
                write_skeleton_csv(&mut line, false, &name, 1, "", &seq.slice_frames(t, t + 1))?;
                let mut line = String::from_utf8(line)?;
                // The row's frame column says t; the server counts frames from the repetition's start.
                line.truncate(line.trim_end().len());
                tick.tick().await;
                if let Ok(mut m) = sent.lock() {
                    m.insert((name.clone(), t as u64), Instant::now());
                }
                ws.send(Message::Text(line.into())).await?;
                count += 1;
            }
        }
        pass += 1;
    }
    // Let the last frames through before closing.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let _ = ws.close(None).await;
    Ok(count)
}

fn start_server(
    cmd: &LoadCmd,
    assessor: &std::path::Path,
    recogniser: &std::path::Path,
) -> Result<(Child, SocketAddr)> {
    let port = TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse()?;
    let child = Command::new(std::env::current_exe()?)
        .args(["serve", "--assessor"])
        .arg(assessor)
        .arg("--recogniser")
        .arg(recogniser)
        .args([
            "--addr",
            &addr.to_string(),
            "--predict",
            &cmd.predict.to_string(),
        ])
        .stdin(Stdio::null())
        .spawn()
        .context("starting bench-eval serve")?;
    Ok((child, addr))
}

/// Runs the load test.
pub fn run_load(cmd: &LoadCmd) -> Result<LoadReport> {
    // The demo's models and recording (trained once if missing).
    let serve = ServeCmd {
        assessor: None,
        recogniser: None,
        replay: None,
        speed: 1.0,
        looped: false,
        from_first_pose: false,
        input: None,
        addr: "127.0.0.1:0".parse()?,
        predict: cmd.predict,
        demo: true,
        demo_dir: cmd.demo_dir.clone(),
        seed: 7,
    };
    let (models, recording) = super::models::prepare(&serve)?;
    let Some(recording) = recording else {
        bail!("the demo has no recording in {}", cmd.demo_dir.display());
    };
    drop(models);
    let (_, assessor, _, recogniser) = super::models::demo_files(&cmd.demo_dir);
    let (mut child, addr) = start_server(cmd, &assessor, &recogniser)?;
    let result = drive(cmd, addr, Arc::new(recording), child.id());
    let _ = child.kill();
    let _ = child.wait();
    result
}

fn drive(
    cmd: &LoadCmd,
    addr: SocketAddr,
    recording: Arc<Recording>,
    pid: u32,
) -> Result<LoadReport> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    runtime.block_on(async {
        let up = Instant::now();
        while tokio::net::TcpStream::connect(addr).await.is_err() {
            if up.elapsed() > Duration::from_secs(60) {
                bail!("serve did not come up on {addr} within 60 s");
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let frames = (cmd.fps * cmd.seconds) as u64;
        let sent: Sent = Arc::new(Mutex::new(HashMap::new()));
        // Viewers stay until the inputs are done and their last frames are through.
        let stop = Instant::now() + Duration::from_secs(cmd.seconds as u64 + 4);
        let mut viewers = Vec::new();
        for v in 0..cmd.viewers + cmd.slow_viewers {
            let slow = v >= cmd.viewers;
            viewers.push((slow, tokio::spawn(viewer(addr, sent.clone(), slow, stop))));
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
        let mut rss = vec![rss_kib(pid)];
        eprintln!(
            "serve-load: {} viewers (+{} slow), {} inputs at {} frames a second for {} s, server at {addr}",
            cmd.viewers, cmd.slow_viewers, cmd.inputs, cmd.fps, cmd.seconds
        );
        let mut inputs = Vec::new();
        for i in 0..cmd.inputs {
            inputs.push(tokio::spawn(input(
                addr,
                i,
                recording.clone(),
                sent.clone(),
                cmd.fps,
                frames,
            )));
        }
        let started = Instant::now();
        while inputs.iter().any(|h| !h.is_finished()) {
            tokio::time::sleep(Duration::from_millis(250)).await;
            if started.elapsed().as_secs() as usize / 10 >= rss.len() {
                rss.push(rss_kib(pid));
                eprintln!(
                    "serve-load: {:.0} s, server RSS {} KiB",
                    started.elapsed().as_secs_f64(),
                    rss[rss.len() - 1]
                );
            }
        }
        let mut frames_sent = 0;
        for h in inputs {
            frames_sent += h.await??;
        }
        rss.push(rss_kib(pid));
        let mut fast = Seen::default();
        let mut slow = Seen::default();
        for (is_slow, h) in viewers {
            let s = h.await??;
            let g = if is_slow { &mut slow } else { &mut fast };
            g.delivered += s.delivered;
            g.dropped += s.dropped;
            g.bytes += s.bytes;
            g.errors += s.errors;
            g.latencies.extend(s.latencies);
            g.server.extend(s.server);
        }
        let group = |s: Seen, n: usize| ViewerGroup {
            viewers: n,
            expected: frames_sent * n as u64,
            delivered: s.delivered,
            dropped: s.dropped,
            latency_ms: stats(s.latencies),
            server_ms: stats(s.server),
        };
        Ok(LoadReport {
            inputs: cmd.inputs,
            fps: cmd.fps,
            seconds: cmd.seconds,
            frames_sent,
            message_bytes: fast.bytes / fast.delivered.max(1),
            errors: fast.errors + slow.errors,
            fast: group(fast, cmd.viewers),
            slow: group(slow, cmd.slow_viewers),
            rss_kib: rss,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_found_without_parsing() {
        let t = r#"{"action":null,"assess":{"frame":12,"sequence":"in0-p0-r1"},"type":"frame"}"#;
        assert_eq!(field(t, "type"), Some("frame"));
        assert_eq!(field(t, "frame"), Some("12"));
        assert_eq!(field(t, "sequence"), Some("in0-p0-r1"));
        assert_eq!(field(t, "missing"), None);
        let s = stats(vec![3.0, 1.0, 2.0]).unwrap();
        assert_eq!((s.median, s.max), (2.0, 3.0));
        assert!(stats(Vec::new()).is_none());
    }
}
