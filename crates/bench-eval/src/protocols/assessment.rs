//! `ui-prmd-assessment`: the chapter's motion-assessment evaluation (Section 4, Tables 1 and 2) on UI-PRMD.
//!
//! - **Single-subject**: per person and movement, the 10 correct repetitions are split into 3 folds
//!   (repetition index mod 3); a model is trained on two folds and tests the third fold's correct
//!   repetitions and the same fold of that person's 10 incorrect ones, so every repetition is tested once.
//! - **Multi-subject**: per person and movement, a model is trained on the correct repetitions of the other
//!   nine people and tests the person's 10 correct and 10 incorrect repetitions.
//!
//! Positive = incorrect repetition. A repetition is flagged when its peak windowed feedback (f above the
//! threshold for `window` consecutive frames, [`assess::detect`]) exceeds the threshold. Thresholds: the
//! chapter's fixed f_T = 0.7, and the calibrated one chosen on held-out *training* repetitions only (inner
//! folds; by person in the multi-subject case). Also the area under the ROC curve over the threshold.
//! Without the real dataset it runs on synthetic squats and shoulder abductions and says so.

use std::path::Path;

use anyhow::{Context as _, Result};
use assess::render::{contact_sheet, render_repetition, RenderOptions};
use assess::{auc, roc_curve, AssessParams, AssessmentModel, Confusion};
use features::draw::{encode_gif, encode_png};
use features::synth::{generate_sequence, Action, Mistake, SynthConfig};
use features::{Layout, SkeletonSequence};
use plotters::prelude::*;
use serde::Serialize;
use serde_json::json;

use super::{markdown_table, Context, Outcome, SummaryRow};
use crate::plot::{ensure_font, FONT_FAMILY};
use datasets;

/// One line on the protocol.
pub const TITLE: &str =
    "Motion assessment (the chapter's Tables 1-2): single- and multi-subject TPR, TNR, PPV and ROC AUC";

/// The protocol id.
pub const ID: &str = "ui-prmd-assessment";

/// One repetition of the evaluation.
#[derive(Debug, Clone)]
pub struct Repetition {
    /// Movement (UI-PRMD m01..m10 as 1..10; synthetic exercises 1, 2).
    pub movement: u32,
    /// Person.
    pub subject: u32,
    /// Repetition number.
    pub repetition: u32,
    /// Correct execution.
    pub correct: bool,
    /// The joints.
    pub skeleton: SkeletonSequence,
}

/// The data of a run.
#[derive(Debug, Clone)]
pub struct AssessmentData {
    /// Every repetition.
    pub repetitions: Vec<Repetition>,
    /// Movement names, index = movement - 1.
    pub movements: Vec<String>,
    /// Unit of the positions.
    pub unit: String,
    /// What the data is.
    pub source: String,
    /// Real data.
    pub real: bool,
}

/// Loads UI-PRMD from the context's dataset root, or generates the synthetic substitute.
pub fn load_data(ctx: &Context) -> Result<AssessmentData> {
    match ctx.dataset_dir(datasets::DatasetId::UiPrmd) {
        Some(dir) => load_ui_prmd(&dir),
        None => synthetic_data(ctx.seed, if ctx.quick { 3 } else { 5 }),
    }
}

/// Loads every UI-PRMD repetition below `dir`.
pub fn load_ui_prmd(dir: &Path) -> Result<AssessmentData> {
    let ds = datasets::ui_prmd::load(dir).with_context(|| format!("loading {}", dir.display()))?;
    let mut repetitions = Vec::with_capacity(ds.sequences.len());
    for s in ds.sequences {
        let movement = s
            .movement
            .with_context(|| format!("sequence {} has no movement number", s.id))?;
        let skeleton = SkeletonSequence::new(s.layout, s.positions, None)
            .with_context(|| format!("sequence {}", s.id))?;
        repetitions.push(Repetition {
            movement,
            subject: s.subject,
            repetition: s.repetition.unwrap_or(0),
            correct: s.correct.unwrap_or(true),
            skeleton,
        });
    }
    Ok(AssessmentData {
        repetitions,
        movements: datasets::ui_prmd::MOVEMENTS
            .iter()
            .map(|m| m.to_string())
            .collect(),
        unit: "cm".into(),
        source: "UI-PRMD Kinect (real)".into(),
        real: true,
    })
}

