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
    pub(super) folds: Vec<LopoFold>,
    /// The baselines' means over the same folds: frame k-NN F per frame and per sequence (majority),
    /// the sequence logistic regression per sequence.
    pub(super) baselines: (f64, f64, f64),
}

/// One fold of [`Lopo`]: the hierarchy's measures and, on the same split, the baselines'.
pub(super) struct LopoFold {
    pub(super) person: u32,
    pub(super) f: f64,
    pub(super) f_window: f64,
    pub(super) sequence_accuracy: f64,
    /// Frame k-NN: F per frame, accuracy per sequence (majority of its frames).
    pub(super) knn: (f64, f64),
    /// The sequence-level logistic regression's accuracy per sequence.
    pub(super) linear: f64,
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
        Some(select_scheduled(
            ctx,
            grid,
            &data.classes,
            &train,
            usize::MAX,
            Schedule::Halving,
        )?)
    } else {
        None
    };
    let candidate = match &selection {
        Some(s) => s.chosen(grid),
        None => grid[0].clone(),
    };
    let candidate = &candidate;
    let all: Vec<&LabelledSequence> = data.sequences.iter().collect();
    // Job 0: the test split; then one job per person for leave-one-person-out (the fold that leaves out
    // the test split's persons is the test split: it is not trained twice).
    let persons: Vec<Vec<u32>> = if lopo {
        subjects(&all).into_iter().map(|s| vec![s]).collect()
    } else {
        Vec::new()
    };
    let mut jobs: Vec<Vec<u32>> = vec![test_subjects.to_vec()];
    jobs.extend(persons.iter().filter(|p| *p != test_subjects).cloned());
    // The baselines on the leave-one-person-out folds (a few seconds each) run beside the trainings, so
    // that the hierarchy's mean over every person stands beside theirs, not only its score on the one
    // test person.
    let baseline_folds: &[Vec<u32>] = if lopo { &persons } else { &[] };
    ctx.stage(
        "hierarchies trained and tested (the test split, then one per person left out), and the \
         baselines on the leave-one-person-out folds",
        jobs.len() + baseline_folds.len(),
    );
    let (evals, fold_baselines) = rayon::join(
        || {
            try_parallel_map(&jobs, &|held: &Vec<u32>| {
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
            })
        },
        || {
            try_parallel_map(baseline_folds, &|held: &Vec<u32>| {
                let (tr, te): (Vec<&LabelledSequence>, Vec<&LabelledSequence>) = all
                    .iter()
                    .copied()
                    .partition(|x| !held.contains(&x.subject));
                let b = crate::protocols::recognition_probes::compute_baselines(
                    &(),
                    &data.classes,
                    &tr,
                    &te,
                );
                ctx.advance();
                b
            })
        },
    );
    let (mut evals, fold_baselines) = (evals?, fold_baselines?);
    let test_eval = evals.remove(0);
    let fold_evals: Vec<(&Vec<u32>, &Evaluation)> = {
        let mut rest = jobs[1..].iter().zip(&evals);
        persons
            .iter()
            .map(|p| {
                if p == test_subjects {
                    (p, &test_eval)
                } else {
                    rest.next().expect("one job a fold but the test split's")
                }
            })
            .collect()
    };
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
            baselines: (0.0, 0.0, 0.0),
        };
        let n = fold_evals.len().max(1) as f64;
        for (&(held, e), b) in fold_evals.iter().zip(&fold_baselines) {
            let m = e.confusion.metrics();
            let wm = e.window_confusion.metrics();
            let sa = e.sequence_confusion.metrics().accuracy;
            ctx.say(format!(
                "leave out person {}: F {:.3} (frame k-NN {:.3})",
                held[0], m.f_score, b.frame.f_score
            ));
            out.precision += m.precision_macro / n;
            out.recall += m.recall_macro / n;
            out.f += m.f_score / n;
            out.f_window += wm.f_score / n;
            out.sequence_accuracy += sa / n;
            out.baselines.0 += b.frame.f_score / n;
            out.baselines.1 += b.sequence.accuracy / n;
            out.baselines.2 += b.linear.accuracy / n;
            out.folds.push(LopoFold {
                person: held[0],
                f: m.f_score,
                f_window: wm.f_score,
                sequence_accuracy: sa,
                knn: (b.frame.f_score, b.sequence.accuracy),
                linear: b.linear.accuracy,
            });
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
) -> Result<String> {
    let line = prose()?.text("encoding", &[("name", encoding.name().to_string())])?;
    header_with(ctx, id, title, data, line)
}

