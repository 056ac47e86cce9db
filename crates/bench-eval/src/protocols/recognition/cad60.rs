//! The CAD-60 new-person protocols (architectures A and B): the split, the grid, the results files.

use super::*;
use crate::metrics::ConfusionPicture;

pub(super) fn pct(v: f64) -> String {
    format!("{:.1}", 100.0 * v)
}

pub(super) fn metrics_table(m: &Metrics) -> String {
    let rows: Vec<Vec<String>> = m
        .per_class
        .iter()
        .map(|c| {
            vec![
                c.class.clone(),
                c.support.to_string(),
                pct(c.precision),
                pct(c.recall),
                pct(c.f1),
            ]
        })
        .collect();
    markdown_table(&["class", "decisions", "precision", "recall", "F1"], &rows)
}

pub(super) fn metrics_json(m: &Metrics) -> serde_json::Value {
    serde_json::to_value(m).unwrap_or(serde_json::Value::Null)
}

/// What one split protocol measured.
pub(super) struct SplitResult {
    /// The choice (None: a single candidate with a single readout, nothing to choose).
    pub(super) selection: Option<Selection>,
    /// The chosen candidate with its chosen readout.
    pub(super) candidate: Candidate,
    pub(super) test: Evaluation,
    pub(super) lopo: Option<Lopo>,
}

/// Leave-one-person-out over all persons with the chosen config.
pub(super) struct Lopo {
    pub(super) precision: f64,
    pub(super) recall: f64,
    pub(super) f: f64,
    pub(super) f_window: f64,
    pub(super) sequence_accuracy: f64,
    pub(super) folds: Vec<(u32, f64, f64, f64)>,
}

/// Tunes on the training persons, tests on the test persons, and optionally runs leave-one-person-out
/// over all persons with the chosen config (the test and the folds run in parallel).
pub(super) fn split_protocol(
    ctx: &Context,
    data: &Data,
    grid: &[Candidate],
    test_subjects: &[u32],
    lopo: bool,
) -> Result<SplitResult> {
    let train: Vec<&LabelledSequence> = data
        .sequences
        .iter()
        .filter(|s| !test_subjects.contains(&s.subject))
        .collect();
    let selection = if grid.len() > 1 || grid.iter().any(|c| c.readouts.len() > 1) {
        Some(select(ctx, grid, &data.classes, &train)?)
    } else {
        None
    };
    let candidate = match &selection {
        Some(s) => s.chosen(grid),
        None => grid[0].clone(),
    };
    let candidate = &candidate;
    let all: Vec<&LabelledSequence> = data.sequences.iter().collect();
    // Job 0: the test split; then one job per person for leave-one-person-out.
    let mut jobs: Vec<Vec<u32>> = vec![test_subjects.to_vec()];
    if lopo {
        jobs.extend(subjects(&all).into_iter().map(|s| vec![s]));
    }
    ctx.stage(
        "hierarchies trained and tested (the test split, then one per person left out)",
        jobs.len(),
    );
    let mut evals = try_parallel_map(&jobs, &|held: &Vec<u32>| {
        let tr: Vec<&LabelledSequence> = all
            .iter()
            .copied()
            .filter(|x| !held.contains(&x.subject))
            .collect();
        let te: Vec<&LabelledSequence> = all
            .iter()
            .copied()
            .filter(|x| held.contains(&x.subject))
            .collect();
        let e = evaluate_candidate(candidate, &data.classes, &tr, &te);
        ctx.advance();
        Ok(e?)
    })?;
    let test_eval = evals.remove(0);
    ctx.say(format!(
        "test: F {:.3}, trained {} frames in {:.1} s",
        test_eval.confusion.metrics().f_score,
        test_eval.train_frames,
        test_eval.train_seconds
    ));
    let lopo = if lopo {
        let mut out = Lopo {
            precision: 0.0,
            recall: 0.0,
            f: 0.0,
            f_window: 0.0,
            sequence_accuracy: 0.0,
            folds: Vec::new(),
        };
        let n = evals.len().max(1) as f64;
        for (held, e) in jobs[1..].iter().zip(&evals) {
            let m = e.confusion.metrics();
            let wm = e.window_confusion.metrics();
            let sa = e.sequence_confusion.metrics().accuracy;
            ctx.say(format!("leave out person {}: F {:.3}", held[0], m.f_score));
            out.precision += m.precision_macro / n;
            out.recall += m.recall_macro / n;
            out.f += m.f_score / n;
            out.f_window += wm.f_score / n;
            out.sequence_accuracy += sa / n;
            out.folds.push((held[0], m.f_score, wm.f_score, sa));
        }
        Some(out)
    } else {
        None
    };
    Ok(SplitResult {
        selection,
        candidate: candidate.clone(),
        test: test_eval,
        lopo,
    })
}