/// Synthetic substitute: squats and shoulder abductions, `subjects` people, 10 correct and 10 incorrect
/// repetitions each (the mistakes in turn), UI-PRMD layout, 1 cm sensor noise.
pub fn synthetic_data(seed: u64, subjects: usize) -> Result<AssessmentData> {
    let config = SynthConfig {
        layout: Layout::UiPrmd,
        seed,
        noise_std: 0.01,
        ..SynthConfig::default()
    };
    let mut repetitions = Vec::new();
    for (m, action) in [Action::Squat, Action::ShoulderAbduction]
        .into_iter()
        .enumerate()
    {
        for subject in 0..subjects {
            for r in 0..10 {
                let ok = generate_sequence(&config, subject, action, None, r)?;
                let mistakes: &[Mistake] = action.mistakes();
                let mistake = mistakes[r % mistakes.len()];
                let bad = generate_sequence(&config, subject, action, Some(mistake), r)?;
                for (seq, correct) in [(ok, true), (bad, false)] {
                    repetitions.push(Repetition {
                        movement: m as u32 + 1,
                        subject: subject as u32 + 1,
                        repetition: r as u32 + 1,
                        correct,
                        skeleton: seq.skeleton,
                    });
                }
            }
        }
    }
    Ok(AssessmentData {
        repetitions,
        movements: vec![
            "squat (synthetic)".into(),
            "shoulder abduction (synthetic)".into(),
        ],
        unit: "m".into(),
        source: "synthetic squats and shoulder abductions (features::synth), not real data".into(),
        real: false,
    })
}

/// The parameters the protocol uses (chosen before looking at any test repetition; see the results file).
pub fn protocol_params(seed: u64, quick: bool) -> AssessParams {
    let mut p = AssessParams {
        seed,
        ..AssessParams::default()
    };
    p.integration.gwr.activity_threshold = 0.85;
    p.integration.gwr.max_nodes = 1000;
    if quick {
        p.layer1_epochs = 4;
        p.integration_epochs = 4;
    } else {
        p.layer1_epochs = 8;
        p.integration_epochs = 10;
    }
    p
}

/// One tested repetition.
#[derive(Debug, Clone, Serialize)]
pub struct Tested {
    /// Movement.
    pub movement: u32,
    /// Person.
    pub subject: u32,
    /// Repetition.
    pub repetition: u32,
    /// Correct execution.
    pub correct: bool,
    /// Peak windowed f_Omega.
    pub score: f64,
    /// Peak windowed f_b.
    pub score_baseline: f64,
    /// The model's calibrated f_Omega threshold.
    pub threshold: f64,
    /// The model's calibrated f_b threshold.
    pub threshold_baseline: f64,
    /// Thresholds at other percentiles of the same held-out training scores ([`SWEEP`]), f_Omega.
    pub sweep: Vec<f64>,
    /// The same for f_b.
    pub sweep_baseline: Vec<f64>,
}

/// Percentiles of the held-out correct training scores reported beside the default (100).
pub const SWEEP: [f64; 4] = [50.0, 75.0, 90.0, 100.0];

fn test_with(model: &AssessmentModel, reps: &[&Repetition], out: &mut Vec<Tested>) -> Result<()> {
    let t = model.thresholds();
    for r in reps {
        let a = model.assess(&r.skeleton)?;
        out.push(Tested {
            movement: r.movement,
            subject: r.subject,
            repetition: r.repetition,
            correct: r.correct,
            score: a.score,
            score_baseline: a.score_baseline,
            threshold: t.threshold(),
            threshold_baseline: t.threshold_baseline(),
            sweep: SWEEP
                .iter()
                .map(|&q| assess::percentile(&t.held_out_scores, q).unwrap_or(f64::NAN))
                .collect(),
            sweep_baseline: SWEEP
                .iter()
                .map(|&q| assess::percentile(&t.held_out_scores_baseline, q).unwrap_or(f64::NAN))
                .collect(),
        });
    }
    Ok(())
}

/// A unit of work: train one model, test some repetitions.
struct Task<'a> {
    train: Vec<&'a Repetition>,
    test: Vec<&'a Repetition>,
    grouped: bool,
}

/// What one worker did: (task index, tested repetitions).
type Done = Vec<(usize, Vec<Tested>)>;

