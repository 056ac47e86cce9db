//! The tables, plots and pictures of the results file.

use super::*;

/// One point of the enrolment plot: (k, f label, mean TPR, mean TNR, relative AUC).
pub(super) type EnrolRow = (usize, &'static str, f64, f64, f64);

/// The enrolment table: per k, TPR and TNR averaged over the movements (the goal's measure), pooled counts,
/// AUC of the raw score and of score / the person's threshold, for f_Omega and f_b. Also the rows for the
/// plot: (k, label, mean TPR, mean TNR, relative AUC).
pub(super) fn enrolment_table(
    multi: &[Tested],
    movements: &[u32],
) -> (String, serde_json::Value, Vec<EnrolRow>) {
    let mut rows = Vec::new();
    let mut json_rows = Vec::new();
    let mut plot = Vec::new();
    for k in ENROL_KS {
        let at_k: Vec<&Tested> = multi.iter().filter(|t| t.enrolled == k).collect();
        if at_k.is_empty() {
            continue;
        }
        for (which, label) in [(Which::Baseline, "f_b"), (Which::Omega, "f_Omega")] {
            let pooled = stats_of(&at_k, which, f64::INFINITY);
            let (mut tprs, mut tnrs) = (Vec::new(), Vec::new());
            for &m in movements {
                let of_m: Vec<&Tested> = at_k.iter().copied().filter(|t| t.movement == m).collect();
                let s = stats_of(&of_m, which, f64::INFINITY);
                tprs.extend(s.calibrated.tpr());
                tnrs.extend(s.calibrated.tnr());
            }
            let mean = |v: &[f64]| {
                if v.is_empty() {
                    None
                } else {
                    Some(v.iter().sum::<f64>() / v.len() as f64)
                }
            };
            let (mtpr, mtnr) = (mean(&tprs), mean(&tnrs));
            let c = &pooled.calibrated;
            rows.push(vec![
                k.to_string(),
                label.to_string(),
                fmt(mtpr),
                fmt(mtnr),
                c.tp.to_string(),
                c.fn_.to_string(),
                c.tn.to_string(),
                c.fp.to_string(),
                fmt(c.tpr()),
                fmt(c.tnr()),
                fmt(pooled.auc),
                fmt(pooled.auc_relative),
            ]);
            json_rows.push(json!({"k": k, "feedback": label, "mean_tpr": mtpr, "mean_tnr": mtnr, "stats": pooled}));
            plot.push((
                k,
                label,
                mtpr.unwrap_or(f64::NAN),
                mtnr.unwrap_or(f64::NAN),
                pooled.auc_relative.unwrap_or(f64::NAN),
            ));
        }
    }
    let text = markdown_table(
        &[
            "k",
            "f",
            "TPR (mean of movements)",
            "TNR (mean of movements)",
            "TP",
            "FN",
            "TN",
            "FP",
            "TPR (pooled)",
            "TNR (pooled)",
            "AUC",
            "AUC (rel.)",
        ],
        &rows,
    );
    (text, json!(json_rows), plot)
}

/// The last touches of the enrolment and ROC charts: a thin grey reference line (the goal, the diagonal)
/// and the legend in the lower right.
fn reference_and_legend<'a>(
    chart: &mut ChartContext<
        'a,
        BitMapBackend<'a>,
        plotters::coord::cartesian::Cartesian2d<
            plotters::coord::types::RangedCoordf64,
            plotters::coord::types::RangedCoordf64,
        >,
    >,
    line: [(f64, f64); 2],
    colour: RGBColor,
    font_size: u32,
) -> Result<()> {
    chart
        .draw_series(LineSeries::new(line, colour.stroke_width(1)))
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font((FONT_FAMILY, font_size))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(())
}