/// [`header`] with its encoding line given.
pub(super) fn header_with(
    ctx: &Context,
    id: &str,
    title: &str,
    data: &Data,
    encoding_line: String,
) -> Result<String> {
    let prose = prose()?;
    let mut notes = String::new();
    for n in &data.notes {
        notes.push_str(&prose.text("note", &[("note", n.clone())])?);
    }
    let synthetic = |name: &str| -> Result<String> {
        if data.real {
            Ok(String::new())
        } else {
            prose.text(name, &[])
        }
    };
    prose.report(&[
        ("title", title.to_string()),
        ("title_data", synthetic("title_synthetic")?),
        ("cmd", ctx.command(id)),
        ("seed", ctx.seed.to_string()),
        ("source", data.source.clone()),
        ("encoding", encoding_line),
        ("notes", notes),
        ("warning", synthetic("warning_synthetic")?),
    ])
}

pub(super) fn grid_section(
    grid: &[Candidate],
    selection: Option<&Selection>,
    persons: &[u32],
) -> Result<String> {
    let table = grid_table(grid, selection);
    let readout = match selection {
        Some(sel) => format!("\n{}", readout_section(&grid[sel.candidate], sel)?),
        None => String::new(),
    };
    let candidate = match selection {
        Some(sel) => sel.chosen(grid),
        None => grid[0].clone(),
    };
    prose()?.text(
        "grid",
        &[
            ("persons", format!("{persons:?}")),
            ("table", table),
            ("readout", readout),
            ("config", chosen_file(&candidate)),
        ],
    )
}

/// The last column of a candidate that successive halving stopped after the first fold.
const STOPPED: &str =
    "stopped after the first fold (not in the better half there; the scores are that fold's)";

/// The candidates' validation table: per candidate its score with the chapter's readout, its best
/// readout and that readout's scores, the chosen one marked.
pub(super) fn grid_table(grid: &[Candidate], selection: Option<&Selection>) -> String {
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
                row.push(match selection {
                    Some(_) if i == chosen => "chosen".into(),
                    Some(s) if s.stopped_early(i) => STOPPED.into(),
                    _ => String::new(),
                });
                row
            })
            .collect();
    markdown_table(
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
    )
}

/// The readout grid of the chosen candidate (validation F per frame and sequence accuracy, k by w), and
/// what the readout is: a departure from the chapter.
pub(super) fn readout_section(candidate: &Candidate, sel: &Selection) -> Result<String> {
    let scores = &sel.scores[sel.candidate];
    let (k, w) = sel.readout;
    let chosen = candidate
        .readouts
        .iter()
        .position(|&r| r == sel.readout)
        .map(|i| scores[i])
        .ok_or_else(|| {
            anyhow::anyhow!(
                "the chosen readout {:?} is not the candidate's",
                sel.readout
            )
        })?;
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
    prose()?.text(
        "readout",
        &[
            ("ks", format!("{READOUT_NEIGHBOURS:?}")),
            ("ws", format!("{FRAME_WINDOWS:?}")),
            ("k", k.to_string()),
            ("w", w.to_string()),
            ("candidate", candidate.name.clone()),
            ("table", markdown_table(&header, &rows)),
            ("own_vote", vote_name(candidate.config.sequence_vote).into()),
            ("majority", pct(chosen.sequence_accuracy_majority)),
            ("histograms", pct(chosen.sequence_accuracy_histograms)),
            ("vote", vote_name(sel.sequence_vote).into()),
        ],
    )
}

/// The words for a sequence vote.
pub(super) fn vote_name(vote: SequenceVote) -> &'static str {
    match vote {
        SequenceVote::Majority => "majority of the decisions",
        SequenceVote::Histograms => "summed label histograms",
    }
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

/// The words of `cad60-new-person` and `cad60-new-person-b` (prose/cad60-new-person.toml).
pub const NEW_PERSON_PROSE: &str = include_str!("../prose/cad60-new-person.toml");

pub(super) fn new_person_prose() -> Result<Prose> {
    Prose::parse(NEW_PERSON_PROSE, "prose/cad60-new-person.toml")
}

