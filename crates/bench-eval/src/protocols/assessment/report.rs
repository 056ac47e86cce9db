//! The results file: written from a run's measured result (also from its JSON, by `report`).

use super::*;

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
    let (data, movements) = (data, movements);
    let multi: Vec<Tested> = with_enrolment
        .iter()
        .filter(|t| t.enrolled == 0)
        .cloned()
        .collect();
    let (enrol_text, enrol_json, enrol_rows) = enrolment_table(with_enrolment, movements);
    let enrol_file = format!("{ID}-enrolment.png");
    enrolment_plot(&ctx.out_dir.join(&enrol_file), &enrol_rows, !data.real)?;
    let fixed = params.detection.threshold;
    let (single_text, single_json) = table(
        "Single-subject (3-fold cross-validation over each person's correct repetitions)",
        single,
        data,
        movements,
        &CHAPTER_SINGLE,
        fixed,
    );
    let (multi_text, multi_json) = table(
        "Multi-subject (train on the other people's correct repetitions)",
        &multi,
        data,
        movements,
        &CHAPTER_MULTI,
        fixed,
    );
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
    let mut text = format!(
        "# {TITLE}{}\n\n- Command: `{}`\n- Seed: {}\n- Data: {}{}\n- Time: single-subject {:.0} s ({} repetitions tested), multi-subject {:.0} s ({} tested), release build.\n\n",
        if data.real { "" } else { " (on SYNTHETIC data)" },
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
    text.push_str(&training_text(params));
    text.push_str(&shortfalls(&all_single, &m1, &enrol_rows));
    text.push_str("\n## Tables\n\n");
    text.push_str(&single_text);
    text.push('\n');
    text.push_str(&multi_text);
    text.push_str(&format!(
        "\n### Enrolment (a new person: the multi-subject model plus k of their correct repetitions)\n\n\
         Per person and movement, the model trained on the other nine people enrols the person's first k correct \
         repetitions (their observed poses join the learned trajectories; the threshold becomes the factor \
         calibrated for k by simulated enrolment of held-out *training* people, times the person's own level, \
         the mean leave-one-out score of the k enrolled repetitions) and tests the person's other 10 - k correct \
         repetitions and all 10 incorrect ones. k = 0 is the multi-subject setting above. Goal: k = 3 at TPR \
         and TNR >= 0.90 (mean over the movements).\n\n{enrol_text}\n![enrolment]({enrol_file})\n"
    ));
    let (local_text, local_json) = localisation_table(single, data, movements);
    text.push('\n');
    text.push_str(&local_text);
    text.push_str("\n## Calibration percentile\n\nThe calibrated threshold at other percentiles of the same held-out correct \
        *training* scores (each model's own; 100 is the correct-only rule, which the main rows use only where no \
        cut separates correct from incorrect training repetitions). Still chosen without any test repetition.\n\n");
    text.push_str(&sweep_table(single, &multi));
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

/// The goals of issue 11, checked against this run's numbers, with what limits them and what was tried.
pub(super) fn shortfalls(single: &[&Tested], multi: &RowStats, enrol: &[EnrolRow]) -> String {
    let mut text = String::from("\n## Goals\n\n");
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
        "ahead of f_b".to_string()
    } else {
        format!("not ahead of f_b (differences {d_auc:+.3} in AUC, {d_tnr:+.3} in TNR at TPR 0.97)")
    };
    text.push_str(&format!(
        "- Single-subject (goal TPR and TNR >= 0.97, f_Omega ahead of f_b): {} TPR {tpr:.2}, TNR {tnr:.2} \
         (f_b {} / {}); AUC f_Omega {} against f_b {} (relative to each model's threshold {} against {}); TNR at \
         TPR 0.97 over one global threshold {} against {}. f_Omega is {standing}. The threshold is the cut \
         between held-out correct and held-out incorrect *training* scores of the person; the rule before it, \
         the largest held-out correct score, gave TPR 0.97 and TNR 0.90 (f_b 0.97 / 0.91) on this data and \
         seed (commit 6dfa99c): with 6-7 held-out correct repetitions, about one correct test repetition in \
         8 scores above their largest. What limits the cut: it is placed on 6-7 correct and 6-7 incorrect \
         scores of one person, so where a movement's incorrect executions are close to the correct ones \
         (inline lunge, shoulder extension: the lowest oracle TNR) it misses both ways. The trajectory score \
         compares poses only (motion is speed-dependent), so f_Omega's motion stream enters only through the \
         trajectory G^I learned; its trajectories and the baseline network's are almost the same path, hence \
         the near tie.\n",
        if tpr >= 0.97 && tnr >= 0.97 && ahead { "met." } else { "not met." },
        fmt(sb.calibrated.tpr()),
        fmt(sb.calibrated.tnr()),
        fmt(so.auc),
        fmt(sb.auc),
        fmt(so.auc_relative),
        fmt(sb.auc_relative),
        fmt(to),
        fmt(tb),
    ));
    let at3 = enrol.iter().find(|r| r.0 == 3 && r.1 == "f_Omega");
    match at3 {
        Some(&(_, _, t3, n3, a3)) => text.push_str(&format!(
            "- Enrolment (goal k = 3 at TPR and TNR >= 0.90, mean over the movements): {} TPR {t3:.2}, TNR {n3:.2} \
             (relative AUC {a3:.2}). Without enrolment (k = 0, the multi-subject setting) TPR {}, TNR {} at the \
             threshold calibrated on held-out people: between people the correct executions differ as much as \
             a mistake does. The enrolled person's own repetitions as references, and a threshold relative to \
             their own level, recover most of the ranking (relative AUC {a3:.2} at k = 3). The factor is the \
             cut between the correct and the incorrect score / level ratios of every simulated enrolment of the \
             held-out training people; the rule before it, the largest correct ratio, gave TPR 0.77 and TNR \
             0.96 at k = 3 (commit 6dfa99c): set by the least consistent training person, it kept TNR above \
             the goal and TPR paid for it. What limits the cut: one factor for every person, while how far a \
             person's mistakes lie above their own level differs between people.\n",
            if t3 >= 0.9 && n3 >= 0.9 { "met." } else { "not met." },
            fmt(multi.calibrated.tpr()),
            fmt(multi.calibrated.tnr()),
        )),
        None => text.push_str("- Enrolment: not run.\n"),
    }
    text.push_str(
        "- Tried on the single-subject folds of this data (harness `crates/assess/examples/assess_explore.rs`, \
         all 2,000 repetitions, seed 7; calibrated threshold = largest held-out score): peak windowed f over 8 \
         frames (TPR 0.90 / TNR 0.90, AUC 0.95, relative AUC 0.94), over 24 frames (0.95 / 0.91, 0.96, 0.97; \
         kept for the per-frame rule), mean f over the repetition (0.93 / 0.91, 0.92, 0.96), 90th percentile of f \
         (0.84 / 0.90), fraction of frames above the 95th percentile of training frames (0.89 / 0.92, 0.95), \
         DTW to the G^I trajectories on pose and motion (0.96 / 0.90, 0.94, 0.97), the same with the motion \
         time-normalised by the length ratio (0.96 / 0.90), DTW on the pose half (0.97 / 0.90, 0.96, 0.98; kept), \
         DTW to the raw training repetitions instead of the learned trajectories (0.96 / 0.90, 0.93, 0.97). \
         Torso-length scaling: no change on one person (DTW pose 0.97 / 0.90, AUC 0.96, relative 0.98; peak \
         f 0.88 / 0.90), not kept. Threshold rules on the same held-out scores: max x 1.1 (0.97 / 0.95), max x 1.2 \
         (0.95 / 0.965), mean + 2 sd (0.97 / 0.93), max x (max / second largest) (0.93 / 0.94), log-normal \
         mean + 2 sd (0.96 / 0.94): each trades one rate for the other; the margin stays 1 (fixed before these \
         runs) rather than be picked on test results.\n",
    );
    text
}

