//! `bench-eval render`: synthetic frames, strips and GIFs of the requested size, clear errors for bad ids and
//! frames, the per-file CAD-60 path with missing joints on a file written from the specification, and, with
//! `SOM_DATASETS` set, one UI-PRMD and one CAD-60 frame that must look like a standing or squatting person.
//! (The drawing itself, missing joints and the turn to the viewer included, is tested in `features::draw`;
//! the synthetic ids in `features::synth`.)

use std::path::{Path, PathBuf};

use bench_eval::render::{
    frames_to_draw, load_skeleton, parse_size, prepare, render, Output, RenderArgs, GIF_MAX_FRAMES,
};
use features::projection::View;
use features::Layout;
use image::{AnimationDecoder, ImageReader};

fn args(dataset: &str, sequence: &str, output: Output, out: PathBuf) -> RenderArgs {
    RenderArgs {
        dataset: dataset.to_string(),
        sequence: sequence.to_string(),
        output,
        view: View::Front,
        size: Some((200, 150)),
        datasets: None,
        layout: None,
        seed: None,
        out,
    }
}

fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    let image = ImageReader::open(path)
        .unwrap()
        .with_guessed_format()
        .unwrap()
        .decode()
        .unwrap()
        .to_rgb8();
    // Something was drawn: not every pixel is the white background.
    assert!(
        image.pixels().any(|p| p.0 != [255, 255, 255]),
        "{} is blank",
        path.display()
    );
    image.dimensions()
}

#[test]
fn a_synthetic_frame_is_a_png_of_the_requested_size() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sub/squat.png");
    let r = render(&args(
        "synthetic",
        "squat-s1-r1",
        Output::Frame(Some(10)),
        out.clone(),
    ))
    .unwrap();
    assert_eq!(png_size(&out), (200, 150));
    assert_eq!((r.width, r.height), (200, 150));
    assert_eq!(r.frames_drawn, vec![10]);
    assert_eq!(r.label.as_deref(), Some("squat"));
    assert!(r.source.contains("synthetic"), "{}", r.source);
}

#[test]
fn a_synthetic_strip_has_one_panel_per_frame() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("strip.png");
    let mut a = args(
        "synthetic",
        "squat-knees-in-s2-r3",
        Output::Strip(5),
        out.clone(),
    );
    a.view = View::Side;
    let r = render(&a).unwrap();
    assert_eq!(png_size(&out), (5 * 200, 150));
    assert_eq!(r.frames_drawn.len(), 5);
    assert_eq!(r.frames_drawn[0], 0);
    assert_eq!(*r.frames_drawn.last().unwrap(), r.frames - 1);
}

#[test]
fn a_synthetic_gif_is_subsampled_and_of_the_requested_size() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("walk.gif");
    let mut a = args("synthetic", "walk-s1-r1", Output::Gif, out.clone());
    a.size = Some((120, 100));
    a.layout = Some(Layout::Cad60);
    let r = render(&a).unwrap();
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[..6], b"GIF89a");
    let decoder = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(bytes)).unwrap();
    let frames = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), r.frames_drawn.len());
    assert!(frames.len() <= GIF_MAX_FRAMES);
    for f in &frames {
        assert_eq!(f.buffer().dimensions(), (120, 100));
    }
    // Walking at 30 Hz for about 3 s has more than 60 frames: every other frame is kept.
    assert!(r.frames > GIF_MAX_FRAMES, "{} frames", r.frames);
    assert!(frames.len() < r.frames);
}

#[test]
fn gif_subsampling_keeps_at_most_sixty_frames_and_frame_numbers_are_checked() {
    for n in [1, 59, 60, 61, 119, 1870] {
        let picks = frames_to_draw(Output::Gif, n, "x").unwrap();
        assert!(picks.len() <= GIF_MAX_FRAMES && !picks.is_empty(), "{n}");
        assert_eq!(picks[0], 0);
        assert!(*picks.last().unwrap() < n);
    }
    assert_eq!(frames_to_draw(Output::Gif, 40, "x").unwrap().len(), 40);
    assert_eq!(
        frames_to_draw(Output::Frame(None), 9, "x").unwrap(),
        vec![4]
    );
    let e = frames_to_draw(Output::Frame(Some(9)), 9, "m01_s01_e01").unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("m01_s01_e01") && text.contains("9 frames") && text.contains("0 to 8"),
        "{text}"
    );
    assert!(frames_to_draw(Output::Strip(0), 9, "x").is_err());
}