pub(super) fn new_person(
    ctx: &Context,
    id: &str,
    title: &str,
    base: ArchitectureConfig,
    chapter: (&str, &str, &str),
) -> Result<Outcome> {
    let prose = new_person_prose()?;
    let encoding = Encoding::Joints;
    let data = cad60(ctx, encoding)?;
    let test_subject = *subjects(&data.sequences.iter().collect::<Vec<_>>())
        .last()
        .unwrap_or(&4);
    let grid = grid(&base, ctx.quick, ctx.seed, &data.sequences)?;
    let started = Instant::now();
    if std::env::var_os("SOM_RECOG_VALIDATE_ONLY").is_some() {
        // Exploration: the validation scores only, no test person.
        let train: Vec<&LabelledSequence> = data
            .sequences
            .iter()
            .filter(|s| s.subject != test_subject)
            .collect();
        let selection = if grid.len() > 1 || std::env::var_os("SOM_RECOG_PROBES").is_none() {
            Some(select_scheduled(
                ctx,
                &grid,
                &data.classes,
                &train,
                usize::MAX,
                Schedule::Halving,
            )?)
        } else {
            None
        };
        let persons = subjects(&train);
        let mut text = prose.text("validation_title", &[("title", title.to_string())])?;
        if selection.is_some() {
            text.push_str(&grid_section(&grid, selection.as_ref(), &persons)?);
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
        &prose.text(
            if data.real {
                "confusion_title"
            } else {
                "confusion_title_synthetic"
            },
            &[
                ("title", title.to_string()),
                ("person", test_subject.to_string()),
            ],
        )?,
        !data.real,
    )?;
    let train_persons: Vec<u32> = subjects(&data.sequences.iter().collect::<Vec<_>>())
        .into_iter()
        .filter(|&s| s != test_subject)
        .collect();
    let words = |name: &str| prose.text(name, &[]);
    let ours = |label: String, m: &Metrics| {
        vec![
            label,
            pct(m.precision_macro),
            pct(m.recall_macro),
            pct(m.f_score),
            pct(m.accuracy),
        ]
    };
    let mut rows = vec![
        vec![
            words("row_chapter")?,
            chapter.0.into(),
            chapter.1.into(),
            chapter.2.into(),
            String::new(),
        ],
        vec![
            words("row_peer")?,
            words("peer_precision")?,
            words("peer_recall")?,
            words("peer_f")?,
            String::new(),
        ],
        ours(words("row_frame")?, &m),
        ours(
            prose.text("row_window", &[("window", WINDOW_FRAMES.to_string())])?,
            &wm,
        ),
        ours(
            prose.text(
                "row_sequence",
                &[("vote", vote_name(r.candidate.config.sequence_vote).into())],
            )?,
            &sm,
        ),
    ];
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
            prose.text("baseline_accuracy", &[("accuracy", b[4].clone())])?,
        ]);
    }
    let prf = |m: &Metrics| {
        [
            ("precision", pct(m.precision_macro)),
            ("recall", pct(m.recall_macro)),
            ("f", pct(m.f_score)),
        ]
    };
    let chapter_prf = [
        ("chapter_precision", chapter.0.to_string()),
        ("chapter_recall", chapter.1.to_string()),
        ("chapter_f", chapter.2.to_string()),
        ("data", data.source.clone()),
        ("window", WINDOW_FRAMES.to_string()),
    ];
    let mut rows_out = Vec::new();
    for (row, m) in [("frame", &m), ("window", &wm), ("sequence", &sm)] {
        let values: Vec<(&str, String)> = chapter_prf.iter().cloned().chain(prf(m)).collect();
        rows_out.push(shared_summary_row(&prose, id, row, &values)?);
    }
    let mut lopo_md = String::new();
    let mut lopo_json = serde_json::Value::Null;
    if let Some(l) = &r.lopo {
        lopo_md = lopo_section(&prose, l)?;
        rows_out.push(shared_summary_row(
            &prose,
            id,
            "leave-one-out",
            &[("f", pct(l.f)), ("data", data.source.clone())],
        )?);
        rows_out.push(shared_summary_row(
            &prose,
            id,
            "leave-one-out-baselines",
            &[
                ("f", pct(l.f)),
                ("accuracy", pct(l.sequence_accuracy)),
                ("knn_f", pct(l.baselines.0)),
                ("knn_sequence", pct(l.baselines.1)),
                ("linear_sequence", pct(l.baselines.2)),
                ("data", data.source.clone()),
            ],
        )?);
        lopo_json = json!({"precision_macro": l.precision, "recall_macro": l.recall, "f_score": l.f,
            "f_score_window": l.f_window, "sequence_accuracy": l.sequence_accuracy,
            "baselines": {"frame_knn_f_score": l.baselines.0,
                "frame_knn_sequence_accuracy": l.baselines.1,
                "linear_sequence_accuracy": l.baselines.2},
            "folds": l.folds.iter().map(|f| json!({"test_person": f.person, "f_score": f.f,
                "f_score_window": f.f_window, "sequence_accuracy": f.sequence_accuracy,
                "frame_knn_f_score": f.knn.0, "frame_knn_sequence_accuracy": f.knn.1,
                "linear_sequence_accuracy": f.linear})).collect::<Vec<_>>()});
    }
    let mut probes_md = String::new();
    let mut probe_json = serde_json::Value::Null;
    if !ctx.quick {
        let probe_started = Instant::now();
        let (md, j) = crate::protocols::recognition_probes::probes(
            &r.candidate,
            &data.classes,
            &split_train,
        )?;
        probes_md = prose.text(
            "probes",
            &[
                ("probes", md),
                (
                    "seconds",
                    format!("{:.0}", probe_started.elapsed().as_secs_f64()),
                ),
            ],
        )?;
        probe_json = j;
    }
    let text = prose.report(&[
        ("header", header(ctx, id, title, &data, encoding)?),
        (
            "grid",
            grid_section(&grid, r.selection.as_ref(), &train_persons)?,
        ),
        ("train_persons", format!("{train_persons:?}")),
        ("test_person", test_subject.to_string()),
        (
            "table",
            markdown_table(&["", "precision", "recall", "F", "accuracy"], &rows),
        ),
        ("baseline_note", baseline_note),
        ("baseline_seconds", format!("{baseline_seconds:.0}")),
        ("f1", pct(m.f1_macro)),
        ("train_frames", r.test.train_frames.to_string()),
        ("train_seconds", format!("{:.1}", r.test.train_seconds)),
        ("total_seconds", format!("{total_seconds:.0}")),
        (
            "nodes",
            r.test
                .nodes
                .iter()
                .map(|(n, c)| format!("{n} {c}"))
                .collect::<Vec<_>>()
                .join(", "),
        ),
        ("metrics", metrics_table(&m)),
        ("png", png.clone()),
        ("lopo", lopo_md),
        ("probes", probes_md),
    ])?;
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

