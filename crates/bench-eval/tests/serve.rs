//! `bench-eval serve` over its sockets: the messages' schema and order, the numbers against `assess --input
//! -` on the same recording, and bad input on every entrance (input socket, viewer socket, upload) answered
//! with an error while the server goes on serving.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use bench_eval::serve::engine::Models;
use bench_eval::serve::replay::ReplayOptions;
use futures_util::{SinkExt as _, StreamExt as _};
use serde_json::Value;
use tokio::io::{AsyncReadExt as _, AsyncWriteExt as _};
use tokio_tungstenite::tungstenite::Message;

type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

const WAIT: Duration = Duration::from_secs(120);

struct Fixture {
    assessor: PathBuf,
    recogniser: PathBuf,
    /// The header and the rows of the first two repetitions of the exported recording.
    short: String,
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().expect("runs bench-eval");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8")
}

/// A synthetic assessor of person 1's squats, a recogniser trained without person 1, and a short recording
/// of person 1 (one held-out correct repetition, one incorrect), made once for all the tests.
fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("serve-fixture");
        std::fs::create_dir_all(&dir).unwrap();
        let assessor = dir.join("a.model");
        let recogniser = dir.join("r.model");
        let csv = dir.join("person1.csv");
        let bin = env!("CARGO_BIN_EXE_bench-eval");
        run_ok(
            Command::new(bin)
                .args(["assess-train", "--dataset", "synthetic", "--subject", "1"])
                .arg("--out")
                .arg(&assessor)
                .arg("--export-csv")
                .arg(&csv),
        );
        run_ok(
            Command::new(bin)
                .args(["recognise-train", "--dataset", "synthetic"])
                .args(["--exclude-subject", "1", "--out"])
                .arg(&recogniser),
        );
        let text = std::fs::read_to_string(&csv).unwrap();
        let mut lines = text.lines();
        let mut short = format!("{}\n", lines.next().unwrap());
        let mut sequences = Vec::new();
        for line in lines {
            let seq = line.split(',').next().unwrap().to_string();
            if !sequences.contains(&seq) {
                if sequences.len() == 2 {
                    break;
                }
                sequences.push(seq);
            }
            short.push_str(line);
            short.push('\n');
        }
        Fixture {
            assessor,
            recogniser,
            short,
        }
    })
}

fn models(f: &Fixture) -> Arc<Models> {
    models_held(f, false)
}

fn models_held(f: &Fixture, from_first_pose: bool) -> Arc<Models> {
    Arc::new(Models {
        assessor: bench_eval::assess_cli::load_model(&f.assessor).unwrap(),
        recogniser: Some(bench_eval::serve::models::load_recogniser(&f.recogniser).unwrap()),
        predict: 30,
        recognise_from_first_pose: from_first_pose,
        description: "test".into(),
    })
}

/// Each repetition's frame messages' `action.frame_label`, in order, through one engine.
fn frame_labels(models: &Models, csv: &str) -> Vec<Vec<Value>> {
    let mut engine = bench_eval::serve::engine::Engine::new("t", models);
    let mut reps: Vec<Vec<Value>> = Vec::new();
    let mut last = None;
    for (i, line) in csv.lines().enumerate() {
        for m in engine.push_line(line, i + 1, "test.csv") {
            let v: Value = serde_json::from_str(&m.text).unwrap();
            assert_ne!(v["type"], "error", "{v}");
            if v["type"] != "frame" {
                continue;
            }
            if last.as_ref() != Some(&v["repetition"]) {
                last = Some(v["repetition"].clone());
                reps.push(Vec::new());
            }
            reps.last_mut()
                .unwrap()
                .push(v["action"]["frame_label"].clone());
        }
    }
    reps
}