pub(super) fn header(
    ctx: &Context,
    id: &str,
    title: &str,
    data: &Data,
    encoding: Encoding,
) -> String {
    let mut s = if data.real {
        format!("# {title}\n\n")
    } else {
        format!("# {title} (on SYNTHETIC data)\n\n")
    };
    let _ = writeln!(s, "- Command: `{}`", ctx.command(id));
    let _ = writeln!(s, "- Seed: {}", ctx.seed);
    let _ = writeln!(s, "- Data: {}", data.source);
    let _ = writeln!(s, "- Encoding: {}", encoding.name());
    for n in &data.notes {
        let _ = writeln!(s, "- {n}");
    }
    if !data.real {
        s.push_str(
            "\n**These numbers come from synthetic data, not from the real data set; they are not \
             comparable with the chapter's.**\n",
        );
    }
    s.push('\n');
    s
}

pub(super) fn grid_section(
    grid: &[Candidate],
    selection: Option<&Selection>,
    persons: &[u32],
) -> String {
    let mut s = String::from("## Parameter choice (training persons only)\n\n");
    let _ = writeln!(
        s,
        "Leave-one-training-person-out over persons {persons:?}: each candidate is trained on all of them \
         but one and tested on the one left out, once per person; the tables give the means over those \
         folds. The choice is the best mean macro F per frame (per decision) over every (candidate, \
         readout) pair; the test person never took part. Candidates are the preset with the changes named \
         (see `variant` in `recognition/select.rs`).\n"
    );
    let chosen = selection.map_or(0, |s| s.candidate);
    let rows: Vec<Vec<String>> =
        grid.iter()
            .enumerate()
            .map(|(i, c)| {
                let mut row = vec![c.name.clone()];
                match selection.map(|s| &s.scores[i]) {
                    Some(sc) => {
                        // The chapter's readout (the first), and the candidate's best readout.
                        let best = (0..sc.len()).fold(0, |b, r| {
                            if sc[r].f_frame > sc[b].f_frame {
                                r
                            } else {
                                b
                            }
                        });
                        let (k, w) = c.readouts[best];
                        row.extend([
                            pct(sc[0].f_frame),
                            format!("k {k}, w {w}"),
                            pct(sc[best].f_frame),
                            pct(sc[best].f_window),
                            pct(sc[best].sequence_accuracy),
                        ]);
                    }
                    None => row.extend([
                        "not tuned".into(),
                        String::new(),
                        String::new(),
                        String::new(),
                        String::new(),
                    ]),
                }
                row.push(if i == chosen && selection.is_some() {
                    "chosen".into()
                } else {
                    String::new()
                });
                row
            })
            .collect();
    s.push_str(&markdown_table(
        &[
            "candidate",
            "validation F per frame, chapter's readout (k 1, w 1)",
            "best readout",
            "its F per frame",
            "its F per 3 s window",
            "its sequence accuracy",
            "",
        ],
        &rows,
    ));
    if let Some(sel) = selection {
        s.push('\n');
        s.push_str(&readout_section(&grid[sel.candidate], sel));
    }
    let candidate = match selection {
        Some(sel) => sel.chosen(grid),
        None => grid[0].clone(),
    };
    let _ = write!(
        s,
        "\nThe chosen architecture file:\n\n```toml\n{}```\n\n",
        candidate.config.to_toml_string()
    );
    s
}