#[test]
fn bad_ids_frames_datasets_and_sizes_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png");
    let message = |a: RenderArgs| format!("{:#}", render(&a).unwrap_err());

    let m = message(args(
        "synthetic",
        "squat-s9-r1",
        Output::Frame(None),
        out.clone(),
    ));
    assert!(
        m.contains("squat-s9-r1") && m.contains("squat-s1-r1"),
        "{m}"
    );
    let m = message(args(
        "synthetic",
        "jump-s1-r1",
        Output::Frame(None),
        out.clone(),
    ));
    assert!(m.contains("actions: walk"), "{m}");
    let m = message(args(
        "synthetic",
        "walk-knees-in-s1-r1",
        Output::Frame(None),
        out.clone(),
    ));
    assert!(m.contains("unknown synthetic sequence"), "{m}");

    let m = message(args(
        "synthetic",
        "squat-s1-r1",
        Output::Frame(Some(100_000)),
        out.clone(),
    ));
    assert!(m.contains("--frame 100000 is out of range"), "{m}");

    let m = message(args("mnist", "1", Output::Frame(None), out.clone()));
    assert!(
        m.contains("unknown dataset 'mnist'") && m.contains("ui-prmd"),
        "{m}"
    );

    let mut a = args("cad60", "0510160858", Output::Frame(None), out.clone());
    a.datasets = Some(dir.path().to_path_buf());
    let m = message(a);
    assert!(
        m.contains("cad60: not found") && m.contains("download"),
        "{m}"
    );

    let mut a = args("ui-prmd", "m01_s01_e01", Output::Frame(None), out.clone());
    a.layout = Some(Layout::UiPrmd);
    let m = message(a);
    assert!(m.contains("only apply to --dataset synthetic"), "{m}");

    assert!(!out.exists(), "no file is written on an error");
    assert_eq!(parse_size("640x480").unwrap(), (640, 480));
    for bad in ["640", "0x10", "ax10", "99999x10", ""] {
        assert!(parse_size(bad).is_err(), "{bad}");
    }
}

/// One CAD-60 frame line from the specification: frame number, joints 1-11 as 9 orientation values, an
/// orientation confidence, x, y, z and a confidence, joints 12-15 as x, y, z, confidence, a trailing comma.
fn cad60_line(frame: usize, joints: &[[f64; 3]; 15], confidence: &[f64; 15]) -> String {
    let mut fields = vec![frame.to_string()];
    for (j, p) in joints.iter().enumerate() {
        if j < 11 {
            fields.extend(["1", "0", "0", "0", "1", "0", "0", "0", "1", "1"].map(String::from));
        }
        fields.extend(p.iter().map(|v| format!("{v:.1}")));
        fields.push(format!("{}", confidence[j]));
    }
    format!("{},\n", fields.join(","))
}

/// A person standing 2 m in front of the sensor, facing it (person's left at -x), millimetres.
const STANDING: [[f64; 3]; 15] = [
    [0.0, 700.0, 2000.0],    // head
    [0.0, 500.0, 2000.0],    // neck
    [0.0, 250.0, 2000.0],    // torso
    [-200.0, 500.0, 2000.0], // left shoulder
    [-250.0, 250.0, 2000.0], // left elbow
    [200.0, 500.0, 2000.0],  // right shoulder
    [250.0, 250.0, 2000.0],  // right elbow
    [-100.0, 0.0, 2000.0],   // left hip
    [-100.0, -400.0, 2000.0],
    [100.0, 0.0, 2000.0], // right hip
    [100.0, -400.0, 2000.0],
    [-270.0, 0.0, 2000.0],    // left hand
    [270.0, 0.0, 2000.0],     // right hand
    [-100.0, -800.0, 2000.0], // left foot
    [100.0, -800.0, 2000.0],
];

