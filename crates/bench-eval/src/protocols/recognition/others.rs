//! GWR against GNG, UI-PRMD, MSR Action3D and UTKinect.

use super::*;
use crate::protocols::recognition_probes::errors_line;
use hierarchy::metrics::ConfusionMatrix;

/// The words of `cad60-gwr-vs-gng` (prose/cad60-gwr-vs-gng.toml).
pub const GWR_GNG_PROSE: &str = include_str!("../prose/cad60-gwr-vs-gng.toml");

/// The words of `ui-prmd-recognition`, `msr-action3d` and `utkinect` (prose/cross-subject.toml).
pub const CROSS_SUBJECT_PROSE: &str = include_str!("../prose/cross-subject.toml");

fn cross_subject_prose() -> Result<Prose> {
    Prose::parse(CROSS_SUBJECT_PROSE, "prose/cross-subject.toml")
}

/// The GWR candidates of `cad60-gwr-vs-gng`: every distance threshold d_T = -ln a_T of the preset
/// divided by these (1: the preset; larger: more nodes).
const GWR_THRESHOLD_SCALES: [f64; 3] = [1.0, 2.0, 4.0];
/// The GNG candidates: insertion intervals lambda (100: Fritzke's; smaller: more nodes sooner).
const GNG_INSERTION_INTERVALS: [usize; 3] = [100, 50, 25];

/// GNG layers at the node counts a GWR hierarchy reached (issue 10, section 5): each layer of `gwr` as
/// a GNG capped at its GWR layer's count in `nodes`, inserting often enough (every `rows / (2 * cap)`
/// inputs, `rows` its training inputs estimated from `frames`, its subsampling and epochs) to reach the
/// cap within about the first half of its training. What is matched is the number of prototypes; the
/// insertion schedule is not Fritzke's.
pub fn gng_at_counts(
    gwr: &ArchitectureConfig,
    nodes: &[(String, usize)],
    frames: usize,
) -> ArchitectureConfig {
    let mut out = gwr.with_gng_layers(100);
    for l in &mut out.layers {
        let cap = nodes
            .iter()
            .find(|(name, _)| *name == l.name)
            .map_or(2, |(_, n)| *n)
            .max(2);
        let rows = frames / l.subsample.max(1) * l.epochs.max(1);
        let interval = (rows / (2 * cap)).max(1);
        l.network = som_core::NetworkParams::Gng(
            som_core::GngParams::new(cap).insertion_interval(interval),
        );
    }
    out.name = format!("{}-gng-matched", gwr.name);
    out
}

/// One row of `cad60-gwr-vs-gng`'s table (the encoding, the layers' `name`, per frame P, R, F and
/// accuracy, sequence accuracy, node counts), said on the console too, with its per-frame and
/// per-sequence metrics.
fn network_row(
    ctx: &Context,
    encoding: Encoding,
    name: &str,
    e: &hierarchy::select::Evaluation,
) -> (Vec<String>, Metrics, Metrics) {
    let m = e.confusion.metrics();
    let sm = e.sequence_confusion.metrics();
    ctx.say(format!("{} {name}: F {:.3}", encoding.name(), m.f_score));
    let row = vec![
        encoding.name().to_string(),
        name.to_string(),
        pct(m.precision_macro),
        pct(m.recall_macro),
        pct(m.f_score),
        pct(m.accuracy),
        pct(sm.accuracy),
        e.nodes
            .iter()
            .map(|(n, c)| format!("{n} {c}"))
            .collect::<Vec<_>>()
            .join(", "),
    ];
    (row, m, sm)
}