/// The readout grid of the chosen candidate (validation F per frame and sequence accuracy, k by w), and
/// what the readout is: a departure from the chapter.
pub(super) fn readout_section(candidate: &Candidate, sel: &Selection) -> String {
    let mut s = String::new();
    let scores = &sel.scores[sel.candidate];
    let (k, w) = sel.readout;
    let _ = writeln!(
        s,
        "Readout (a departure from the chapter, whose frame label is the top BMU's own label, k 1 and w 1): \
         a frame's label histogram is the sum of the normalised label histograms of the k top-layer nodes \
         nearest to the top layer's input, weighted by 1/distance (`readout_neighbours`; k > 1 only for a \
         top network without temporal context), and a frame's label is the argmax of the sum of the last w \
         frames' histograms (`frame_window`, causal). The readout does not change training: one training a \
         fold scores every readout. Grid: k in {:?}, w in {:?} (those the top allows); chosen k {k}, w {w}. \
         Validation means of `{}` (F per frame / sequence accuracy):\n",
        READOUT_NEIGHBOURS, FRAME_WINDOWS, candidate.name
    );
    let mut ks: Vec<usize> = candidate.readouts.iter().map(|r| r.0).collect();
    ks.dedup();
    let mut ws: Vec<usize> = candidate.readouts.iter().map(|r| r.1).collect();
    ws.sort();
    ws.dedup();
    let header: Vec<String> = std::iter::once("k \\ w".to_string())
        .chain(ws.iter().map(|w| format!("w {w}")))
        .collect();
    let rows: Vec<Vec<String>> = ks
        .iter()
        .map(|&rk| {
            std::iter::once(format!("k {rk}"))
                .chain(ws.iter().map(|&rw| {
                    match candidate.readouts.iter().position(|&r| r == (rk, rw)) {
                        Some(i) => {
                            let mark = if (rk, rw) == sel.readout {
                                " (chosen)"
                            } else {
                                ""
                            };
                            format!(
                                "{} / {}{mark}",
                                pct(scores[i].f_frame),
                                pct(scores[i].sequence_accuracy)
                            )
                        }
                        None => String::new(),
                    }
                }))
                .collect()
        })
        .collect();
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    s.push_str(&markdown_table(&header, &rows));
    s
}

/// Architecture A as the recognition protocols start from (one epoch a layer when `ctx.quick`).
pub fn base_a(ctx: &Context) -> ArchitectureConfig {
    let c = ArchitectureConfig::architecture_a();
    if ctx.quick {
        quick_config(c)
    } else {
        c
    }
}

/// Architecture B as the recognition protocols start from (one epoch a layer when `ctx.quick`).
pub fn base_b(ctx: &Context) -> ArchitectureConfig {
    let c = ArchitectureConfig::architecture_b();
    if ctx.quick {
        quick_config(c)
    } else {
        c
    }
}

pub(super) fn write(ctx: &Context, name: &str, text: &str) -> Result<String> {
    let path = ctx.out_dir.join(name);
    crate::output::write_file(&path, text)?;
    Ok(name.to_string())
}