fn run_tasks(
    tasks: &[Task<'_>],
    params: &AssessParams,
    unit: &str,
    ctx: &Context,
) -> Result<Vec<Tested>> {
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(tasks.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Result<Done>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| -> Result<Done> {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(task) = tasks.get(i) else { break };
                        let train: Vec<SkeletonSequence> =
                            task.train.iter().map(|r| r.skeleton.clone()).collect();
                        let model = if task.grouped {
                            let groups: Vec<u32> = task.train.iter().map(|r| r.subject).collect();
                            AssessmentModel::fit_grouped(params, &train, &groups, unit)?
                        } else {
                            AssessmentModel::fit(params, &train, unit)?
                        };
                        let mut out = Vec::new();
                        test_with(&model, &task.test, &mut out)?;
                        done.push((i, out));
                        if (i + 1) % 25 == 0 {
                            ctx.say(format!("{} of {} models", i + 1, tasks.len()));
                        }
                    }
                    Ok(done)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("worker panicked")))
            })
            .collect()
    });
    let mut all: Vec<(usize, Vec<Tested>)> = Vec::new();
    for r in results {
        all.extend(r?);
    }
    all.sort_by_key(|(i, _)| *i);
    Ok(all.into_iter().flat_map(|(_, t)| t).collect())
}

fn of(
    data: &AssessmentData,
    movement: u32,
    keep: impl Fn(&Repetition) -> bool,
) -> Vec<&Repetition> {
    let mut v: Vec<&Repetition> = data
        .repetitions
        .iter()
        .filter(|r| r.movement == movement && keep(r))
        .collect();
    v.sort_by_key(|r| (r.subject, r.repetition, !r.correct));
    v
}

fn subjects(data: &AssessmentData, movement: u32) -> Vec<u32> {
    let mut s: Vec<u32> = of(data, movement, |_| true)
        .iter()
        .map(|r| r.subject)
        .collect();
    s.sort_unstable();
    s.dedup();
    s
}

/// Single-subject evaluation of the given movements (and people, all when `people` is None).
pub fn single_subject(
    data: &AssessmentData,
    movements: &[u32],
    people: Option<&[u32]>,
    params: &AssessParams,
    ctx: &Context,
) -> Result<Vec<Tested>> {
    let mut tasks = Vec::new();
    for &m in movements {
        for s in subjects(data, m) {
            if people.is_some_and(|p| !p.contains(&s)) {
                continue;
            }
            let correct = of(data, m, |r| r.subject == s && r.correct);
            let incorrect = of(data, m, |r| r.subject == s && !r.correct);
            for fold in 0..3 {
                let train: Vec<&Repetition> = correct
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| i % 3 != fold)
                    .map(|(_, r)| *r)
                    .collect();
                let mut test: Vec<&Repetition> = correct
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| i % 3 == fold)
                    .map(|(_, r)| *r)
                    .collect();
                test.extend(
                    incorrect
                        .iter()
                        .enumerate()
                        .filter(|(i, _)| i % 3 == fold)
                        .map(|(_, r)| *r),
                );
                if !train.is_empty() {
                    tasks.push(Task {
                        train,
                        test,
                        grouped: false,
                    });
                }
            }
        }
    }
    ctx.say(format!("single-subject: {} models", tasks.len()));
    run_tasks(&tasks, params, &data.unit, ctx)
}

/// Multi-subject evaluation: train on the other people's correct repetitions.
pub fn multi_subject(
    data: &AssessmentData,
    movements: &[u32],
    people: Option<&[u32]>,
    params: &AssessParams,
    ctx: &Context,
) -> Result<Vec<Tested>> {
    let mut tasks = Vec::new();
    for &m in movements {
        for s in subjects(data, m) {
            if people.is_some_and(|p| !p.contains(&s)) {
                continue;
            }
            let train = of(data, m, |r| r.subject != s && r.correct);
            let test = of(data, m, |r| r.subject == s);
            if !train.is_empty() {
                tasks.push(Task {
                    train,
                    test,
                    grouped: true,
                });
            }
        }
    }
    ctx.say(format!("multi-subject: {} models", tasks.len()));
    run_tasks(&tasks, params, &data.unit, ctx)
}

/// The numbers of one table row.
#[derive(Debug, Clone, Serialize)]
pub struct RowStats {
    /// Counts with the calibrated threshold.
    pub calibrated: Confusion,
    /// Counts with the fixed f_T.
    pub fixed: Confusion,
    /// ROC AUC of the raw score over one global threshold.
    pub auc: Option<f64>,
    /// ROC AUC of score / the model's calibrated threshold.
    pub auc_relative: Option<f64>,
    /// The best TNR over global thresholds with TPR >= 0.95 (threshold chosen on the test data: an
    /// upper bound, for comparison only).
    pub oracle_tnr_at_tpr95: Option<f64>,
}