/// `cad60-gwr-vs-gng`: architecture A with GWR and with GNG layers, on joints and on the body model; the
/// new-person split, each network's growth parameter chosen on the training persons (GWR's distance
/// thresholds, GNG's insertion interval), and GNG again at the chosen GWR's node counts.
pub fn run_gwr_vs_gng(ctx: &Context) -> Result<Outcome> {
    let id = "cad60-gwr-vs-gng";
    let prose = Prose::parse(GWR_GNG_PROSE, "prose/cad60-gwr-vs-gng.toml")?;
    let mut head = String::new();
    let mut rows = Vec::new();
    let mut table = Vec::new();
    let mut json_rows = Vec::new();
    let mut baseline_notes = Vec::new();
    let mut source = String::new();
    let mut real = false;
    for encoding in [Encoding::Joints, Encoding::BodyModel] {
        let data = cad60(ctx, encoding)?;
        if head.is_empty() {
            head = header_with(ctx, id, GWR_GNG_TITLE, &data, prose.text("encodings", &[])?)?;
            source = data.source.clone();
            real = data.real;
        }
        let all: Vec<&LabelledSequence> = data.sequences.iter().collect();
        let test_subject = *subjects(&all).last().unwrap_or(&4);
        let (train, test) = split_by(&all, |s| s == test_subject);
        let mut base = with_subsample(&base_a(ctx), 4, 2);
        base.seed = ctx.seed;
        // Each network's growth parameter chosen by leave-one-training-person-out (issue 10, section 4):
        // GWR's distance thresholds d_T = -ln a_T divided by a factor (more nodes), GNG's insertion
        // interval lambda (a layer grows ~ rows / lambda nodes). Quick: the preset and Fritzke's 100.
        let (scales, intervals): (&[f64], &[usize]) = if ctx.quick {
            (&[1.0], &[100])
        } else {
            (&GWR_THRESHOLD_SCALES, &GNG_INSERTION_INTERVALS)
        };
        let candidate = |name: String, config: ArchitectureConfig| Candidate {
            name,
            readouts: vec![(config.readout_neighbours, config.frame_window)],
            config,
            mirror: false,
            feet: false,
        };
        let gwr_grid: Vec<Candidate> = scales
            .iter()
            .map(|&s| candidate(format!("d_T / {s}"), scale_thresholds(&base, s)))
            .collect();
        let gng_grid: Vec<Candidate> = intervals
            .iter()
            .map(|&l| candidate(format!("lambda {l}"), base.with_gng_layers(l)))
            .collect();
        // Both networks' growth parameters in one pool of trainings (a grid of one is not selected).
        let to_select: Vec<(&str, &[Candidate])> = [("GWR", &gwr_grid), ("GNG", &gng_grid)]
            .into_iter()
            .filter(|(_, g)| g.len() > 1)
            .map(|(n, g)| (n, g.as_slice()))
            .collect();
        let mut selections = select_many(
            ctx,
            &to_select,
            &data.classes,
            &train,
            usize::MAX,
            Schedule::Full,
        )?
        .into_iter();
        let mut choices = Vec::new();
        for grid in [&gwr_grid, &gng_grid] {
            let selection = if grid.len() > 1 {
                selections.next()
            } else {
                None
            };
            let chosen = selection.as_ref().map_or(0, |s| s.candidate);
            let scores = grid
                .iter()
                .enumerate()
                .map(|(i, c)| match &selection {
                    Some(s) => format!("{} {}", c.name, pct(s.scores[i][0].f_frame)),
                    None => format!("{} (no choice)", c.name),
                })
                .collect::<Vec<_>>()
                .join(", ");
            choices.push((grid[chosen].clone(), scores));
        }
        baseline_notes.push(prose.text(
            "choice_note",
            &[
                ("encoding", encoding.name().to_string()),
                ("gwr", choices[0].0.name.clone()),
                ("gwr_scores", choices[0].1.clone()),
                ("gng", choices[1].0.name.clone()),
                ("gng_scores", choices[1].1.clone()),
            ],
        )?);
        let gwr = choices[0].0.config.clone();
        let gng = choices[1].0.config.clone();
        let mut f = Vec::new();
        let mut fscore = Vec::new();
        // GWR (then GNG at its node counts) beside GNG with its own: two trainings at once.
        let (gwr_evals, gng_eval) = rayon::join(
            || -> Result<_> {
                let gwr_eval = evaluate(&gwr, &data.classes, &train, &test)?;
                let matched = gng_at_counts(&gwr, &gwr_eval.nodes, gwr_eval.train_frames);
                let matched_eval = evaluate(&matched, &data.classes, &train, &test)?;
                Ok((gwr_eval, matched_eval))
            },
            || evaluate(&gng, &data.classes, &train, &test),
        );
        let (gwr_eval, matched_eval) = gwr_evals?;
        let evals = [gwr_eval, gng_eval?, matched_eval];
        let names = [
            prose.text("gwr", &[])?,
            prose.text("gng", &[])?,
            prose.text("gng_matched", &[])?,
        ];
        for (name, e) in names.iter().zip(evals) {
            let (row, m, sm) = network_row(ctx, encoding, name, &e);
            table.push(row);
            json_rows.push(json!({"encoding": encoding.name(), "network": name,
                "per_decision": metrics_json(&m), "sequence_accuracy": sm.accuracy}));
            f.push(m.accuracy);
            fscore.push(m.f_score);
        }
        baseline_notes.push(prose.text(
            "matched_note",
            &[
                ("encoding", encoding.name().to_string()),
                ("gwr", pct(fscore[0])),
                ("gng", pct(fscore[1])),
                ("matched", pct(fscore[2])),
                (
                    "verdict",
                    prose.text(
                        // Within a point of F: a tie.
                        if (fscore[2] - fscore[0]).abs() < 0.01 {
                            "matched_tie"
                        } else if fscore[2] > fscore[0] {
                            "matched_rule"
                        } else {
                            "matched_count"
                        },
                        &[],
                    )?,
                ),
            ],
        )?);
        // The architecture the chapter split's protocol chooses (cad60-new-person's selection on the same
        // training persons; in `run-all` the memo has its trainings), with GWR layers and with GNG layers
        // at the node counts its GWR layers reached: the comparison at the architecture the project uses,
        // beside the preset's. Joints only (its hands and torso scaling read the 39 values); not quick.
        if encoding == Encoding::Joints && !ctx.quick {
            let grid = grid(&base_a(ctx), false, ctx.seed, &data.sequences)?;
            let chosen = super::cad60::split_protocol(ctx, &data, &grid, &[test_subject], false)?;
            let gwr = chosen.test;
            let gng = Candidate {
                name: format!("{} (GNG at the GWR's node counts)", chosen.candidate.name),
                config: gng_at_counts(&chosen.candidate.config, &gwr.nodes, gwr.train_frames),
                ..chosen.candidate.clone()
            };
            ctx.stage(
                "the selected architecture with GNG layers at its GWR's node counts",
                1,
            );
            let gng_eval = evaluate_candidate(&gng, &data.classes, &train, &test)?;
            ctx.advance();
            let label = format!(
                "`{}`, k {}, w {}",
                chosen.candidate.name,
                chosen.candidate.config.readout_neighbours,
                chosen.candidate.config.frame_window
            );
            let mut scores = Vec::new();
            for (row, e) in [("selected_gwr", &gwr), ("selected_gng", &gng_eval)] {
                let name = if row == "selected_gwr" {
                    prose.text(row, &[("candidate", label.clone())])?
                } else {
                    prose.text(row, &[])?
                };
                let (table_row, m, sm) = network_row(ctx, encoding, &name, e);
                table.push(table_row);
                json_rows.push(json!({"encoding": encoding.name(), "network": name,
                    "per_decision": metrics_json(&m), "sequence_accuracy": sm.accuracy,
                    "train_seconds": e.train_seconds}));
                scores.push((m.f_score, m.accuracy));
            }
            baseline_notes.push(prose.text(
                "selected_note",
                &[
                    ("candidate", label),
                    ("gwr", pct(scores[0].0)),
                    ("gng", pct(scores[1].0)),
                    ("seconds", format!("{:.1}", gng_eval.train_seconds)),
                ],
            )?);
            rows.push(prose.summary_row(
                "selected",
                &[
                    ("gwr", pct(scores[0].1)),
                    ("gng", pct(scores[1].1)),
                    ("data", data.source.clone()),
                ],
            )?);
        }
        // The baselines on the same encoding and split (issue 10, section 2).
        let (baselines, note, bj) =
            crate::protocols::recognition_probes::baseline_rows(ctx, &data.classes, &train, &test)?;
        for b in baselines {
            table.push(vec![
                encoding.name().to_string(),
                b[0].clone(),
                b[1].clone(),
                b[2].clone(),
                b[3].clone(),
                String::new(),
                b[4].clone(),
                String::new(),
            ]);
        }
        baseline_notes.push(prose.text(
            "baseline_note",
            &[("encoding", encoding.name().to_string()), ("note", note)],
        )?);
        json_rows.push(json!({"encoding": encoding.name(), "baselines": bj}));
        rows.push(prose.summary_row(
            "accuracy",
            &[
                ("encoding", encoding.name().to_string()),
                ("gwr", pct(f[0])),
                ("gng", pct(f[1])),
                ("data", data.source.clone()),
            ],
        )?);
    }
    let table = markdown_table(
        &[
            "encoding",
            "layers",
            "precision",
            "recall",
            "F",
            "accuracy",
            "sequence accuracy",
            "nodes",
        ],
        &table,
    );
    let text = prose.report(&[
        ("header", head),
        ("table", table),
        ("notes", baseline_notes.concat()),
    ])?;
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows,
        files: vec![md],
        metrics: json!({"protocol": id, "data": source, "real_data": real, "seed": ctx.seed,
            "results": json_rows}),
    })
}

