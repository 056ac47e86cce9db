//! The results file: written from a run's measured result (also from its JSON, by `report`).

use super::*;

/// The words of the results file (prose/ui-prmd-assessment.toml).
pub const PROSE: &str = include_str!("../prose/ui-prmd-assessment.toml");

pub(super) fn prose() -> Result<Prose> {
    Prose::parse(PROSE, "prose/ui-prmd-assessment.toml")
}

/// Writes the results file, plots and metrics of a run from its tested repetitions (also used by the
/// `assess_report` example to rewrite a report from a run's JSON).
#[allow(clippy::too_many_arguments)]
pub fn report(
    ctx: &Context,
    data: &ExerciseData,
    params: &AssessParams,
    movements: &[u32],
    single: &[Tested],
    with_enrolment: &[Tested],
    (single_seconds, multi_seconds): (f64, f64),
    picture_files: Vec<String>,
) -> Result<Outcome> {
    let prose = prose()?;
    let multi: Vec<Tested> = with_enrolment
        .iter()
        .filter(|t| t.enrolled == 0)
        .cloned()
        .collect();
    let (enrol_text, enrol_json, enrol_rows) = enrolment_table(with_enrolment, movements);
    let enrol_file = format!("{ID}-enrolment.png");
    enrolment_plot(&ctx.out_dir.join(&enrol_file), &enrol_rows, !data.real)?;
    let fixed = params.detection.threshold;
    let (single_text, single_json) = table(single, data, movements, fixed);
    let (multi_text, multi_json) = table(&multi, data, movements, fixed);
    let roc_file = format!("{ID}-roc.png");
    roc_plot(
        &ctx.out_dir.join(&roc_file),
        &[("single-subject", single), ("multi-subject", &multi)],
        !data.real,
    )?;
    let mut files = vec![
        format!("{ID}.md"),
        format!("{ID}.json"),
        roc_file.clone(),
        enrol_file.clone(),
    ];
    files.extend(picture_files.iter().cloned());

    let all_single: Vec<&Tested> = single.iter().collect();
    let all_multi: Vec<&Tested> = multi.iter().collect();
    let s1 = stats(&all_single, false, fixed);
    let s1b = stats(&all_single, true, fixed);
    let m1 = stats(&all_multi, false, fixed);
    let m1b = stats(&all_multi, true, fixed);
    let params_toml =
        toml::to_string(&params).unwrap_or_else(|e| format!("(not serialisable: {e})"));
    let (local_text, local_json) = localisation_table(&prose, single, data, movements)?;
    let note = |on: bool, name: &str| -> Result<String> {
        Ok(if on {
            prose.text(name, &[])?
        } else {
            String::new()
        })
    };
    let text = prose.report(&[
        ("title", TITLE.to_string()),
        ("synthetic", note(!data.real, "synthetic")?),
        ("cmd", ctx.command(ID)),
        ("seed", ctx.seed.to_string()),
        ("data", data.source.clone()),
        ("quick", note(ctx.quick && data.real, "quick")?),
        ("single_seconds", format!("{single_seconds:.0}")),
        ("single_tested", single.len().to_string()),
        ("multi_seconds", format!("{multi_seconds:.0}")),
        ("multi_tested", multi.len().to_string()),
        ("single_omega", summary_cells(&s1)),
        ("single_baseline", summary_cells(&s1b)),
        ("multi_omega", summary_cells(&m1)),
        ("multi_baseline", summary_cells(&m1b)),
        ("training", training_text(&prose, params)?),
        ("goals", shortfalls(&prose, &all_single, &m1, &enrol_rows)?),
        ("source", data.source.clone()),
        ("single_table", single_text),
        ("multi_table", multi_text),
        ("enrolment_table", enrol_text),
        ("enrolment_file", enrol_file),
        ("localisation", local_text),
        ("percentiles", sweep_table(single, &multi)),
        ("roc_file", roc_file),
        ("pictures", pictures_section(&prose, &picture_files)?),
        ("params", params_toml),
    ])?;
    crate::output::write_file(&ctx.out_dir.join(format!("{ID}.md")), &text)?;
    // The results folder gets the tables' numbers (small enough to commit); every tested repetition (some
    // 16,000 records on UI-PRMD, megabytes) goes only to `bench-eval run ui-prmd-assessment --json FILE`,
    // from which `cargo run --example assess_report` rewrites the report without training. The multi-subject
    // records are the enrolment records with k = 0, so they are not stored twice.
    let summary = json!({
        "protocol": ID,
        "seed": ctx.seed,
        "quick": ctx.quick,
        "data": data.source,
        "real": data.real,
        "params": params,
        "single_subject": {"rows": single_json},
        "multi_subject": {"rows": multi_json},
        "enrolment": {"rows": enrol_json},
        "localisation": local_json,
        "seconds": {"single": single_seconds, "multi": multi_seconds},
    });
    crate::output::write_file(
        &ctx.out_dir.join(format!("{ID}.json")),
        serde_json::to_string_pretty(&summary)?,
    )?;
    let mut metrics = summary;
    metrics["single_subject"]["tested"] = json!(single);
    metrics["enrolment"]["tested"] = json!(with_enrolment);
    let data_name = prose.text(
        if data.real {
            "data_real"
        } else {
            "data_synthetic"
        },
        &[],
    )?;
    let rows = prose.summary(&[
        ("single_tpr", fmt(s1.calibrated.tpr())),
        ("single_tnr", fmt(s1.calibrated.tnr())),
        ("single_ppv", fmt(s1.calibrated.ppv())),
        ("single_auc", fmt(s1.auc)),
        ("multi_tpr", fmt(m1.calibrated.tpr())),
        ("multi_tnr", fmt(m1.calibrated.tnr())),
        ("multi_ppv", fmt(m1.calibrated.ppv())),
        ("multi_auc", fmt(m1.auc)),
        ("data", data_name),
    ])?;
    Ok(Outcome {
        rows,
        files,
        metrics,
    })
}