pub(super) fn new_person(
    ctx: &Context,
    id: &str,
    title: &str,
    base: ArchitectureConfig,
    chapter: (&str, &str, &str),
) -> Result<Outcome> {
    let encoding = Encoding::Joints;
    let data = cad60(ctx, encoding)?;
    let test_subject = *subjects(&data.sequences.iter().collect::<Vec<_>>())
        .last()
        .unwrap_or(&4);
    let grid = grid(&base, ctx.quick, ctx.seed)?;
    let started = Instant::now();
    if std::env::var_os("SOM_RECOG_VALIDATE_ONLY").is_some() {
        // Exploration: the validation scores only, no test person.
        let train: Vec<&LabelledSequence> = data
            .sequences
            .iter()
            .filter(|s| s.subject != test_subject)
            .collect();
        let selection = if grid.len() > 1 || std::env::var_os("SOM_RECOG_PROBES").is_none() {
            Some(select(ctx, &grid, &data.classes, &train)?)
        } else {
            None
        };
        let persons = subjects(&train);
        let mut text = format!("# {title} (validation only)\n\n");
        if selection.is_some() {
            text.push_str(&grid_section(&grid, selection.as_ref(), &persons));
        }
        let chosen = match &selection {
            Some(s) => s.chosen(&grid),
            None => grid[0].clone(),
        };
        if std::env::var_os("SOM_RECOG_PROBES").is_some() {
            let started = Instant::now();
            let (md, _) =
                crate::protocols::recognition_probes::probes(&chosen, &data.classes, &train)?;
            text.push_str(&md);
            ctx.say(format!(
                "probes took {:.0} s",
                started.elapsed().as_secs_f64()
            ));
        }
        let md = write(ctx, &format!("{id}.validation.md"), &text)?;
        return Ok(Outcome {
            rows: vec![],
            files: vec![md],
            metrics: json!({"validation": selection.as_ref().map(|s| s.to_json(&grid)),
                "readout": selection.as_ref().map(|s| json!({"readout_neighbours": s.readout.0,
                    "frame_window": s.readout.1}))}),
        });
    }
    let r = split_protocol(ctx, &data, &grid, &[test_subject], !ctx.quick)?;
    let total_seconds = started.elapsed().as_secs_f64();
    let m = r.test.confusion.metrics();
    let wm = r.test.window_confusion.metrics();
    let sm = r.test.sequence_confusion.metrics();
    let png = format!("{id}-confusion.png");
    r.test.confusion.to_png(
        &ctx.out_dir.join(&png),
        &if data.real {
            format!("{title}: person {test_subject} (per decision)")
        } else {
            format!("{title}, on synthetic data: test person {test_subject} (per decision)")
        },
        !data.real,
    )?;
    let mut text = header(ctx, id, title, &data, encoding);
    let train_persons: Vec<u32> = subjects(&data.sequences.iter().collect::<Vec<_>>())
        .into_iter()
        .filter(|&s| s != test_subject)
        .collect();
    text.push_str(&grid_section(&grid, r.selection.as_ref(), &train_persons));
    let _ = writeln!(
        text,
        "## New person (train persons {train_persons:?}, test person {test_subject})\n"
    );
    let rows = vec![
        vec![
            "chapter".into(),
            chapter.0.into(),
            chapter.1.into(),
            chapter.2.into(),
            String::new(),
        ],
        vec![
            "best peer quoted (Zhu et al.)".into(),
            "93.8".into(),
            "94.5".into(),
            "94.1".into(),
            String::new(),
        ],
        vec![
            "ours, per frame (per decision)".into(),
            pct(m.precision_macro),
            pct(m.recall_macro),
            pct(m.f_score),
            pct(m.accuracy),
        ],
        vec![
            format!("ours, per frame, majority of the last {WINDOW_FRAMES} frames"),
            pct(wm.precision_macro),
            pct(wm.recall_macro),
            pct(wm.f_score),
            pct(wm.accuracy),
        ],
        vec![
            "ours, per sequence (majority of the whole sequence)".into(),
            pct(sm.precision_macro),
            pct(sm.recall_macro),
            pct(sm.f_score),
            pct(sm.accuracy),
        ],
    ];
    let mut rows = rows;
    let split_train: Vec<&LabelledSequence> = data
        .sequences
        .iter()
        .filter(|s| s.subject != test_subject)
        .collect();
    let split_test: Vec<&LabelledSequence> = data
        .sequences
        .iter()
        .filter(|s| s.subject == test_subject)
        .collect();
    let baseline_started = Instant::now();
    let (baselines, baseline_note, baseline_json) =
        crate::protocols::recognition_probes::baseline_rows(
            ctx,
            &data.classes,
            &split_train,
            &split_test,
        )?;
    let baseline_seconds = baseline_started.elapsed().as_secs_f64();
    for b in &baselines {
        // (name, P, R, F, sequence accuracy): the accuracy column here is per frame for our rows.
        rows.push(vec![
            b[0].clone(),
            b[1].clone(),
            b[2].clone(),
            b[3].clone(),
            format!("per sequence {}", b[4]),
        ]);
    }
    text.push_str(&markdown_table(
        &["", "precision", "recall", "F", "accuracy"],
        &rows,
    ));
    let _ = writeln!(
        text,
        "\nThe baselines use the same 39 values (no torso scaling, no mirrored copies) and the same split; \
         the k-NN trains on every training frame. {baseline_note} Baselines took {baseline_seconds:.0} s."
    );
    let _ = writeln!(
        text,
        "\nMean per-class F1 (per decision): {}. Training on {} frames took {:.1} s (release build, \
         one thread); the whole protocol {:.0} s. Nodes per layer: {}.\n",
        pct(m.f1_macro),
        r.test.train_frames,
        r.test.train_seconds,
        total_seconds,
        r.test
            .nodes
            .iter()
            .map(|(n, c)| format!("{n} {c}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    text.push_str(&metrics_table(&m));
    let _ = writeln!(text, "\n![confusion matrix]({png})\n");
    let prf = |m: &Metrics| {
        format!(
            "{} / {} / {}",
            pct(m.precision_macro),
            pct(m.recall_macro),
            pct(m.f_score)
        )
    };
    let chapter_prf = format!("{} / {} / {}", chapter.0, chapter.1, chapter.2);
    let mut rows_out = vec![
        SummaryRow {
            protocol: id.into(),
            measure: "P / R / F, new person, per frame".into(),
            chapter: chapter_prf.clone(),
            ours: prf(&m),
            data: data.source.clone(),
        },
        SummaryRow {
            protocol: id.into(),
            measure: format!("P / R / F, new person, {WINDOW_FRAMES}-frame majority"),
            chapter: chapter_prf.clone(),
            ours: prf(&wm),
            data: data.source.clone(),
        },
        SummaryRow {
            protocol: id.into(),
            measure: "P / R / F, new person, per sequence".into(),
            chapter: chapter_prf,
            ours: prf(&sm),
            data: data.source.clone(),
        },
    ];
    let mut lopo_json = serde_json::Value::Null;
    if let Some(l) = &r.lopo {
        let _ = writeln!(
            text,
            "## Leave one person out (the chosen config, all persons)\n\nMean over folds: precision {}, \
             recall {}, F {} per frame; F {} with the {WINDOW_FRAMES}-frame majority; sequence accuracy {}.\n",
            pct(l.precision),
            pct(l.recall),
            pct(l.f),
            pct(l.f_window),
            pct(l.sequence_accuracy)
        );
        let rows: Vec<Vec<String>> = l
            .folds
            .iter()
            .map(|(s, f, w, a)| vec![s.to_string(), pct(*f), pct(*w), pct(*a)])
            .collect();
        text.push_str(&markdown_table(
            &[
                "test person",
                "F per frame",
                "F per window",
                "sequence accuracy",
            ],
            &rows,
        ));
        text.push_str(
            "\n(The parameters were chosen with person 4 held out; in the folds that test persons 1-3 the \
             choice has seen them, so these folds are slightly optimistic.)\n",
        );
        rows_out.push(SummaryRow {
            protocol: id.into(),
            measure: "F, leave one person out (mean)".into(),
            chapter: "not reported".into(),
            ours: pct(l.f),
            data: data.source.clone(),
        });
        lopo_json = json!({"precision_macro": l.precision, "recall_macro": l.recall, "f_score": l.f,
            "f_score_window": l.f_window, "sequence_accuracy": l.sequence_accuracy,
            "folds": l.folds.iter().map(|(s, f, w, a)| json!({"test_person": s, "f_score": f,
                "f_score_window": w, "sequence_accuracy": a})).collect::<Vec<_>>()});
    }
    let mut probe_json = serde_json::Value::Null;
    if !ctx.quick {
        let probe_started = Instant::now();
        let (md, j) = crate::protocols::recognition_probes::probes(
            &r.candidate,
            &data.classes,
            &split_train,
        )?;
        let _ = writeln!(
            text,
            "{md}\nThe probes took {:.0} s.\n",
            probe_started.elapsed().as_secs_f64()
        );
        probe_json = j;
    }
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows: rows_out,
        files: vec![md, png],
        metrics: json!({
            "protocol": id,
            "data": data.source,
            "real_data": data.real,
            "seed": ctx.seed,
            "chosen": r.candidate.name,
            "readout": {"readout_neighbours": r.candidate.config.readout_neighbours,
                "frame_window": r.candidate.config.frame_window},
            "readout_grid": {"readout_neighbours": READOUT_NEIGHBOURS, "frame_window": FRAME_WINDOWS},
            "mirror_augmentation": r.candidate.mirror,
            "validation": r.selection.as_ref().map(|s| s.to_json(&grid)),
            "config_toml": r.candidate.config.to_toml_string(),
            "new_person_per_decision": metrics_json(&m),
            "new_person_per_window": metrics_json(&wm),
            "window_frames": WINDOW_FRAMES,
            "new_person_per_sequence": metrics_json(&sm),
            "train_seconds": r.test.train_seconds,
            "train_frames": r.test.train_frames,
            "total_seconds": total_seconds,
            "leave_one_person_out": lopo_json,
            "baselines": baseline_json,
            "probes": probe_json,
        }),
    })
}

/// `cad60-new-person`: architecture A, persons 1-3 train, person 4 tests; also leave-one-person-out.
pub fn run_cad60(ctx: &Context) -> Result<Outcome> {
    new_person(
        ctx,
        "cad60-new-person",
        CAD60_TITLE,
        base_a(ctx),
        ("91.9", "90.2", "91"),
    )
}

/// `cad60-new-person-b`: architecture B on the same split.
pub fn run_cad60_b(ctx: &Context) -> Result<Outcome> {
    new_person(
        ctx,
        "cad60-new-person-b",
        CAD60_B_TITLE,
        base_b(ctx),
        ("BEE (private): 66.3", "68", "66.8"),
    )
}