/// The most validation folds of a cross-subject protocol's model selection: training subjects beyond
/// that share folds (`hierarchy::select::select_folds`), which bounds its cost (UI-PRMD's 7 training
/// subjects: 3 folds instead of 7).
const SELECTION_FOLDS: usize = 3;

/// The progress of one of several folds run side by side: its lines say which fold, its stages and
/// units are left to the stage that counts the folds (one fold's stage would replace another's).
struct FoldProgress<'a> {
    ctx: &'a Context,
    fold: String,
}

impl SelectionProgress for FoldProgress<'_> {
    fn say(&self, line: String) {
        self.ctx
            .say(format!("{}: {}", self.fold, line.trim_start()));
    }
}

/// The sequences of `all` whose subject `is_test` says tests, and the others (train, test).
fn split_by<'a>(
    all: &[&'a LabelledSequence],
    is_test: impl Fn(u32) -> bool,
) -> (Vec<&'a LabelledSequence>, Vec<&'a LabelledSequence>) {
    all.iter().copied().partition(|s| !is_test(s.subject))
}

/// A split the selection cannot run on is a clear error, not a confusing one from deep inside it.
fn check_split(id: &str, train: &[&LabelledSequence], test: &[&LabelledSequence]) -> Result<()> {
    let train_classes: std::collections::BTreeSet<u32> = train.iter().map(|s| s.label).collect();
    if train_classes.len() < 2 || test.is_empty() || subjects(train).len() < 2 {
        anyhow::bail!(
            "{id}: the split has {} training sequences of {} subjects and {} classes, and {} test \
             sequences; it needs at least 2 training subjects, 2 classes and 1 test sequence",
            train.len(),
            subjects(train).len(),
            train_classes.len(),
            test.len()
        );
    }
    Ok(())
}

/// Per architecture (A, B) the candidates of a cross-subject protocol: the default grid of the CAD-60
/// selection, each with its readouts (quick: the preset as it ran before, layer 1 on every 2nd frame,
/// alone). (The preset ran beside the grid until session 16; on UI-PRMD it was far from the better half
/// of the first fold, where halving stopped it, so leaving it out saves its training and changes no
/// choice.)
fn architecture_grids(
    ctx: &Context,
    data: &[LabelledSequence],
) -> Result<Vec<(&'static str, Vec<Candidate>)>> {
    let mut grids = Vec::new();
    for (arch, base) in [("A", base_a(ctx)), ("B", base_b(ctx))] {
        let cands = if ctx.quick {
            let mut config = with_subsample(&base, 2, 1);
            config.seed = ctx.seed;
            vec![Candidate {
                name: format!("preset {arch}"),
                readouts: readout_grid(&config, ctx.quick),
                config,
                mirror: false,
                feet: false,
            }]
        } else {
            grid(&base, false, ctx.seed, data)?
        };
        grids.push((arch, cands));
    }
    Ok(grids)
}

/// What one split of a cross-subject protocol measured.
struct SplitRun {
    /// Per architecture, its choice on the training subjects.
    selections: Vec<hierarchy::select::Selection>,
    /// Per architecture, the chosen candidate with its readout and sequence vote.
    chosen: Vec<Candidate>,
    /// Per architecture, the chosen candidate trained on every training subject and tested.
    finals: Vec<hierarchy::select::Evaluation>,
    /// The two baselines on the same split.
    baselines: crate::protocols::recognition_probes::Baselines,
    /// When asked for, the two baselines on each of the selection's validation folds (in the order of
    /// [`validation_folds`]); else empty.
    validation_baselines: Vec<crate::protocols::recognition_probes::Baselines>,
}