/// A recogniser of the joints with the feet (45 values a frame, a model `fit` chooses with the `feet`
/// candidate) is served too: every frame of the recording gets its feet, and the frames are labelled
/// without an error; a recogniser of any other width is refused on load, naming the file.
#[test]
fn a_recogniser_of_the_joints_with_the_feet_gets_them_from_every_frame() {
    use features::synth::{generate_sequence, Action, SynthConfig};
    use hierarchy::{ArchitectureConfig, Hierarchy, TrainingSequence};
    let f = fixture();
    let config = SynthConfig {
        layout: features::Layout::UiPrmd,
        ..SynthConfig::default()
    };
    let mut poses = Vec::new();
    for (label, action) in [Action::Squat, Action::Wave].into_iter().enumerate() {
        for subject in 2..4 {
            let seq = generate_sequence(&config, subject, action, None, 0).unwrap();
            let p = features::encode::recognition_joints_with_feet(&seq.skeleton).unwrap();
            poses.push((p, label as u32));
        }
    }
    let training: Vec<TrainingSequence> = poses
        .iter()
        .map(|(p, l)| TrainingSequence::labelled(p.view(), *l))
        .collect();
    let names = ["squat (synthetic)".to_string(), "wave".to_string()];
    let (model, _) = Hierarchy::train(
        &ArchitectureConfig::architecture_b(),
        &names,
        &training,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(model.pose_dim(), 45);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("feet.model");
    model.save(&path).unwrap();
    let models = Models {
        assessor: bench_eval::assess_cli::load_model(&f.assessor).unwrap(),
        recogniser: Some(bench_eval::serve::models::load_recogniser(&path).unwrap()),
        predict: 30,
        recognise_from_first_pose: false,
        description: "test".into(),
    };
    let reps = frame_labels(&models, &f.short);
    assert_eq!(reps.len(), 2);
    assert!(
        reps.iter().flatten().any(|l| l.is_string()),
        "some frames are labelled: {reps:?}"
    );
    // A model of another width (here 6 values a frame) is not a recogniser serve can feed.
    let narrow: Vec<TrainingSequence> = poses
        .iter()
        .map(|(p, l)| TrainingSequence::labelled(p.slice(ndarray::s![.., 39..]), *l))
        .collect();
    let (model, _) = Hierarchy::train(
        &ArchitectureConfig::architecture_b(),
        &names,
        &narrow,
        &mut |_| {},
    )
    .unwrap();
    let odd = dir.path().join("odd.model");
    model.save(&odd).unwrap();
    let err = format!(
        "{:#}",
        bench_eval::serve::models::load_recogniser(&odd).unwrap_err()
    );
    assert!(err.contains("odd.model") && err.contains("45"), "{err}");
}

#[test]
fn from_first_pose_names_an_action_from_each_repetitions_first_frame() {
    let f = fixture();
    let plain = frame_labels(&models_held(f, false), &f.short);
    let held = frame_labels(&models_held(f, true), &f.short);
    assert_eq!(plain.len(), 2, "two repetitions");
    assert_eq!(held.len(), 2);
    let warm = models(f).recogniser.as_ref().unwrap().warm_up();
    assert!(warm > 0);
    for (p, h) in plain.iter().zip(&held) {
        assert_eq!(p.len(), h.len(), "one message a frame either way");
        // Plain: the warm-up's frames name nothing; held: every frame names an action.
        assert!(p[..warm.min(p.len())].iter().all(Value::is_null), "{p:?}");
        assert!(h.iter().all(Value::is_string), "{h:?}");
    }
    let hello = models_held(f, true).hello(&Value::Null, 0);
    assert_eq!(hello["from_first_pose"], true);
}

async fn connect(addr: std::net::SocketAddr, path: &str) -> Socket {
    tokio_tungstenite::connect_async(format!("ws://{addr}{path}"))
        .await
        .expect("connects")
        .0
}

/// The next text message, as JSON.
async fn next(ws: &mut Socket) -> Value {
    loop {
        let m = tokio::time::timeout(WAIT, ws.next())
            .await
            .expect("a message in time")
            .expect("the socket is open")
            .expect("a message");
        if let Message::Text(t) = m {
            return serde_json::from_str(t.as_str()).expect("JSON");
        }
    }
}

/// The next message of `kind` (skipping the replay's `state` messages and others).
async fn next_of(ws: &mut Socket, kind: &str) -> Value {
    loop {
        let m = next(ws).await;
        if m["type"] == kind {
            return m;
        }
    }
}

/// Frame messages arriving in the next 600 ms.
async fn quiet(viewer: &mut Socket) -> usize {
    let mut frames = 0;
    let until = tokio::time::Instant::now() + Duration::from_millis(600);
    while let Ok(Some(Ok(Message::Text(t)))) = tokio::time::timeout_at(until, viewer.next()).await {
        frames += t.as_str().contains("\"type\":\"frame\"") as usize;
    }
    frames
}

fn without_latency(mut v: Value) -> Value {
    v.as_object_mut().unwrap().remove("latency_us");
    v
}

/// A raw HTTP/1.1 request; returns the status code and the body.
async fn http(addr: std::net::SocketAddr, head: &str, body: &[u8]) -> (u16, String) {
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    let request = format!("{head}\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
    s.write_all(request.as_bytes()).await.unwrap();
    // The server may answer (and close) before it has read a body it refuses.
    let _ = s.write_all(body).await;
    let mut out = Vec::new();
    let _ = tokio::time::timeout(WAIT, s.read_to_end(&mut out)).await;
    let text = String::from_utf8_lossy(&out).into_owned();
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text.split("\r\n\r\n").nth(1).unwrap_or("").to_string();
    (status, body)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frame_messages_carry_the_numbers_of_assess_in_order() {
    let f = fixture();
    // `assess --input -` on the recording.
    let mut child = Command::new(env!("CARGO_BIN_EXE_bench-eval"))
        .args(["assess", "--model"])
        .arg(&f.assessor)
        .args(["--input", "-", "--predict", "30"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    // Written from a thread: assess writes its output while it reads, and a full pipe would block both.
    let mut stdin = child.stdin.take().unwrap();
    let rows = f.short.clone();
    let writer = std::thread::spawn(move || stdin.write_all(rows.as_bytes()));
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    assert!(out.status.success());
    let want: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| without_latency(serde_json::from_str(l).unwrap()))
        .collect();
    assert!(want.len() > 60, "{} frames", want.len());

    let models = models(f);
    let classes = models.recogniser.as_ref().unwrap().class_names().to_vec();
    let options = ReplayOptions {
        speed: 1.0,
        looped: false,
    };
    let server = bench_eval::serve::start(models, "127.0.0.1:0".parse().unwrap(), None, options)
        .await
        .unwrap();
    let mut viewer = connect(server.addr, "/ws").await;
    let hello = next(&mut viewer).await;
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["joints"].as_array().unwrap().len(), 13);
    assert_eq!(hello["joint_thresholds"].as_array().unwrap().len(), 13);
    assert!(!hello["bones"].as_array().unwrap().is_empty());
    assert_eq!(hello["classes"], serde_json::json!(classes));
    assert!(hello["threshold"].as_f64().unwrap() > 0.0);

    // The recording over an input socket, a few lines a message.
    let mut input = connect(server.addr, "/input").await;
    let lines: Vec<&str> = f.short.lines().collect();
    for chunk in lines.chunks(7) {
        input
            .send(Message::Text(chunk.join("\n").into()))
            .await
            .unwrap();
    }
    input.close(None).await.unwrap();

    let mut frames = Vec::new();
    let mut repetitions = Vec::new();
    let mut last_n = 0;
    while repetitions.len() < 2 {
        let m = next(&mut viewer).await;
        if m["type"] == "state" {
            continue;
        }
        assert_eq!(m["stream"], "input-1", "{m}");
        let n = m["n"].as_u64().unwrap();
        assert!(n > last_n, "messages of a stream are numbered in order");
        last_n = n;
        match m["type"].as_str().unwrap() {
            "frame" => frames.push(m),
            "repetition" => {
                assert_eq!(m["number"], repetitions.len() + 1);
                // A repetition's verdict follows its last frame.
                let seq = &frames.last().unwrap()["assess"]["sequence"];
                assert_eq!(&m["sequence"], seq);
                repetitions.push(m);
            }
            other => panic!("unexpected {other}: {m}"),
        }
    }
    assert_eq!(frames.len(), want.len());
    let mut saw_action = false;
    let mut saw_off = false;
    for (m, w) in frames.iter().zip(&want) {
        assert_eq!(&without_latency(m["assess"].clone()), w);
        assert_eq!(m["pose"].as_array().unwrap().len(), 13);
        let warm = m["assess"]["feedback"].is_null();
        let n = if warm { 0 } else { 13 };
        assert_eq!(m["shares"].as_array().unwrap().len(), n);
        assert_eq!(m["off"].as_array().unwrap().len(), n);
        // Every off joint with a hint is named in the hint's text.
        for h in m["hints"].as_array().unwrap() {
            let joint = h["joint"].as_str().unwrap();
            assert!(h["text"]
                .as_str()
                .unwrap()
                .starts_with(&joint.replace('_', " ")));
        }
        saw_off |= m["off"]
            .as_array()
            .unwrap()
            .iter()
            .any(|o| o.as_bool() == Some(true));
        if let Some(label) = m["action"]["label"].as_str() {
            assert!(classes.iter().any(|c| c == label), "{label}");
            saw_action = true;
        }
    }
    assert!(saw_action, "the recogniser named an action");
    assert!(
        saw_off,
        "the incorrect repetition has joints above their threshold"
    );
    for r in &repetitions {
        assert!(r["text"].as_str().unwrap().contains("mistake"), "{r}");
    }
    server.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_input_gets_an_error_and_the_server_keeps_serving() {
    let f = fixture();
    let options = ReplayOptions {
        speed: 4.0,
        looped: false,
    };
    let server = bench_eval::serve::start(models(f), "127.0.0.1:0".parse().unwrap(), None, options)
        .await
        .unwrap();
    let addr = server.addr;
    let mut viewer = connect(addr, "/ws").await;
    assert_eq!(next(&mut viewer).await["type"], "hello");

    // The input socket: a bad header, then a good one, bad rows, binary, then a good row.
    let mut input = connect(addr, "/input").await;
    let mut lines = f.short.lines();
    let header = lines.next().unwrap();
    let row = lines.next().unwrap();
    let fields: Vec<&str> = row.split(',').collect();
    let mut nan = fields.clone();
    nan[6] = "nan";
    let bad: [(Message, &str); 5] = [
        (Message::Text("a,b,c".into()), "header"),
        (Message::Text(header.into()), ""),
        (Message::Text(nan.join(",").into()), "column 7"),
        (
            Message::Text(fields[..10].join(",").into()),
            "comma-separated values",
        ),
        (Message::Binary(vec![1, 2, 3].into()), "expected text"),
    ];
    for (m, expect) in bad {
        input.send(m).await.unwrap();
        if expect.is_empty() {
            continue;
        }
        let e = next(&mut input).await;
        assert_eq!(e["type"], "error", "{e}");
        assert!(e["error"].as_str().unwrap().contains(expect), "{e}");
        let seen = next_of(&mut viewer, "error").await;
        assert_eq!(seen["error"], e["error"], "viewers see the error too");
    }
    input.send(Message::Text(row.into())).await.unwrap();
    let frame = next_of(&mut viewer, "frame").await;
    assert_eq!(frame["assess"]["frame"], 0);

    // The viewer socket: a message that is not a control, an unknown action.
    for (text, expect) in [
        ("hello?", "not a control message"),
        (r#"{"type":"control","action":"fly"}"#, "unknown action"),
        (r#"{"type":"control","action":"speed","speed":-1}"#, "speed"),
    ] {
        viewer.send(Message::Text(text.into())).await.unwrap();
        let e = next_of(&mut viewer, "error").await;
        assert!(e["error"].as_str().unwrap().contains(expect), "{e}");
    }

    // Uploads: not a recording, too large, then a good one that is replayed.
    let (status, body) = http(
        addr,
        "POST /upload?name=bad.csv HTTP/1.1\r\nContent-Length: 9",
        b"not a csv",
    )
    .await;
    assert_eq!(status, 400, "{body}");
    assert!(body.contains("bad.csv"), "{body}");
    let big = 17 * 1024 * 1024;
    let (status, body) = http(
        addr,
        &format!("POST /upload?name=big.csv HTTP/1.1\r\nContent-Length: {big}"),
        &vec![b'1'; big],
    )
    .await;
    assert_eq!(status, 413, "{body}");
    assert!(body.contains("at most"), "{body}");
    let (status, body) = http(
        addr,
        &format!(
            "POST /upload?name=short.csv HTTP/1.1\r\nContent-Length: {}",
            f.short.len()
        ),
        f.short.as_bytes(),
    )
    .await;
    assert_eq!(status, 200, "{body}");
    let summary: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(summary["repetitions"], 2);
    loop {
        let m = next_of(&mut viewer, "frame").await;
        if m["stream"] == "replay" {
            assert_eq!(m["assess"]["frame"], 0);
            break;
        }
    }
    // Pause, then one step: exactly one more replay frame.
    viewer
        .send(Message::Text(
            r#"{"type":"control","action":"pause"}"#.into(),
        ))
        .await
        .unwrap();
    let mut last = 0;
    loop {
        let m = next(&mut viewer).await;
        if m["type"] == "frame" && m["stream"] == "replay" {
            last = m["assess"]["frame"].as_u64().unwrap();
        }
        if m["type"] == "state" && m["paused"] == true {
            break;
        }
    }
    assert_eq!(quiet(&mut viewer).await, 0, "paused: no frames");
    viewer
        .send(Message::Text(
            r#"{"type":"control","action":"step"}"#.into(),
        ))
        .await
        .unwrap();
    let m = next_of(&mut viewer, "frame").await;
    assert_eq!(m["assess"]["frame"].as_u64().unwrap(), last + 1);
    assert_eq!(quiet(&mut viewer).await, 0, "one step is one frame");
    let (status, page) = http(addr, "GET / HTTP/1.1", b"").await;
    assert_eq!(status, 200);
    assert!(page.contains("<canvas id=\"skeleton\""));
    let (status, js) = http(addr, "GET /page.js HTTP/1.1", b"").await;
    assert_eq!(status, 200);
    assert!(js.contains("new WebSocket"));
    server.stop().await.unwrap();
}
