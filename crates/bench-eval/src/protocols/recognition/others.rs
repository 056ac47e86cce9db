//! GWR against GNG, UI-PRMD, MSR Action3D and UTKinect.

use super::*;

/// `cad60-gwr-vs-gng`: architecture A with GWR and with GNG layers, on joints and on the body model; the
/// new-person split, each with the preset parameters (GWR) or Fritzke's defaults (GNG), no tuning.
pub fn run_gwr_vs_gng(ctx: &Context) -> Result<Outcome> {
    let id = "cad60-gwr-vs-gng";
    let mut text = String::new();
    let mut rows = Vec::new();
    let mut table = Vec::new();
    let mut json_rows = Vec::new();
    let mut baseline_notes = Vec::new();
    let mut source = String::new();
    let mut real = false;
    for encoding in [Encoding::Joints, Encoding::BodyModel] {
        let data = cad60(ctx, encoding)?;
        if text.is_empty() {
            text = header(ctx, id, GWR_GNG_TITLE, &data, encoding);
            text = text.replace(
                &format!("- Encoding: {}\n", encoding.name()),
                "- Encodings: 39-value joints and the body model\n",
            );
            source = data.source.clone();
            real = data.real;
        }
        let all: Vec<&LabelledSequence> = data.sequences.iter().collect();
        let test_subject = *subjects(&all).last().unwrap_or(&4);
        let train: Vec<&LabelledSequence> = all
            .iter()
            .copied()
            .filter(|s| s.subject != test_subject)
            .collect();
        let test: Vec<&LabelledSequence> = all
            .iter()
            .copied()
            .filter(|s| s.subject == test_subject)
            .collect();
        let mut gwr = with_subsample(&base_a(ctx), 4, 2);
        gwr.seed = ctx.seed;
        // GNG inserts a node every lambda inputs; with lambda 100 a layer grows ~ rows / 100 nodes.
        let gng = gwr.with_gng_layers(100);
        let mut f = Vec::new();
        for (name, config) in [("GWR", &gwr), ("GNG", &gng)] {
            let e = evaluate(config, &data.classes, &train, &test)?;
            let m = e.confusion.metrics();
            let sm = e.sequence_confusion.metrics();
            ctx.say(format!("{} {name}: F {:.3}", encoding.name(), m.f_score));
            table.push(vec![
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
            ]);
            json_rows.push(json!({"encoding": encoding.name(), "network": name,
                "per_decision": metrics_json(&m), "sequence_accuracy": sm.accuracy}));
            f.push(m.accuracy);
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
        baseline_notes.push(format!("{}: {note}", encoding.name()));
        json_rows.push(json!({"encoding": encoding.name(), "baselines": bj}));
        rows.push(SummaryRow {
            protocol: id.into(),
            measure: format!("accuracy GWR / GNG, {}", encoding.name()),
            chapter: "94 / 89 (KT data, private)".into(),
            ours: format!("{} / {}", pct(f[0]), pct(f[1])),
            data: data.source.clone(),
        });
    }
    let _ = writeln!(
        text,
        "New-person split (last person tests). Architecture A with the preset parameters, training \
         subsampled (layer 1 every 4th frame, higher layers every 2nd); GNG layers take the same node caps \
         with Fritzke's defaults and one insertion every 100 inputs. The chapter's 94% against 89% was \
         measured on its private KT data.\n"
    );
    text.push_str(&markdown_table(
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
    ));
    for n in &baseline_notes {
        let _ = writeln!(text, "\n{n}");
    }
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows,
        files: vec![md],
        metrics: json!({"protocol": id, "data": source, "real_data": real, "seed": ctx.seed,
            "results": json_rows}),
    })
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
    let encoding = Encoding::Joints;
    let mut text = header(ctx, id, title, &data, encoding);
    text.push_str(extra);
    let all: Vec<&LabelledSequence> = data.sequences.iter().collect();
    let train: Vec<&LabelledSequence> = all
        .iter()
        .copied()
        .filter(|s| !test_subjects(s.subject))
        .collect();
    let test: Vec<&LabelledSequence> = all
        .iter()
        .copied()
        .filter(|s| test_subjects(s.subject))
        .collect();
    let mut rows = Vec::new();
    let mut metrics = Vec::new();
    let mut table = Vec::new();
    let persons = subjects(&train);
    let mut readout_text = String::new();
    for (arch, base) in [("A", base_a(ctx)), ("B", base_b(ctx))] {
        let mut config = with_subsample(&base, 2, 1);
        config.seed = ctx.seed;
        // The readout (k, w) by leave-one-training-subject-out with the preset layers; the test subjects
        // never take part.
        let preset = Candidate {
            name: format!("preset {arch}"),
            readouts: readout_grid(&config, ctx.quick),
            config,
            mirror: false,
        };
        let selection = select(ctx, std::slice::from_ref(&preset), &data.classes, &train)?;
        let chosen = selection.chosen(std::slice::from_ref(&preset));
        let config = chosen.config.clone();
        let _ = writeln!(
            readout_text,
            "Architecture {arch}, readout chosen by leave-one-training-subject-out over subjects \
             {persons:?}. {}",
            readout_section(&preset, &selection)
        );
        let e = evaluate(&config, &data.classes, &train, &test)?;
        let m = e.confusion.metrics();
        let sm = e.sequence_confusion.metrics();
        ctx.say(format!("{id} {arch}: F {:.3}", m.f_score));
        table.push(vec![
            format!(
                "{arch} (readout k {}, w {})",
                config.readout_neighbours, config.frame_window
            ),
            pct(m.precision_macro),
            pct(m.recall_macro),
            pct(m.f_score),
            pct(sm.accuracy),
            format!("{:.1}", e.train_seconds),
        ]);
        rows.push(SummaryRow {
            protocol: id.into(),
            measure: format!("F per decision / sequence accuracy, architecture {arch}"),
            chapter: "not reported".into(),
            ours: format!("{} / {}", pct(m.f_score), pct(sm.accuracy)),
            data: data.source.clone(),
        });
        metrics.push(
            json!({"architecture": arch, "per_decision": metrics_json(&m),
            "per_sequence": metrics_json(&sm), "config_toml": config.to_toml_string(),
            "readout": {"readout_neighbours": config.readout_neighbours,
                "frame_window": config.frame_window},
            "readout_grid": {"readout_neighbours": READOUT_NEIGHBOURS, "frame_window": FRAME_WINDOWS},
            "validation": selection.to_json(std::slice::from_ref(&preset))}),
        );
    }
    let (baselines, note, baseline_json) =
        crate::protocols::recognition_probes::baseline_rows(ctx, &data.classes, &train, &test)?;
    for b in baselines {
        let mut row = b;
        row.push(String::new());
        table.push(row);
    }
    text.push_str(
        "Preset layer parameters (not tuned), training on every 2nd frame at layer 1; only the readout \
         (k nearest top nodes, window of w frames; see below) is chosen, on the training subjects only. \
         The chapter reports no number on this data. The baselines (same features, same split) are \
         described in `recognition_probes.rs`.\n\n",
    );
    text.push_str(&markdown_table(
        &[
            "architecture",
            "precision",
            "recall",
            "F",
            "sequence accuracy",
            "train s",
        ],
        &table,
    ));
    let _ = writeln!(text, "\n{note}");
    let _ = writeln!(
        text,
        "\n## Readout choice (training subjects only)\n\n{readout_text}"
    );
    metrics.push(json!({"baselines": baseline_json}));
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows,
        files: vec![md],
        metrics: json!({"protocol": id, "data": data.source, "real_data": data.real,
            "seed": ctx.seed, "results": metrics}),
    })
}