/// The TNR at the largest global threshold that keeps TPR >= `tpr` on `which`'s raw scores (chosen on the
/// test scores: for comparing two scores, not a result).
pub(super) fn tnr_at_tpr(tested: &[&Tested], which: Which, tpr: f64) -> Option<f64> {
    let (sc, si): (Vec<f64>, Vec<f64>) = {
        let mut c = Vec::new();
        let mut i = Vec::new();
        for t in tested {
            let v = which.of(t).0;
            if t.correct {
                c.push(v);
            } else {
                i.push(v);
            }
        }
        (c, i)
    };
    roc_curve(&sc, &si)
        .iter()
        .filter(|p| p.true_positive_rate >= tpr)
        .map(|p| 1.0 - p.false_positive_rate)
        .fold(None, |best: Option<f64>, v| {
            Some(best.map_or(v, |b| b.max(v)))
        })
}

/// The summary table's cells of one setting and feedback: TPR, TNR, PPV and AUC.
fn summary_cells(s: &RowStats) -> String {
    [
        s.calibrated.tpr(),
        s.calibrated.tnr(),
        s.calibrated.ppv(),
        s.auc,
    ]
    .map(fmt)
    .join(" | ")
}

/// The pictures section with a line per file (an image for a PNG, a link otherwise); empty without
/// pictures.
fn pictures_section(prose: &Prose, picture_files: &[String]) -> Result<String> {
    if picture_files.is_empty() {
        return Ok(String::new());
    }
    let files: String = picture_files
        .iter()
        .map(|f| {
            if f.ends_with(".png") {
                format!("![{f}]({f})\n\n")
            } else {
                format!("- [{f}]({f})\n")
            }
        })
        .collect();
    prose.text("pictures", &[("files", files)])
}

/// "met." or "not met.".
fn met(prose: &Prose, met: bool) -> Result<String> {
    prose.text(if met { "met" } else { "not_met" }, &[])
}

/// The goals of issue 11, checked against this run's numbers, with what limits them (the lines on the
/// single-subject and the enrolment goal; the report goes on with what was tried).
pub(super) fn shortfalls(
    prose: &Prose,
    single: &[&Tested],
    multi: &RowStats,
    enrol: &[EnrolRow],
) -> Result<String> {
    Ok(single_subject_goal(prose, single)? + &enrolment_goal(prose, multi, enrol)?)
}