pub(super) fn enrolment_plot(path: &Path, rows: &[EnrolRow], synthetic: bool) -> Result<()> {
    ensure_font();
    let mut buffer = crate::output::rgb_buffer(700, 450);
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (700, 450)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
        let root = crate::plot::below_mark(root, synthetic)?;
        let kmax = rows.iter().map(|r| r.0).max().unwrap_or(5).max(1) as f64;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Enrolment: k correct repetitions of the new person",
                (FONT_FAMILY, 20),
            )
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.2..kmax + 0.2, 0.0..1.02)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .x_desc("k (enrolled correct repetitions)")
            .y_desc("rate")
            .label_style((FONT_FAMILY, 14))
            .draw()
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let series: [(&str, usize, RGBColor); 6] = [
            ("f_Omega", 0, RGBColor(200, 30, 30)),
            ("f_Omega", 1, RGBColor(30, 30, 200)),
            ("f_Omega", 2, RGBColor(30, 150, 30)),
            ("f_b", 0, RGBColor(240, 150, 150)),
            ("f_b", 1, RGBColor(150, 150, 240)),
            ("f_b", 2, RGBColor(150, 210, 150)),
        ];
        for (label, measure, colour) in series {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.1 == label)
                .map(|r| (r.0 as f64, [r.2, r.3, r.4][measure]))
                .filter(|p| p.1.is_finite())
                .collect();
            let name = format!("{label} {}", ["TPR", "TNR", "AUC (rel.)"][measure]);
            chart
                .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
                .map_err(|e| anyhow::anyhow!("{e}"))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        reference_and_legend(
            &mut chart,
            [(-0.2, 0.9), (kmax + 0.2, 0.9)],
            RGBColor(160, 160, 160),
            13,
        )?;
        root.present()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    }
    crate::output::write_png(path, 700, 450, buffer)
}

pub(super) fn stats_of(tested: &[&Tested], which: Which, fixed_threshold: f64) -> RowStats {
    let mut calibrated = Confusion::default();
    let mut fixed = Confusion::default();
    let (mut sc, mut si, mut rc, mut ri) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for t in tested {
        let (score, threshold) = which.of(t);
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

pub(super) fn fmt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.2}"))
}

pub(super) fn confusion_cells(c: &Confusion) -> Vec<String> {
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

/// Our table of a setting (the chapter's is the results file's text): per movement and over all, each
/// feedback's counts and rates at the calibrated threshold, AUCs, the fixed f_T's rates (peak f rows) and
/// the oracle TNR.
pub(super) fn table(
    tested: &[Tested],
    data: &ExerciseData,
    movements: &[u32],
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
        for (which, label) in Which::ALL {
            let s = stats_of(items, which, fixed_threshold);
            let mut row = vec![name.clone(), label.to_string()];
            row.extend(confusion_cells(&s.calibrated));
            row.push(fmt(s.auc));
            row.push(fmt(s.auc_relative));
            // The fixed f_T is a threshold on f: it applies to the peak windowed rows only.
            let peak_row = matches!(which, Which::OmegaPeak | Which::BaselinePeak)
                || items.first().is_some_and(|t| t.peak.0 == t.score);
            for v in [s.fixed.tpr(), s.fixed.tnr(), s.fixed.ppv()] {
                row.push(if peak_row { fmt(v) } else { "-".into() });
            }
            row.push(fmt(s.oracle_tnr_at_tpr95));
            rows.push(row);
            json_rows.push(json!({"movement": name, "feedback": label, "stats": s}));
        }
    }
    (
        markdown_table(&header, &rows),
        serde_json::Value::Array(json_rows),
    )
}

pub(super) fn sweep_table(single: &[Tested], multi: &[Tested]) -> String {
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
                    format!("{:.0} x {}", q.0, q.1),
                    label.to_string(),
                    fmt(c.tpr()),
                    fmt(c.tnr()),
                    fmt(c.ppv()),
                ]);
            }
        }
    }
    markdown_table(
        &["setting", "percentile x margin", "f", "TPR", "TNR", "PPV"],
        &rows,
    )
}

pub(super) fn roc_plot(path: &Path, panels: &[(&str, &[Tested])], synthetic: bool) -> Result<()> {
    ensure_font();
    let mut buffer = crate::output::rgb_buffer(1000, 500);
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (1000, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
        let root = crate::plot::below_mark(root, synthetic)?;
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
            reference_and_legend(
                &mut chart,
                [(0.0, 0.0), (1.0, 1.0)],
                RGBColor(180, 180, 180),
                14,
            )?;
        }
        root.present()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    }
    crate::output::write_png(path, 1000, 500, buffer)
}