/// The leave-one-person-out section of a new-person results file.
pub(super) fn lopo_section(prose: &Prose, l: &Lopo) -> Result<String> {
    let rows: Vec<Vec<String>> = l
        .folds
        .iter()
        .map(|f| {
            vec![
                f.person.to_string(),
                pct(f.f),
                pct(f.f_window),
                pct(f.sequence_accuracy),
                pct(f.knn.0),
                pct(f.knn.1),
                pct(f.linear),
            ]
        })
        .collect();
    prose.text(
        "lopo",
        &[
            ("precision", pct(l.precision)),
            ("recall", pct(l.recall)),
            ("f", pct(l.f)),
            ("f_window", pct(l.f_window)),
            ("window", WINDOW_FRAMES.to_string()),
            ("accuracy", pct(l.sequence_accuracy)),
            ("knn_f", pct(l.baselines.0)),
            ("knn_sequence", pct(l.baselines.1)),
            ("linear_sequence", pct(l.baselines.2)),
            (
                "table",
                markdown_table(
                    &[
                        "test person",
                        "F per frame",
                        "F per window",
                        "sequence accuracy",
                        "frame 5-NN: F per frame",
                        "frame 5-NN: sequence accuracy",
                        "logistic regression: sequence accuracy",
                    ],
                    &rows,
                ),
            ),
        ],
    )
}

/// The chapter's precision, recall and F for architecture `arch` ("a" or "b") from
/// prose/cad60-new-person.toml.
fn chapter_figures(arch: &str) -> Result<[String; 3]> {
    let prose = new_person_prose()?;
    Ok([
        prose.text(&format!("{arch}_precision"), &[])?,
        prose.text(&format!("{arch}_recall"), &[])?,
        prose.text(&format!("{arch}_f"), &[])?,
    ])
}

/// `cad60-new-person`: architecture A, persons 1-3 train, person 4 tests; also leave-one-person-out.
pub fn run_cad60(ctx: &Context) -> Result<Outcome> {
    let [p, r, f] = chapter_figures("a")?;
    new_person(
        ctx,
        "cad60-new-person",
        CAD60_TITLE,
        base_a(ctx),
        (&p, &r, &f),
    )
}

/// `cad60-new-person-b`: architecture B on the same split.
pub fn run_cad60_b(ctx: &Context) -> Result<Outcome> {
    let [p, r, f] = chapter_figures("b")?;
    new_person(
        ctx,
        "cad60-new-person-b",
        CAD60_B_TITLE,
        base_b(ctx),
        (&p, &r, &f),
    )
}