/// `ui-prmd-recognition`: the 10 movements (correct and incorrect repetitions), subjects 1-7 train,
/// 8-10 test.
pub fn run_ui_prmd(ctx: &Context) -> Result<Outcome> {
    let data = match ctx.dataset_dir(datasets::DatasetId::UiPrmd) {
        Some(dir) => {
            let ds = datasets::ui_prmd::load(&dir)
                .with_context(|| format!("loading {}", dir.display()))?;
            let (classes, sequences) = prepare(&ds.sequences, Encoding::Joints, &|_| true)?;
            Data {
                notes: vec![format!(
                    "{} repetitions (correct and incorrect), {} movements.",
                    sequences.len(),
                    classes.len()
                )],
                classes,
                sequences,
                source: "UI-PRMD Kinect (real)".into(),
                real: true,
            }
        }
        None => synthetic(ctx, Layout::UiPrmd, 30.0, Encoding::Joints)?,
    };
    // The synthetic stand-in has fewer subjects than UI-PRMD's ten: its last subject tests.
    let last_subject = data.sequences.iter().map(|s| s.subject).max().unwrap_or(0);
    let (first_test, split) = if data.real {
        (
            8,
            "- Split: subjects 1-7 train, 8-10 test (cross-subject).\n\n".to_string(),
        )
    } else {
        (last_subject, format!("- Split: synthetic subjects below {last_subject} train, subject {last_subject} tests (cross-subject).\n\n"))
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
    let text =
        format!(
        "# {title}\n\n- Command: `{}`\n\nSkipped: no `{folder}/` folder under SOM_DATASETS{}.\n",
        ctx.command(id),
        if ctx.datasets.is_some() { "" } else { " (not set)" }
    );
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows: vec![SummaryRow {
            protocol: id.into(),
            measure: title.into(),
            chapter: "not reported".into(),
            ours: "skipped".into(),
            data: format!("no {folder}/ folder"),
        }],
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
        let (classes, sequences) = prepare(&subset, Encoding::Joints, &|_| true)?;
        let data = Data {
            classes,
            sequences,
            source: "MSR Action3D (real)".into(),
            real: true,
            notes: vec![format!("action set {name}")],
        };
        let sub_id = format!("{id}-{}", name.to_lowercase());
        let o = cross_subject(
            ctx,
            &sub_id,
            MSR_TITLE,
            data,
            &|s| s % 2 == 0,
            "- Split: odd subjects train, even subjects test.\n\n",
        )?;
        rows.extend(o.rows.into_iter().map(|mut r| {
            r.protocol = id.into();
            r.measure = format!("{name}: {}", r.measure);
            r
        }));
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
    let data = Data {
        classes,
        sequences,
        source: "UTKinect-Action3D (real)".into(),
        real: true,
        notes: vec![],
    };
    // The common cross-subject split (subjects 1-5 train) keeps the run short; see the module docs.
    cross_subject(
        ctx,
        id,
        UTK_TITLE,
        data,
        &|s| s > 5,
        "- Split: subjects 1-5 train, 6-10 test (the common cross-subject split).\n\n",
    )
}