fn stats(tested: &[&Tested], baseline: bool, fixed_threshold: f64) -> RowStats {
    let mut calibrated = Confusion::default();
    let mut fixed = Confusion::default();
    let (mut sc, mut si, mut rc, mut ri) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for t in tested {
        let (score, threshold) = if baseline {
            (t.score_baseline, t.threshold_baseline)
        } else {
            (t.score, t.threshold)
        };
        calibrated.record(!t.correct, score > threshold);
        fixed.record(!t.correct, score > fixed_threshold);
        let relative = score / threshold.max(1e-12);
        if t.correct {
            sc.push(score);
            rc.push(relative);
        } else {
            si.push(score);
            ri.push(relative);
        }
    }
    let oracle = roc_curve(&sc, &si)
        .iter()
        .filter(|p| p.true_positive_rate >= 0.95)
        .map(|p| 1.0 - p.false_positive_rate)
        .fold(None, |best: Option<f64>, v| {
            Some(best.map_or(v, |b| b.max(v)))
        });
    RowStats {
        calibrated,
        fixed,
        auc: auc(&sc, &si),
        auc_relative: auc(&rc, &ri),
        oracle_tnr_at_tpr95: oracle,
    }
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.2}"))
}

fn confusion_cells(c: &Confusion) -> Vec<String> {
    vec![
        c.tp.to_string(),
        c.fn_.to_string(),
        c.tn.to_string(),
        c.fp.to_string(),
        fmt(c.tpr()),
        fmt(c.tnr()),
        fmt(c.ppv()),
    ]
}

/// The chapter's rows (powerlifting, private data): (exercise, f, TP, FN, TN, FP, TPR, TNR, PPV).
const CHAPTER_SINGLE: [(&str, &str, [&str; 7]); 6] = [
    ("E1", "f_b", ["35", "10", "33", "0", "0.77", "1", "1"]),
    ("E1", "f_Omega", ["35", "2", "41", "0", "0.97", "1", "1"]),
    ("E2", "f_b", ["24", "0", "20", "0", "1", "1", "1"]),
    ("E2", "f_Omega", ["24", "0", "20", "0", "1", "1", "1"]),
    ("E3", "f_b", ["63", "0", "26", "0", "1", "1", "1"]),
    ("E3", "f_Omega", ["63", "0", "26", "0", "1", "1", "1"]),
];
const CHAPTER_MULTI: [(&str, &str, [&str; 7]); 6] = [
    (
        "E1",
        "f_b",
        ["326", "1", "7", "151", "0.99", "0.04", "0.68"],
    ),
    (
        "E1",
        "f_Omega",
        ["328", "1", "13", "143", "0.99", "0.08", "0.70"],
    ),
    ("E2", "f_b", ["127", "2", "0", "121", "0.98", "0", "0.51"]),
    ("E2", "f_Omega", ["139", "0", "0", "111", "1", "0", "0.56"]),
    ("E3", "f_b", ["123", "0", "8", "41", "1", "0.16", "0.75"]),
    (
        "E3",
        "f_Omega",
        ["126", "0", "15", "31", "1", "0.33", "0.80"],
    ),
];

fn table(
    title: &str,
    tested: &[Tested],
    data: &AssessmentData,
    movements: &[u32],
    chapter: &[(&str, &str, [&str; 7])],
    fixed_threshold: f64,
) -> (String, serde_json::Value) {
    let header = [
        "movement",
        "f",
        "TP",
        "FN",
        "TN",
        "FP",
        "TPR",
        "TNR",
        "PPV",
        "AUC",
        "AUC (rel.)",
        "fixed f_T: TPR",
        "TNR",
        "PPV",
        "oracle TNR @ TPR>=0.95",
    ];
    let mut rows = Vec::new();
    let mut json_rows = Vec::new();
    let mut groups: Vec<(String, Vec<&Tested>)> = movements
        .iter()
        .map(|&m| {
            (
                data.movements
                    .get(m as usize - 1)
                    .cloned()
                    .unwrap_or_else(|| format!("m{m:02}")),
                tested.iter().filter(|t| t.movement == m).collect(),
            )
        })
        .collect();
    groups.push(("**all**".into(), tested.iter().collect()));
    for (name, items) in &groups {
        for (label, baseline) in [("f_b", true), ("f_Omega", false)] {
            let s = stats(items, baseline, fixed_threshold);
            let mut row = vec![name.clone(), label.to_string()];
            row.extend(confusion_cells(&s.calibrated));
            row.push(fmt(s.auc));
            row.push(fmt(s.auc_relative));
            row.push(fmt(s.fixed.tpr()));
            row.push(fmt(s.fixed.tnr()));
            row.push(fmt(s.fixed.ppv()));
            row.push(fmt(s.oracle_tnr_at_tpr95));
            rows.push(row);
            json_rows.push(json!({"movement": name, "feedback": label, "stats": s}));
        }
    }
    let mut text = format!(
        "### {title}\n\nOurs ({}; calibrated threshold unless marked fixed):\n\n",
        data.source
    );
    text.push_str(&markdown_table(&header, &rows));
    text.push_str("\nThe chapter's (3 powerlifting exercises, 17 athletes, private data; f_T = 0.7 over 100 frames):\n\n");
    let chapter_rows: Vec<Vec<String>> = chapter
        .iter()
        .map(|(e, f, cells)| {
            let mut r = vec![e.to_string(), f.to_string()];
            r.extend(cells.iter().map(|c| c.to_string()));
            r
        })
        .collect();
    text.push_str(&markdown_table(
        &["exercise", "f", "TP", "FN", "TN", "FP", "TPR", "TNR", "PPV"],
        &chapter_rows,
    ));
    (text, serde_json::Value::Array(json_rows))
}