/// One split: each architecture's candidates chosen on the training subjects only (at most
/// [`SELECTION_FOLDS`] folds of them; the test subjects never take part), by successive halving with both
/// architectures' trainings in one pool (no core waits for A's last fold; only the better half of the
/// candidates on the first fold go on), then the chosen ones trained on every training subject and
/// tested, the baselines beside them.
/// With `validation_baselines` the baselines also run on each of the selection's validation folds,
/// beside the final trainings.
fn run_split(
    progress: &dyn SelectionProgress,
    grids: &[(&'static str, Vec<Candidate>)],
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
    validation_baselines: bool,
) -> Result<SplitRun> {
    let selections = select_many(
        progress,
        &grids
            .iter()
            .map(|(arch, c)| (*arch, c.as_slice()))
            .collect::<Vec<_>>(),
        classes,
        train,
        SELECTION_FOLDS,
        Schedule::Halving,
    )?;
    let chosen: Vec<Candidate> = grids
        .iter()
        .zip(&selections)
        .map(|((_, cands), s)| s.chosen(cands))
        .collect();
    // The chosen candidates as validated (with their mirrored training copies when they ask for them),
    // both architectures at once, and beside them the baselines (a core would otherwise wait for A).
    let folds = if validation_baselines {
        validation_folds(&subjects(train), SELECTION_FOLDS)
    } else {
        Vec::new()
    };
    progress.stage(
        &format!(
            "the chosen architectures trained and tested, and the baselines (frame 5-NN over {} \
             training sequences, the sequence logistic regression; then on {} validation folds)",
            train.len(),
            folds.len()
        ),
        chosen.len() + 2 + 2 * folds.len(),
    );
    let (finals, (baselines, on_folds)) = rayon::join(
        || {
            try_parallel_map(&chosen, &|c: &Candidate| {
                let e = evaluate_candidate(c, classes, train, test);
                progress.advance();
                Ok(e?)
            })
        },
        || {
            let baselines = crate::protocols::recognition_probes::compute_baselines(
                progress, classes, train, test,
            );
            let on_folds = try_parallel_map(&folds, &|left_out: &Vec<u32>| {
                let (inner_train, inner_test) = split_by(train, |s| left_out.contains(&s));
                crate::protocols::recognition_probes::compute_baselines(
                    progress,
                    classes,
                    &inner_train,
                    &inner_test,
                )
            });
            (baselines, on_folds)
        },
    );
    Ok(SplitRun {
        selections,
        chosen,
        finals: finals?,
        baselines: baselines?,
        validation_baselines: on_folds?,
    })
}

/// One architecture's row of a cross-subject results table (`name`; per decision P, R, F; sequence
/// accuracy; training seconds) and its summary row, said on the console too.
fn architecture_rows(
    ctx: &Context,
    prose: &Prose,
    id: &str,
    (arch, name): (&str, String),
    (m, sm): (&Metrics, &Metrics),
    train_seconds: f64,
    source: &str,
) -> Result<(Vec<String>, SummaryRow)> {
    ctx.say(format!("{id} {arch}: F {:.3}", m.f_score));
    let row = vec![
        name,
        pct(m.precision_macro),
        pct(m.recall_macro),
        pct(m.f_score),
        pct(sm.accuracy),
        format!("{train_seconds:.1}"),
    ];
    let summary = shared_summary_row(
        prose,
        id,
        "architecture",
        &[
            ("arch", arch.to_string()),
            ("f", pct(m.f_score)),
            ("accuracy", pct(sm.accuracy)),
            ("data", source.to_string()),
        ],
    )?;
    Ok((row, summary))
}

/// The list of the sequences each got wrong: each architecture's (by its sequence confusion), then the
/// frame k-NN's majority and the logistic regression's.
fn error_lines(
    prose: &Prose,
    archs: &[(&str, &ConfusionMatrix)],
    knn: &ConfusionMatrix,
    linear: &ConfusionMatrix,
) -> Result<String> {
    let mut out = String::new();
    for (arch, c) in archs {
        out.push_str(&prose.text(
            "error_line",
            &[
                ("who", format!("architecture {arch}")),
                ("errors", errors_line(c)),
            ],
        )?);
    }
    for (who, c) in [("error_knn", knn), ("error_linear", linear)] {
        out.push_str(&prose.text(
            "error_line",
            &[("who", prose.text(who, &[])?), ("errors", errors_line(c))],
        )?);
    }
    Ok(out)
}

/// A cross-subject results table: the architectures' rows ([`architecture_rows`]), then the baselines'
/// (their training seconds left empty).
fn results_table(mut rows: Vec<Vec<String>>, baselines: Vec<Vec<String>>) -> String {
    for mut row in baselines {
        row.push(String::new());
        rows.push(row);
    }
    markdown_table(
        &[
            "architecture",
            "precision",
            "recall",
            "F",
            "sequence accuracy",
            "train s",
        ],
        &rows,
    )
}

/// A cross-subject protocol on a loaded skeleton data set (UI-PRMD, MSR, UTKinect), architectures A and B.
pub(super) fn cross_subject(
    ctx: &Context,
    id: &str,
    title: &str,
    data: Data,
    test_subjects: &dyn Fn(u32) -> bool,
    extra: &str,
) -> Result<Outcome> {
    let prose = cross_subject_prose()?;
    let encoding = Encoding::Joints;
    let all: Vec<&LabelledSequence> = data.sequences.iter().collect();
    let (train, test) = split_by(&all, test_subjects);
    check_split(id, &train, &test)?;
    let mut rows = Vec::new();
    let mut metrics = Vec::new();
    let mut table = Vec::new();
    let persons = subjects(&train);
    let mut readout_text = String::new();
    let grids = architecture_grids(ctx, &data.sequences)?;
    let SplitRun {
        selections,
        chosen,
        finals,
        baselines,
        validation_baselines,
    } = run_split(ctx, &grids, &data.classes, &train, &test, true)?;
    let errors = error_lines(
        &prose,
        &grids
            .iter()
            .zip(&finals)
            .map(|((arch, _), e)| (*arch, &e.sequence_confusion))
            .collect::<Vec<_>>(),
        &baselines.sequence_confusion,
        &baselines.linear_confusion,
    )?;
    let baselines = crate::protocols::recognition_probes::report_baselines(&baselines);
    let folds = validation_folds(&persons, SELECTION_FOLDS);
    for ((((arch, cands), selection), chosen), e) in
        grids.iter().zip(&selections).zip(&chosen).zip(&finals)
    {
        let config = chosen.config.clone();
        readout_text.push_str(&prose.text(
            "readout",
            &[
                ("arch", arch.to_string()),
                ("persons", format!("{persons:?}")),
                ("folds", folds.len().to_string()),
                ("groups", format!("{folds:?}")),
                ("table", grid_table(cands, Some(selection))),
                (
                    "section",
                    readout_section(&cands[selection.candidate], selection)?,
                ),
                ("config", chosen_file(chosen)),
            ],
        )?);
        let m = e.confusion.metrics();
        let sm = e.sequence_confusion.metrics();
        let name = format!(
            "{arch} (readout k {}, w {})",
            config.readout_neighbours, config.frame_window
        );
        let (row, summary) = architecture_rows(
            ctx,
            &prose,
            id,
            (arch, name),
            (&m, &sm),
            e.train_seconds,
            &data.source,
        )?;
        table.push(row);
        rows.push(summary);
        metrics.push(
            json!({"architecture": arch, "per_decision": metrics_json(&m),
            "per_sequence": metrics_json(&sm), "config_toml": config.to_toml_string(),
            "readout": {"readout_neighbours": config.readout_neighbours,
                "frame_window": config.frame_window},
            "readout_grid": {"readout_neighbours": READOUT_NEIGHBOURS, "frame_window": FRAME_WINDOWS},
            "chosen_candidate": cands[selection.candidate].name,
            "validation": selection.to_json(cands)}),
        );
    }
    let (baselines, note, baseline_json) = baselines?;
    let table = results_table(table, baselines);
    let (validation, validation_row, validation_json) = validation_comparison(
        &prose,
        &grids,
        &selections,
        &validation_folds(&persons, SELECTION_FOLDS),
        &validation_baselines,
    )?;
    let mut validation_row = validation_row;
    validation_row.push(("data", data.source.clone()));
    let mut row = prose.summary_row("validation-baselines", &validation_row)?;
    row.protocol = id.into();
    rows.push(row);
    let text = prose.report(&[
        ("header", header(ctx, id, title, &data, encoding)?),
        ("split", extra.to_string()),
        ("table", table),
        ("note", note),
        ("errors", errors),
        ("validation", validation),
        ("readouts", readout_text),
    ])?;
    metrics.push(json!({"baselines": baseline_json}));
    metrics.push(json!({"validation_folds": validation_json}));
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows,
        files: vec![md],
        metrics: json!({"protocol": id, "data": data.source, "real_data": data.real,
            "seed": ctx.seed, "results": metrics}),
    })
}