#[test]
fn a_cad60_file_is_read_alone_with_missing_joints_filled_and_turned_to_face_the_viewer() {
    let root = tempfile::tempdir().unwrap();
    let skeletons = root.path().join("cad60/data2");
    std::fs::create_dir_all(&skeletons).unwrap();
    let mut text = String::new();
    let mut moved = STANDING;
    for (t, conf) in [[1.0; 15], [1.0; 15], [1.0; 15]].iter_mut().enumerate() {
        if t == 1 {
            // The head is lost in the middle frame, and its position reads (0, 0, 0) as OpenNI gives it.
            conf[0] = 0.0;
            moved[0] = [0.0, 0.0, 0.0];
        } else {
            moved[0] = STANDING[0];
        }
        // The right foot is never seen.
        conf[14] = 0.0;
        text.push_str(&cad60_line(t + 1, &moved, conf));
    }
    text.push_str("END\n");
    std::fs::write(skeletons.join("0510160858.txt"), &text).unwrap();
    std::fs::write(
        root.path().join("cad60/labels.csv"),
        "sequence_id,person,activity\n0510160858,2,still\n",
    )
    .unwrap();

    let out = root.path().join("frame.png");
    let mut a = args("cad60", "0510160858", Output::Frame(Some(1)), out.clone());
    a.datasets = Some(root.path().to_path_buf());
    let r = render(&a).unwrap();
    assert_eq!(png_size(&out), (200, 150));
    assert_eq!(r.label.as_deref(), Some("still"));
    // The head and the never-seen right foot were filled in the frame drawn.
    assert_eq!(r.filled, 2);
    assert!(r.source.contains("0510160858.txt"), "{}", r.source);

    // Read in metres with its confidences, so that the drawing (tested in features::draw) fills and turns it.
    let (seq, _) = load_skeleton(&a).unwrap();
    assert!((seq.positions_in_metres()[[0, 0, 1]] - 0.7).abs() < 1e-9);
    assert_eq!(seq.confidence.as_ref().map(|c| c[[1, 0]]), Some(0.0));
    let p = prepare(&seq, true).unwrap().skeleton.positions().to_owned();
    assert!((p[[1, 0, 1]] - 0.7).abs() < 1e-9, "head y {}", p[[1, 0, 1]]);

    a.sequence = "0510160859".to_string();
    let m = format!("{:#}", render(&a).unwrap_err());
    assert!(
        m.contains("no sequence '0510160859'") && m.contains("0510160858"),
        "{m}"
    );

    // A broken file names itself and what was expected.
    std::fs::write(skeletons.join("0510160858.txt"), "1,2,3,\nEND\n").unwrap();
    a.sequence = "0510160858".to_string();
    let m = format!("{:#}", render(&a).unwrap_err());
    assert!(m.contains("0510160858.txt") && m.contains("171"), "{m}");
}

fn real_root(test: &str) -> Option<PathBuf> {
    datasets::dataset_root_or_skip(test)
}

#[test]
fn real_ui_prmd_deep_squat_frames_look_like_a_person() {
    let Some(root) = real_root("ui-prmd") else {
        return;
    };
    if !root.join("ui-prmd").is_dir() {
        datasets::skip_test(&format!("no ui-prmd folder under {}", root.display()));
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    for id in ["m01_s01_e01", "m01_s01_e01_inc"] {
        let out = dir.path().join(format!("{id}.png"));
        let mut a = args("ui-prmd", id, Output::Frame(None), out.clone());
        a.datasets = Some(root.clone());
        let r = render(&a).unwrap();
        assert_eq!(png_size(&out), (200, 150));
        assert_eq!(r.label.as_deref(), Some("deep squat"));
        let (seq, _) = load_skeleton(&a).unwrap();
        let prepared = prepare(&seq, true).unwrap();
        let p = prepared.skeleton.positions();
        for t in [0, r.frames_drawn[0], seq.frames() - 1] {
            let y = |j: usize| p[[t, j, 1]];
            // Head (4) above the neck (3) above the waist (0) above the feet (16, 20), knees (15, 19) above
            // the feet (at the bottom of a deep squat the waist may be below the knees).
            assert!(y(4) > y(3) && y(3) > y(0), "{id} frame {t}");
            assert!(
                y(0) > y(16) && y(15) > y(16) && y(0) > y(20) && y(19) > y(20),
                "{id} frame {t}"
            );
            if t == 0 {
                assert!(y(0) > y(15) && y(0) > y(19), "{id}: standing at the start");
            }
            // Front view: the person's left hip (14) on the viewer's right (+x) of the right hip (18).
            assert!(p[[t, 14, 0]] > p[[t, 18, 0]], "{id} frame {t}");
        }
        // A deep squat: the waist is lower in the middle of the repetition than at its start.
        let mid = seq.frames() / 2;
        assert!(p[[mid, 0, 1]] < p[[0, 0, 1]] - 0.15, "{id}");
    }
}

#[test]
fn real_cad60_frame_looks_like_a_person() {
    let Some(root) = real_root("cad60") else {
        return;
    };
    if !root.join("cad60").is_dir() {
        datasets::skip_test(&format!("no cad60 folder under {}", root.display()));
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cad60.png");
    let mut a = args("cad60", "0510160858", Output::Frame(Some(0)), out.clone());
    a.datasets = Some(root);
    a.size = Some((160, 240));
    let r = render(&a).unwrap();
    assert_eq!(png_size(&out), (160, 240));
    assert_eq!(r.label.as_deref(), Some("still"));
    let (seq, _) = load_skeleton(&a).unwrap();
    assert_eq!(seq.frames(), 482);
    let prepared = prepare(&seq, true).unwrap();
    let p = prepared.skeleton.positions();
    let y = |j: usize| p[[0, j, 1]];
    // Head above neck above torso above the knees above the feet.
    assert!(y(0) > y(1) && y(1) > y(2) && y(2) > y(8) && y(8) > y(13));
    // Turned to face the viewer: the left shoulder (3) on the viewer's right of the right shoulder (5).
    assert!(p[[0, 3, 0]] > p[[0, 5, 0]]);
}