fn sweep_table(single: &[Tested], multi: &[Tested]) -> String {
    let mut rows = Vec::new();
    for (name, tested) in [("single-subject", single), ("multi-subject", multi)] {
        for (k, q) in SWEEP.iter().enumerate() {
            for (label, baseline) in [("f_Omega", false), ("f_b", true)] {
                let mut c = Confusion::default();
                for t in tested {
                    let (score, thr) = if baseline {
                        (t.score_baseline, t.sweep_baseline[k])
                    } else {
                        (t.score, t.sweep[k])
                    };
                    c.record(!t.correct, score > thr);
                }
                rows.push(vec![
                    name.to_string(),
                    format!("{q:.0}"),
                    label.to_string(),
                    fmt(c.tpr()),
                    fmt(c.tnr()),
                    fmt(c.ppv()),
                ]);
            }
        }
    }
    markdown_table(&["setting", "percentile", "f", "TPR", "TNR", "PPV"], &rows)
}

fn roc_plot(path: &Path, panels: &[(&str, &[Tested])]) -> Result<()> {
    ensure_font();
    let mut buffer = crate::output::rgb_buffer(1000, 500);
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (1000, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for ((title, tested), area) in panels.iter().zip(areas.iter()) {
            let mut chart = ChartBuilder::on(area)
                .caption(*title, (FONT_FAMILY, 20))
                .margin(14)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..1.0, 0.0..1.0)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            chart
                .configure_mesh()
                .x_desc("false positive rate (correct flagged)")
                .y_desc("true positive rate (incorrect flagged)")
                .label_style((FONT_FAMILY, 13))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            for (name, baseline, colour) in [
                ("f_Omega", false, RGBColor(214, 39, 40)),
                ("f_b (pose only)", true, RGBColor(31, 119, 180)),
            ] {
                let pick = |t: &Tested| if baseline { t.score_baseline } else { t.score };
                let c: Vec<f64> = tested.iter().filter(|t| t.correct).map(pick).collect();
                let i: Vec<f64> = tested.iter().filter(|t| !t.correct).map(pick).collect();
                let pts: Vec<(f64, f64)> = roc_curve(&c, &i)
                    .iter()
                    .map(|p| (p.false_positive_rate, p.true_positive_rate))
                    .collect();
                let label = format!("{name}, AUC {}", fmt(auc(&c, &i)));
                chart
                    .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                    .map_err(|e| anyhow::anyhow!("{e}"))?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
            }
            chart
                .draw_series(LineSeries::new(
                    vec![(0.0, 0.0), (1.0, 1.0)],
                    RGBColor(180, 180, 180).stroke_width(1),
                ))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .label_font((FONT_FAMILY, 14))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        root.present()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    }
    crate::output::write_png(path, 1000, 500, buffer)
}