/// The method's line on training effort: the epochs and the convergence rule.
fn training_text(params: &AssessParams) -> String {
    let rule = match params.convergence {
        None => "every epoch is trained".to_string(),
        Some(t) => format!(
            "a network stops earlier when an epoch lowers its online quantization error (the mean distance \
             to its BMU before each update, on the training rows) by less than {:.0} % of the previous \
             epoch's (`AssessParams::convergence`, a rule on the training data, fixed before it was \
             measured; on movement 1 it took the protocol's CPU time from 179 s to 129 s, one thread, with \
             every TPR and TNR within 0.02: `examples/assess_cost.rs` with CONV=none and CONV=0.01)",
            t * 100.0
        ),
    };
    format!(
        "- Training: at most {} epochs for G^P and G^M and {} for G^I and the baseline network; {rule}.\n",
        params.layer1_epochs, params.integration_epochs
    )
}

pub(super) const METHOD: &str = "## Method\n\n\
- Architecture (crate `assess`): GWR G^P on 39-value hip-relative poses of the 13 common joints, GWR G^M on \
their frame-to-frame differences, Gamma-GWR G^I (K = 1, the chapter's context rule, so c_j learns the Omega \
that preceded w_j) on Omega_t = [w_P, 0.5 w_M], trained on correct repetitions only. Each stream is centred and \
divided by its total standard deviation on the training data (stored in the model). Baseline f_b: a Gamma-GWR \
on the pose BMU weights alone.\n\
- Feedback f(t) = ||x_t - p(Omega_{t-1})|| with p from Eq. 12. x_t is the observed normalised pose and motion \
(not the BMU weights): with layer 1 trained on correct poses only, the BMU of a wrong pose is a correct \
prototype, which hides the mistake (`FeedbackInput::BmuWeights` keeps the literal rule). Per frame, a mistake \
is f above the threshold for 24 consecutive frames (0.8 s; the chapter's 100 frames are longer than most \
UI-PRMD repetitions, 28-179 frames); the \"peak f\" rows score a repetition by its peak windowed f.\n\
- Repetition score (the main rows, `RepetitionScore::Trajectory`): a time-normalised comparison with the learned \
trajectories. For every training repetition the model stores the path G^I learned along it (the pose half of \
its G^I BMU weights, frame by frame; for f_b the baseline network's BMU weights). A repetition's observed \
normalised poses are aligned to each stored path by dynamic time warping, and its score is the smallest mean \
distance along the warping path: the same path through pose space at any speed gives the same score.\n\
- Thresholds: calibrated on *training* repetitions only. The training repetitions are split into 3 inner \
folds (by person in the multi-subject case); models trained on two folds score the third fold's correct \
repetitions and the incorrect training repetitions of the same fold (single-subject: the person's incorrect \
repetitions of the two other outer folds, never a tested one; multi-subject: the other people's incorrect \
repetitions). The threshold is the cut that best separates the held-out correct from the held-out incorrect \
scores (the largest TPR + TNR over the cuts, ties to the widest gap on a log scale, at the gap's geometric \
midpoint: `assess::separating_threshold`, `AssessmentModel::fit_with`); the networks never learn an incorrect \
repetition. Without incorrect training repetitions, or where no cut separates, the threshold is the largest \
held-out correct score (margin 1), the only rule of the runs before this one. The fixed f_T = 0.7 is a \
threshold on f, reported for the peak f rows. The \"oracle\" column is the best TNR any global threshold \
reaches at TPR >= 0.95 on the test scores, an upper bound for comparison only.\n\
- Enrolment (`AssessmentModel::enrol`, `bench-eval assess-train --enrol FILE...`): the new person's k correct \
repetitions join the stored paths as their observed normalised poses; the networks and the normalisation are \
not changed. The person's threshold is a factor times their own level (the mean leave-one-out score of the k \
enrolled repetitions; for k = 1 its score against the learned paths). The factor for each k = 1..5 is \
calibrated in the same by-person inner folds: each held-out training person's first k correct repetitions are \
enrolled, their other correct repetitions and their incorrect ones are scored, each divided by the level, and \
the factor is the cut that best separates the two sets of ratios (without incorrect repetitions: the largest \
correct ratio). The model file records whom it was enrolled for.\n";