/// The values of a summary row, by name.
type SummaryValues = Vec<(&'static str, String)>;

/// The chosen candidates' validation scores beside the baselines on the same validation folds of the
/// training subjects (`folds`, [`validation_folds`] of [`SELECTION_FOLDS`]; `per_fold` the baselines on
/// each, [`run_split`]'s): a comparison on more subjects than the test split holds, with the test
/// subjects out of it. The text, the summary row's values (but its data) and the JSON.
fn validation_comparison(
    prose: &Prose,
    grids: &[(&'static str, Vec<Candidate>)],
    selections: &[hierarchy::select::Selection],
    folds: &[Vec<u32>],
    per_fold: &[crate::protocols::recognition_probes::Baselines],
) -> Result<(String, SummaryValues, serde_json::Value)> {
    let n = per_fold.len().max(1) as f64;
    let mean = |f: &dyn Fn(&crate::protocols::recognition_probes::Baselines) -> f64| {
        per_fold.iter().map(f).sum::<f64>() / n
    };
    let (knn_f, knn_sequence, linear) = (
        mean(&|b| b.frame.f_score),
        mean(&|b| b.sequence.accuracy),
        mean(&|b| b.linear.accuracy),
    );
    let mut archs = Vec::new();
    let mut arch_json = Vec::new();
    let (mut names, mut ours) = (Vec::new(), Vec::new());
    for ((arch, cands), selection) in grids.iter().zip(selections) {
        let v = selection.chosen_scores(cands);
        let sequence = v.sequence_accuracy_by(selection.sequence_vote);
        names.push(format!("architecture {arch}"));
        ours.push(format!("{} / {}", pct(v.f_frame), pct(sequence)));
        archs.push(prose.text(
            "validation_arch",
            &[
                ("arch", arch.to_string()),
                ("f", pct(v.f_frame)),
                ("sequence", pct(sequence)),
            ],
        )?);
        arch_json.push(json!({"architecture": arch, "f_frame": v.f_frame,
            "sequence_accuracy": sequence}));
    }
    let text = prose.text(
        "validation",
        &[
            ("folds", folds.len().to_string()),
            ("archs", archs.join(", ")),
            ("knn_f", pct(knn_f)),
            ("knn_sequence", pct(knn_sequence)),
            ("linear", pct(linear)),
        ],
    )?;
    let row = vec![
        ("archs", names.join("; ")),
        ("ours", ours.join("; ")),
        ("knn_f", pct(knn_f)),
        ("knn_sequence", pct(knn_sequence)),
        ("linear", pct(linear)),
    ];
    Ok((
        text,
        row,
        json!({"folds": folds, "hierarchy": arch_json, "frame_knn_f_score": knn_f,
            "frame_knn_sequence_accuracy": knn_sequence, "linear_sequence_accuracy": linear}),
    ))
}

/// `ui-prmd-recognition`: the 10 movements (correct and incorrect repetitions), subjects 1-7 train,
/// 8-10 test.
pub fn run_ui_prmd(ctx: &Context) -> Result<Outcome> {
    let prose = cross_subject_prose()?;
    let data = match ctx.dataset_dir(datasets::DatasetId::UiPrmd) {
        Some(dir) => {
            let ds = datasets::ui_prmd::load(&dir)
                .with_context(|| format!("loading {}", dir.display()))?;
            let (classes, sequences) = prepare(&ds.sequences, Encoding::Joints, &|_| true)?;
            Data {
                notes: vec![prose.text(
                    "ui_prmd_note",
                    &[
                        ("repetitions", sequences.len().to_string()),
                        ("movements", classes.len().to_string()),
                    ],
                )?],
                classes,
                sequences,
                source: prose.text("ui_prmd_source", &[])?,
                real: true,
            }
        }
        None => synthetic(ctx, Layout::UiPrmd, 30.0, Encoding::Joints)?,
    };
    // The synthetic stand-in has fewer subjects than UI-PRMD's ten: its last subject tests.
    let last_subject = data.sequences.iter().map(|s| s.subject).max().unwrap_or(0);
    let (first_test, split) = if data.real {
        (8, prose.text("ui_prmd_split", &[])?)
    } else {
        (
            last_subject,
            prose.text(
                "ui_prmd_split_synthetic",
                &[("last", last_subject.to_string())],
            )?,
        )
    };
    cross_subject(
        ctx,
        "ui-prmd-recognition",
        UI_PRMD_TITLE,
        data,
        &|s| s >= first_test,
        &split,
    )
}

pub(super) fn skipped(ctx: &Context, id: &str, title: &str, folder: &str) -> Result<Outcome> {
    // The root goes to the console only: a results file must not carry a path of one machine.
    ctx.say(format!(
        "{id}: no {folder}/ folder under {}",
        ctx.datasets
            .as_ref()
            .map_or("SOM_DATASETS (not set)".to_string(), |p| p
                .display()
                .to_string())
    ));
    let prose = cross_subject_prose()?;
    let text = prose.text(
        "skipped",
        &[
            ("title", title.to_string()),
            ("cmd", ctx.command(id)),
            ("folder", folder.to_string()),
            (
                "not_set",
                if ctx.datasets.is_some() {
                    String::new()
                } else {
                    prose.text("skipped_not_set", &[])?
                },
            ),
        ],
    )?;
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows: vec![shared_summary_row(
            &prose,
            id,
            "skipped",
            &[("title", title.to_string()), ("folder", folder.to_string())],
        )?],
        files: vec![md],
        metrics: json!({"protocol": id, "skipped": true}),
    })
}

/// `msr-action3d`: AS1, AS2, AS3, odd subjects train, even test (runs only when the folder exists).
pub fn run_msr(ctx: &Context) -> Result<Outcome> {
    let id = "msr-action3d";
    let Some(dir) = ctx.dataset_dir(datasets::DatasetId::MsrAction3d) else {
        return skipped(ctx, id, MSR_TITLE, "msr-action3d");
    };
    let ds =
        datasets::msr_action3d::load(&dir).with_context(|| format!("loading {}", dir.display()))?;
    let prose = cross_subject_prose()?;
    let sets: [(&str, [u32; 8]); 3] = [
        ("AS1", [2, 3, 5, 6, 10, 13, 18, 20]),
        ("AS2", [1, 4, 7, 8, 9, 11, 12, 14]),
        ("AS3", [6, 14, 15, 16, 17, 18, 19, 20]),
    ];
    let mut rows = Vec::new();
    let mut files = Vec::new();
    let mut metrics = Vec::new();
    for (name, actions) in sets {
        let keep_ids: Vec<String> = ds
            .sequences
            .iter()
            .filter(|s| {
                s.id.get(1..3)
                    .and_then(|a| a.parse::<u32>().ok())
                    .is_some_and(|a| actions.contains(&a))
            })
            .map(|s| s.id.clone())
            .collect();
        let subset: Vec<Sequence> = ds
            .sequences
            .iter()
            .filter(|s| keep_ids.contains(&s.id))
            .cloned()
            .collect();
        if subset.is_empty() {
            // A copy without the set's actions (a partial download): the set is skipped and says so,
            // the others run.
            let reason = prose.text("msr_set_absent", &[("actions", format!("{actions:?}"))])?;
            ctx.say(format!("{id}: {name} skipped: {reason}"));
            rows.push(shared_summary_row(
                &prose,
                id,
                "set-absent",
                &[("set", name.to_string()), ("reason", reason.clone())],
            )?);
            metrics.push(json!({"set": name, "skipped": reason}));
            continue;
        }
        let (classes, sequences) = prepare(&subset, Encoding::Joints, &|_| true)?;
        let data = Data {
            classes,
            sequences,
            source: prose.text("msr_source", &[])?,
            real: true,
            notes: vec![prose.text("msr_note", &[("set", name.to_string())])?],
        };
        let sub_id = format!("{id}-{}", name.to_lowercase());
        let o = cross_subject(
            ctx,
            &sub_id,
            MSR_TITLE,
            data,
            &|s| s % 2 == 0,
            &prose.text("msr_split", &[])?,
        )?;
        for mut r in o.rows {
            r.protocol = id.into();
            r.measure = prose.text(
                "msr_measure",
                &[("set", name.to_string()), ("measure", r.measure)],
            )?;
            rows.push(r);
        }
        files.extend(o.files);
        metrics.push(o.metrics);
    }
    Ok(Outcome {
        rows,
        files,
        metrics: json!({"protocol": id, "sets": metrics}),
    })
}

/// `utkinect`: leave one subject out (runs only when the folder exists).
pub fn run_utkinect(ctx: &Context) -> Result<Outcome> {
    let id = "utkinect";
    let Some(dir) = ctx.dataset_dir(datasets::DatasetId::Utkinect) else {
        return skipped(ctx, id, UTK_TITLE, "utkinect");
    };
    let ds =
        datasets::utkinect::load(&dir).with_context(|| format!("loading {}", dir.display()))?;
    let (classes, sequences) = prepare(&ds.sequences, Encoding::Joints, &|_| true)?;
    let prose = cross_subject_prose()?;
    let data = Data {
        classes,
        sequences,
        source: prose.text("utk_source", &[])?,
        real: true,
        notes: vec![],
    };
    leave_one_subject_out(ctx, id, UTK_TITLE, data, &prose.text("utk_split", &[])?)
}

/// A cross-subject protocol by leave one subject out, architectures A and B: each subject tests once and
/// the others train; in each fold both architectures choose their parameters on that fold's training
/// subjects only ([`run_split`]: the test subject never takes part in its own fold's choice), so the
/// choices may differ from fold to fold. The measures are over the merged folds (every test sequence and
/// frame once); the table per fold says what each chose and scored.
pub(super) fn leave_one_subject_out(
    ctx: &Context,
    id: &str,
    title: &str,
    data: Data,
    extra: &str,
) -> Result<Outcome> {
    let prose = cross_subject_prose()?;
    let encoding = Encoding::Joints;
    let all: Vec<&LabelledSequence> = data.sequences.iter().collect();
    let persons = subjects(&all);
    if persons.len() < 3 {
        anyhow::bail!(
            "{id}: leave one subject out needs at least 3 subjects (2 to train and choose on, 1 to \
             test), and the data has {}",
            persons.len()
        );
    }
    let grids = architecture_grids(ctx, &data.sequences)?;
    let classes = &data.classes;
    let merged = || ConfusionMatrix::new(classes);
    let mut frame: Vec<ConfusionMatrix> = grids.iter().map(|_| merged()).collect();
    let mut sequence: Vec<ConfusionMatrix> = grids.iter().map(|_| merged()).collect();
    let (mut knn_frame, mut knn_sequence, mut linear) = (merged(), merged(), merged());
    let mut fold_rows = Vec::new();
    let mut choices = String::new();
    let mut fold_json = Vec::new();
    let mut alphas = Vec::new();
    let mut train_seconds = vec![0.0; grids.len()];
    // The folds run side by side (each fold's own work is parallel too, but not enough to fill the
    // cores); training is deterministic, so this changes only the wall time. One stage counts the folds
    // (a fold's own stages would replace each other's), and each fold's lines name it.
    ctx.stage(
        format!(
            "leave-one-subject-out folds, each choosing its parameters on its training subjects ({} \
             folds)",
            persons.len()
        ),
        persons.len(),
    );
    let fold_runs = try_parallel_map(&persons, &|&subject: &u32| {
        let (train, test) = split_by(&all, |s| s == subject);
        check_split(id, &train, &test)?;
        ctx.say(format!(
            "{id}: the fold that tests subject {subject} ({} training sequences, {} test) starts",
            train.len(),
            test.len()
        ));
        let progress = FoldProgress {
            ctx,
            fold: format!("fold {subject}"),
        };
        let run = run_split(&progress, &grids, classes, &train, &test, false);
        ctx.advance();
        run
    })?;
    for (&subject, run) in persons.iter().zip(&fold_runs) {
        let test_len = all.iter().filter(|s| s.subject == subject).count();
        let mut row = vec![subject.to_string(), test_len.to_string()];
        let mut fold_archs = Vec::new();
        for (a, ((((arch, cands), selection), chosen), e)) in grids
            .iter()
            .zip(&run.selections)
            .zip(&run.chosen)
            .zip(&run.finals)
            .enumerate()
        {
            frame[a].merge(&e.confusion);
            sequence[a].merge(&e.sequence_confusion);
            train_seconds[a] += e.train_seconds;
            let readout = format!(
                "{}, k {}, w {}",
                cands[selection.candidate].name,
                chosen.config.readout_neighbours,
                chosen.config.frame_window
            );
            row.push(readout.clone());
            row.push(pct(e.confusion.metrics().f_score));
            row.push(pct(e.sequence_confusion.metrics().accuracy));
            choices.push_str(&prose.text(
                "loso_choice",
                &[
                    ("subject", subject.to_string()),
                    ("arch", arch.to_string()),
                    ("choice", readout),
                    ("validation", pct(selection.chosen_scores(cands).f_frame)),
                ],
            )?);
            fold_archs.push(json!({"architecture": arch,
                "chosen_candidate": cands[selection.candidate].name,
                "readout": {"readout_neighbours": chosen.config.readout_neighbours,
                    "frame_window": chosen.config.frame_window},
                "per_decision": metrics_json(&e.confusion.metrics()),
                "per_sequence": metrics_json(&e.sequence_confusion.metrics()),
                "validation": selection.to_json(cands)}));
        }
        let b = &run.baselines;
        knn_frame.merge(&b.frame_confusion);
        knn_sequence.merge(&b.sequence_confusion);
        linear.merge(&b.linear_confusion);
        alphas.push(b.alpha);
        row.push(pct(b.frame.f_score));
        row.push(pct(b.sequence.accuracy));
        row.push(pct(b.linear.accuracy));
        fold_rows.push(row);
        fold_json.push(json!({"subject": subject, "test_sequences": test_len,
            "architectures": fold_archs,
            "baselines": {"frame_knn": {"per_frame_f": b.frame.f_score,
                "per_sequence_accuracy": b.sequence.accuracy},
                "sequence_logistic": {"alpha": b.alpha, "validation_accuracy": b.scores,
                "per_sequence_accuracy": b.linear.accuracy}}}));
    }
    let mut table = Vec::new();
    let mut rows = Vec::new();
    let mut results = Vec::new();
    for (a, (arch, _)) in grids.iter().enumerate() {
        let m = frame[a].metrics();
        let sm = sequence[a].metrics();
        let name = prose.text("loso_arch", &[("arch", arch.to_string())])?;
        let (row, summary) = architecture_rows(
            ctx,
            &prose,
            id,
            (arch, name),
            (&m, &sm),
            train_seconds[a],
            &data.source,
        )?;
        table.push(row);
        rows.push(summary);
        results.push(
            json!({"architecture": arch, "per_decision": metrics_json(&m),
            "per_sequence": metrics_json(&sm)}),
        );
    }
    let errors = error_lines(
        &prose,
        &grids
            .iter()
            .zip(&sequence)
            .map(|((arch, _), c)| (*arch, c))
            .collect::<Vec<_>>(),
        &knn_sequence,
        &linear,
    )?;
    let (km, ksm, lm) = (
        knn_frame.metrics(),
        knn_sequence.metrics(),
        linear.metrics(),
    );
    let table = results_table(
        table,
        crate::protocols::recognition_probes::baseline_table_rows(&km, &ksm, &lm)?,
    );
    let mut fold_header = vec!["subject left out".to_string(), "test sequences".to_string()];
    for (arch, _) in &grids {
        fold_header.push(format!("{arch}: chosen, readout"));
        fold_header.push(format!("{arch}: F per frame"));
        fold_header.push(format!("{arch}: sequence accuracy"));
    }
    fold_header.extend(
        [
            "5-NN F per frame",
            "5-NN sequence accuracy",
            "logistic sequence accuracy",
        ]
        .map(String::from),
    );
    let fold_header: Vec<&str> = fold_header.iter().map(String::as_str).collect();
    let text = prose.text(
        "loso_report",
        &[
            ("header", header(ctx, id, title, &data, encoding)?),
            ("split", extra.to_string()),
            ("table", table),
            (
                "alphas",
                format!("{:?}", crate::protocols::recognition_probes::ALPHAS),
            ),
            (
                "chosen_alphas",
                alphas
                    .iter()
                    .map(|a| a.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
            ),
            ("folds", markdown_table(&fold_header, &fold_rows)),
            ("errors", errors),
            ("persons", persons.len().to_string()),
            ("inner", SELECTION_FOLDS.to_string()),
            ("choices", choices),
        ],
    )?;
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows,
        files: vec![md],
        metrics: json!({"protocol": id, "data": data.source, "real_data": data.real,
            "seed": ctx.seed, "split": "leave one subject out", "results": results,
            "baselines": {"frame_knn": {"per_frame_f": km.f_score,
                "per_frame_precision": km.precision_macro, "per_frame_recall": km.recall_macro,
                "per_sequence_accuracy": ksm.accuracy},
                "sequence_logistic": {"alphas": alphas, "per_sequence_accuracy": lm.accuracy}},
            "folds": fold_json}),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_split_without_two_classes_or_a_test_sequence_is_a_clear_error() {
        let ctx = Context {
            quick: true,
            ..Context::exploration()
        };
        let seq = |subject: u32, label: u32| LabelledSequence {
            id: format!("s{subject}-{label}"),
            subject,
            label,
            poses: ndarray::Array2::zeros((20, 39)),
            feet: None,
        };
        let data = |sequences: Vec<LabelledSequence>| Data {
            classes: vec!["a".into(), "b".into()],
            sequences,
            source: "test".into(),
            real: false,
            notes: vec![],
        };
        // One class on the training side.
        let one_class = data(vec![seq(1, 0), seq(3, 0), seq(2, 0), seq(2, 1)]);
        let e = cross_subject(&ctx, "x", "x", one_class, &|s| s % 2 == 0, "")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("1 classes") && e.contains("at least 2 training subjects, 2 classes"),
            "{e}"
        );
        // No test sequence.
        let no_test = data(vec![seq(1, 0), seq(3, 1)]);
        let e = cross_subject(&ctx, "x", "x", no_test, &|s| s % 2 == 0, "")
            .unwrap_err()
            .to_string();
        assert!(e.contains("and 0 test sequences"), "{e}");
    }

    /// The selected architecture's rows run only in a full run (not in the tests' quick ones): their
    /// words take exactly the values `run_gwr_vs_gng` gives them.
    #[test]
    fn the_selected_architecture_rows_fill_their_text() {
        let prose = Prose::parse(GWR_GNG_PROSE, "prose/cad60-gwr-vs-gng.toml").unwrap();
        let gwr = prose
            .text("selected_gwr", &[("candidate", "`x`, k 1, w 5".into())])
            .unwrap();
        assert!(
            gwr.contains("`x`, k 1, w 5") && gwr.ends_with("GWR"),
            "{gwr}"
        );
        let gng = prose.text("selected_gng", &[]).unwrap();
        assert!(gng.contains("GNG"), "{gng}");
        let note = prose
            .text(
                "selected_note",
                &[
                    ("candidate", "`x`".into()),
                    ("gwr", "80.0".into()),
                    ("gng", "75.0".into()),
                    ("seconds", "1.0".into()),
                ],
            )
            .unwrap();
        assert!(note.contains("GWR 80.0") && note.contains("75.0"), "{note}");
        let row = prose
            .summary_row(
                "selected",
                &[
                    ("gwr", "80.0".into()),
                    ("gng", "75.0".into()),
                    ("data", "CAD-60 (real)".into()),
                ],
            )
            .unwrap();
        assert_eq!(row.ours, "80.0 / 75.0");
    }

    #[test]
    fn gng_at_counts_caps_each_layer_at_its_gwr_count_and_reaches_it_in_half_the_inputs() {
        let gwr = with_subsample(&ArchitectureConfig::architecture_a(), 4, 2);
        let counts: Vec<(String, usize)> = gwr
            .layers
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != 0)
            .map(|(i, l)| (l.name.clone(), 50 * i))
            .collect();
        let frames = 40_000;
        let matched = gng_at_counts(&gwr, &counts, frames);
        for (i, l) in matched.layers.iter().enumerate() {
            let som_core::NetworkParams::Gng(p) = &l.network else {
                panic!("{} is not a GNG", l.name);
            };
            let cap = if i == 0 { 2 } else { 50 * i };
            assert_eq!(p.max_nodes, cap, "{}", l.name);
            let rows = frames / l.subsample * l.epochs;
            assert!(p.insertion_interval >= 1);
            assert!(
                rows / p.insertion_interval >= 2 * cap - 1,
                "{}: {} insertions for a cap of {cap}",
                l.name,
                rows / p.insertion_interval
            );
        }
    }
}