/// Pictures of a held-out correct and an incorrect repetition of movement 1, person 1 (single-subject model
/// trained on the other correct repetitions): PNG strips and GIFs. Returns the files written.
fn pictures(ctx: &Context, data: &AssessmentData, params: &AssessParams) -> Result<Vec<String>> {
    let correct = of(data, 1, |r| r.subject == 1 && r.correct);
    let incorrect = of(data, 1, |r| r.subject == 1 && !r.correct);
    let (Some(test_ok), Some(test_bad)) = (correct.last(), incorrect.first()) else {
        return Ok(Vec::new());
    };
    let train: Vec<SkeletonSequence> = correct[..correct.len() - 1]
        .iter()
        .map(|r| r.skeleton.clone())
        .collect();
    let model = AssessmentModel::fit(params, &train, &data.unit)?;
    let options = RenderOptions {
        width: 200,
        height: 200,
        ..RenderOptions::default()
    };
    let mut files = Vec::new();
    let prefix = if data.real {
        "ui-prmd-assessment"
    } else {
        "ui-prmd-assessment-synthetic"
    };
    for (name, rep) in [("correct", test_ok), ("incorrect", test_bad)] {
        let drawn = render_repetition(&model, &rep.skeleton, &options)?;
        let n = drawn.frames.len();
        let picks: Vec<usize> = (0..6).map(|k| (k * (n.saturating_sub(1))) / 5).collect();
        let strip: Vec<_> = picks.iter().map(|&i| drawn.frames[i].clone()).collect();
        let sheet = contact_sheet(&strip, 6, image::Rgb([255, 255, 255]));
        let png = format!("{prefix}-{name}.png");
        let mut bytes = Vec::new();
        encode_png(&sheet, &mut bytes)?;
        crate::output::write_file(&ctx.out_dir.join(&png), bytes)?;
        files.push(png);
        // Every second frame keeps the GIF small; 67 ms a frame keeps real time.
        let frames: Vec<_> = drawn.frames.iter().step_by(2).cloned().collect();
        let gif = format!("{prefix}-{name}.gif");
        let mut bytes = Vec::new();
        encode_gif(&frames, 67, &mut bytes)?;
        crate::output::write_file(&ctx.out_dir.join(&gif), bytes)?;
        files.push(gif);
        ctx.say(format!(
            "{name}: score {:.3} (threshold {:.3}), flagged {}, {} frames with red joints",
            drawn.assessment.score,
            model.thresholds().threshold(),
            drawn.assessment.flagged,
            drawn.red_joints.iter().filter(|r| !r.is_empty()).count()
        ));
    }
    Ok(files)
}