/// The single-subject goal: TPR and TNR >= 0.97 with f_Omega ahead of f_b.
fn single_subject_goal(prose: &Prose, single: &[&Tested]) -> Result<String> {
    let so = stats_of(single, Which::Omega, f64::INFINITY);
    let sb = stats_of(single, Which::Baseline, f64::INFINITY);
    let (tpr, tnr) = (
        so.calibrated.tpr().unwrap_or(0.0),
        so.calibrated.tnr().unwrap_or(0.0),
    );
    let (to, tb) = (
        tnr_at_tpr(single, Which::Omega, 0.97),
        tnr_at_tpr(single, Which::Baseline, 0.97),
    );
    let (d_auc, d_tnr) = (
        so.auc.unwrap_or(0.0) - sb.auc.unwrap_or(0.0),
        to.unwrap_or(0.0) - tb.unwrap_or(0.0),
    );
    let ahead = d_auc >= 0.005 && d_tnr >= 0.005;
    let standing = if ahead {
        prose.text("ahead", &[])?
    } else {
        prose.text(
            "not_ahead",
            &[
                ("d_auc", format!("{d_auc:+.3}")),
                ("d_tnr", format!("{d_tnr:+.3}")),
            ],
        )?
    };
    prose.text(
        "goal_single",
        &[
            ("met", met(prose, tpr >= 0.97 && tnr >= 0.97 && ahead)?),
            ("tpr", format!("{tpr:.2}")),
            ("tnr", format!("{tnr:.2}")),
            ("tpr_b", fmt(sb.calibrated.tpr())),
            ("tnr_b", fmt(sb.calibrated.tnr())),
            ("auc", fmt(so.auc)),
            ("auc_b", fmt(sb.auc)),
            ("auc_rel", fmt(so.auc_relative)),
            ("auc_rel_b", fmt(sb.auc_relative)),
            ("tnr97", fmt(to)),
            ("tnr97_b", fmt(tb)),
            ("standing", standing),
        ],
    )
}

/// The enrolment goal: k = 3 at TPR and TNR >= 0.90, mean over the movements.
fn enrolment_goal(prose: &Prose, multi: &RowStats, enrol: &[EnrolRow]) -> Result<String> {
    let Some(&(_, _, t3, n3, a3)) = enrol.iter().find(|r| r.0 == 3 && r.1 == "f_Omega") else {
        return prose.text("enrolment_not_run", &[]);
    };
    prose.text(
        "goal_enrolment",
        &[
            ("met", met(prose, t3 >= 0.9 && n3 >= 0.9)?),
            ("tpr", format!("{t3:.2}")),
            ("tnr", format!("{n3:.2}")),
            ("auc_rel", format!("{a3:.2}")),
            ("tpr_0", fmt(multi.calibrated.tpr())),
            ("tnr_0", fmt(multi.calibrated.tnr())),
        ],
    )
}

/// The method's line on training effort: the epochs and the convergence rule.
fn training_text(prose: &Prose, params: &AssessParams) -> Result<String> {
    let rule = match params.convergence {
        None => prose.text("training_every_epoch", &[])?,
        Some(t) => prose.text(
            "training_convergence",
            &[("percent", format!("{:.0}", t * 100.0))],
        )?,
    };
    prose.text(
        "training",
        &[
            ("layer1_epochs", params.layer1_epochs.to_string()),
            ("integration_epochs", params.integration_epochs.to_string()),
            ("rule", rule),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fragments that a quick synthetic run does not reach (real data, every epoch trained, no
    /// enrolment, the goals' other verdicts, no description found), filled as the code fills them.
    #[test]
    fn the_fragments_of_real_and_full_runs_fill_their_text() {
        let prose = prose().unwrap();
        let mut params = AssessParams::protocol(7, true);
        params.convergence = None;
        let line = training_text(&prose, &params).unwrap();
        assert!(
            line.ends_with("baseline network; every epoch is trained.\n"),
            "{line}"
        );
        let multi = stats_of(&[], Which::Omega, f64::INFINITY);
        assert_eq!(
            enrolment_goal(&prose, &multi, &[]).unwrap(),
            "- Enrolment: not run.\n"
        );
        let v = |names: &[&'static str]| -> Vec<(&'static str, String)> {
            names.iter().map(|n| (*n, "x".to_string())).collect()
        };
        for (name, values) in [
            ("quick", v(&[])),
            ("data_real", v(&[])),
            ("met", v(&[])),
            ("not_met", v(&[])),
            ("ahead", v(&[])),
            ("not_ahead", v(&["d_auc", "d_tnr"])),
            ("no_description_real", v(&[])),
            ("without_description", v(&["movements"])),
            ("pictures", v(&["files"])),
            (
                "on_arms",
                v(&[
                    "on_arms",
                    "localised",
                    "share",
                    "on_arms_scaled",
                    "share_scaled",
                ]),
            ),
            (
                "agreement",
                v(&["hits", "checked", "share", "hits_scaled", "share_scaled"]),
            ),
        ] {
            prose
                .text(name, &values)
                .unwrap_or_else(|e| panic!("{name}: {e:#}"));
        }
    }
}