/// Runs the protocol.
pub fn run(ctx: &Context) -> Result<Outcome> {
    let data = load_data(ctx)?;
    let params = protocol_params(ctx.seed, ctx.quick);
    let mut movements: Vec<u32> = data.repetitions.iter().map(|r| r.movement).collect();
    movements.sort_unstable();
    movements.dedup();
    let (movements, people): (Vec<u32>, Option<Vec<u32>>) = if ctx.quick && data.real {
        (vec![1], Some(vec![1, 2, 3]))
    } else {
        (movements, None)
    };
    let start = std::time::Instant::now();
    let single = single_subject(&data, &movements, people.as_deref(), &params, ctx)?;
    let single_seconds = start.elapsed().as_secs_f64();
    let start = std::time::Instant::now();
    let multi = multi_subject(&data, &movements, people.as_deref(), &params, ctx)?;
    let multi_seconds = start.elapsed().as_secs_f64();
    let fixed = params.detection.threshold;
    let (single_text, single_json) = table(
        "Single-subject (3-fold cross-validation over each person's correct repetitions)",
        &single,
        &data,
        &movements,
        &CHAPTER_SINGLE,
        fixed,
    );
    let (multi_text, multi_json) = table(
        "Multi-subject (train on the other people's correct repetitions)",
        &multi,
        &data,
        &movements,
        &CHAPTER_MULTI,
        fixed,
    );
    let roc_file = format!("{ID}-roc.png");
    roc_plot(
        &ctx.out_dir.join(&roc_file),
        &[("single-subject", &single), ("multi-subject", &multi)],
    )?;
    let mut files = vec![format!("{ID}.md"), format!("{ID}.json"), roc_file.clone()];
    let picture_files = pictures(ctx, &data, &params)?;
    files.extend(picture_files.iter().cloned());

    let all_single: Vec<&Tested> = single.iter().collect();
    let all_multi: Vec<&Tested> = multi.iter().collect();
    let s1 = stats(&all_single, false, fixed);
    let s1b = stats(&all_single, true, fixed);
    let m1 = stats(&all_multi, false, fixed);
    let m1b = stats(&all_multi, true, fixed);
    let params_toml =
        toml::to_string(&params).unwrap_or_else(|e| format!("(not serialisable: {e})"));
    let mut text = format!(
        "# {TITLE}\n\n- Command: `{}`\n- Seed: {}\n- Data: {}{}\n- Time: single-subject {:.0} s ({} repetitions tested), multi-subject {:.0} s ({} tested), release build.\n\n",
        ctx.command(ID),
        ctx.seed,
        data.source,
        if ctx.quick && data.real { " (quick: movement 1, people 1-3 only)" } else { "" },
        single_seconds,
        single.len(),
        multi_seconds,
        multi.len(),
    );
    text.push_str(&format!(
        "## Summary\n\n| setting | f | TPR | TNR | PPV | AUC |\n| --- | --- | --- | --- | --- | --- |\n\
         | single-subject | f_Omega | {} | {} | {} | {} |\n| single-subject | f_b | {} | {} | {} | {} |\n\
         | multi-subject | f_Omega | {} | {} | {} | {} |\n| multi-subject | f_b | {} | {} | {} | {} |\n\n",
        fmt(s1.calibrated.tpr()), fmt(s1.calibrated.tnr()), fmt(s1.calibrated.ppv()), fmt(s1.auc),
        fmt(s1b.calibrated.tpr()), fmt(s1b.calibrated.tnr()), fmt(s1b.calibrated.ppv()), fmt(s1b.auc),
        fmt(m1.calibrated.tpr()), fmt(m1.calibrated.tnr()), fmt(m1.calibrated.ppv()), fmt(m1.auc),
        fmt(m1b.calibrated.tpr()), fmt(m1b.calibrated.tnr()), fmt(m1b.calibrated.ppv()), fmt(m1b.auc),
    ));
    text.push_str(METHOD);
    text.push_str(&shortfalls(&s1, &m1));
    text.push_str("\n## Tables\n\n");
    text.push_str(&single_text);
    text.push('\n');
    text.push_str(&multi_text);
    text.push_str("\n## Calibration percentile\n\nThe calibrated threshold at other percentiles of the same held-out correct \
        *training* scores (each model's own; 100 is the default used above). Still chosen without any test repetition.\n\n");
    text.push_str(&sweep_table(&single, &multi));
    text.push_str(&format!(
        "\n## ROC\n\n![ROC curves]({roc_file})\n\nOver one global threshold on the raw score (peak windowed f); \
         the \"AUC (rel.)\" column divides each score by its model's calibrated threshold first.\n\n"
    ));
    if !picture_files.is_empty() {
        text.push_str("## Pictures\n\nMovement 1, person 1: a held-out correct repetition and an incorrect one, \
            six frames from start to end (red: joints in a detected mistake whose own feedback is above their \
            threshold; violet, fading: the learned continuation for the next 30 steps, drawn around the \
            current hip centre). GIFs of the whole repetitions beside them.\n\n");
        for f in &picture_files {
            if f.ends_with(".png") {
                text.push_str(&format!("![{f}]({f})\n\n"));
            } else {
                text.push_str(&format!("- [{f}]({f})\n"));
            }
        }
    }
    text.push_str(&format!("\n## Parameters\n\n```toml\n{params_toml}```\n"));
    crate::output::write_file(&ctx.out_dir.join(format!("{ID}.md")), &text)?;
    let metrics = json!({
        "protocol": ID,
        "seed": ctx.seed,
        "quick": ctx.quick,
        "data": data.source,
        "real": data.real,
        "params": params,
        "single_subject": {"rows": single_json, "tested": single},
        "multi_subject": {"rows": multi_json, "tested": multi},
        "seconds": {"single": single_seconds, "multi": multi_seconds},
    });
    crate::output::write_file(
        &ctx.out_dir.join(format!("{ID}.json")),
        serde_json::to_string(&metrics)?,
    )?;
    let data_name = if data.real {
        "UI-PRMD (real)".to_string()
    } else {
        "synthetic squats".to_string()
    };
    let rows = vec![
        SummaryRow {
            protocol: ID.into(),
            measure: "single-subject f_Omega TPR / TNR / PPV".into(),
            chapter: "0.97-1 / 1 / 1".into(),
            ours: format!(
                "{} / {} / {} (AUC {})",
                fmt(s1.calibrated.tpr()),
                fmt(s1.calibrated.tnr()),
                fmt(s1.calibrated.ppv()),
                fmt(s1.auc)
            ),
            data: data_name.clone(),
        },
        SummaryRow {
            protocol: ID.into(),
            measure: "multi-subject f_Omega TPR / TNR / PPV".into(),
            chapter: "0.99-1 / 0-0.33 / 0.56-0.80".into(),
            ours: format!(
                "{} / {} / {} (AUC {})",
                fmt(m1.calibrated.tpr()),
                fmt(m1.calibrated.tnr()),
                fmt(m1.calibrated.ppv()),
                fmt(m1.auc)
            ),
            data: data_name,
        },
    ];
    Ok(Outcome {
        rows,
        files,
        metrics,
    })
}

/// The goals (single-subject TPR and TNR >= 0.95; multi-subject TNR far above the chapter's 0.08-0.33 at
/// TPR >= 0.95), checked against the numbers of this run, with what limits them and what was tried.
fn shortfalls(single: &RowStats, multi: &RowStats) -> String {
    let mut text = String::from("\n## Goals\n\n");
    let (tpr, tnr) = (
        single.calibrated.tpr().unwrap_or(0.0),
        single.calibrated.tnr().unwrap_or(0.0),
    );
    if tpr >= 0.95 && tnr >= 0.95 {
        text.push_str(&format!(
            "- Single-subject: met (TPR {tpr:.2}, TNR {tnr:.2}).\n"
        ));
    } else {
        text.push_str(&format!(
            "- Single-subject: short of 0.95 (TPR {tpr:.2}, TNR {tnr:.2}; AUC {}). A model sees 6-7 correct \
             repetitions of one person; the calibrated threshold is the largest score of held-out correct training \
             repetitions, so one unusual correct repetition among them lowers TPR, and test repetitions that vary \
             more than the few training ones lower TNR. The ranking is good (AUC above), so the loss is in placing \
             one threshold from 6-7 correct examples and no incorrect ones. The percentile table above shows the \
             trade-off at other percentiles of the same training scores.\n",
            fmt(single.auc)
        ));
    }
    let (mtpr, mtnr) = (
        multi.calibrated.tpr().unwrap_or(0.0),
        multi.calibrated.tnr().unwrap_or(0.0),
    );
    let oracle = multi.oracle_tnr_at_tpr95;
    let met = oracle.is_some_and(|o| o > 0.5) && mtpr >= 0.95;
    text.push_str(&format!(
        "- Multi-subject: {} At the calibrated threshold TPR {mtpr:.2}, TNR {mtnr:.2} (the chapter: TPR 0.99-1, TNR \
         0-0.33); the best TNR any one global threshold reaches at TPR >= 0.95 on the test scores is {} (AUC {}). \
         Between people, the correct executions of one person differ from the others' by as much as an incorrect \
         execution differs from a correct one (body proportions, depth, speed, facing), so no threshold on f \
         separates them for every person; thresholds calibrated on held-out *people* are therefore high and miss \
         most mistakes, while the chapter's low threshold flags almost everything (its TNR 0-0.33).\n",
        if met { "met." } else { "short of the goal." },
        fmt(oracle),
        fmt(multi.auc)
    ));
    text.push_str(
        "- Tried (on the synthetic squats before the UI-PRMD run, and recorded here): the chapter's literal Omega_t \
         (BMU weights) against the observed input (the observed input separates, the literal one often does not); \
         motion weights 1, 0.5, 0.25 (0.5 kept); calibration on the training repetitions themselves (too low a \
         threshold) against inner folds (kept). Not tried within the time: torso-length scaling of the poses \
         (`PoseScaling::TorsoLength`, supported) and per-person normalisation for the multi-subject case, longer \
         windows, and scores other than the peak windowed f (e.g. the mean f of a repetition).\n",
    );
    text
}

const METHOD: &str = "## Method\n\n\
- Architecture (crate `assess`): GWR G^P on 39-value hip-relative poses of the 13 common joints, GWR G^M on \
their frame-to-frame differences, Gamma-GWR G^I (K = 1, the chapter's context rule, so c_j learns the Omega \
that preceded w_j) on Omega_t = [w_P, 0.5 w_M], trained on correct repetitions only. Each stream is centred and \
divided by its total standard deviation on the training data (stored in the model). Baseline f_b: a Gamma-GWR \
on the pose BMU weights alone.\n\
- Feedback f(t) = ||x_t - p(Omega_{t-1})|| with p from Eq. 12. x_t is the observed normalised pose and motion \
(not the BMU weights): with layer 1 trained on correct poses only, the BMU of a wrong pose is a correct \
prototype, which hides the mistake (on synthetic squats the literal choice gave AUC 0-1 by mistake type, the \
observed input 1.0 throughout; `FeedbackInput::BmuWeights` keeps the literal rule).\n\
- Detection: f above the threshold for 8 consecutive frames (0.27 s). The chapter's window of 100 frames \
is longer than most UI-PRMD repetitions (28-179 frames, median 72); 8 frames rejects single-frame glitches and \
fits a quarter of the shortest repetition. A repetition's score is its peak windowed f (max over t of the min \
over the 8 frames ending at t); it is flagged when the score exceeds the threshold.\n\
- Thresholds: the chapter's fixed f_T = 0.7 (in our normalised units; reported in the \"fixed f_T\" columns), \
and the calibrated one (the main columns): the training repetitions are split into 3 inner folds (by person in \
the multi-subject case), models trained on two folds score the third, and the threshold is the largest \
held-out score (margin 1). Nothing is chosen on test repetitions; the \"oracle\" column is the best TNR any \
global threshold reaches at TPR >= 0.95 on the test scores, an upper bound for comparison only.\n\
- Parameters were fixed before the UI-PRMD run, from synthetic squats (which separate perfectly with them).\n";
