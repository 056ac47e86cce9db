//! Prints the scores (peak windowed f_Omega and f_b) of held-out correct and incorrect synthetic squats for a
//! few settings: a quick look at what separates. `cargo run --release -p assess --example synth_scores`.

use assess::{auc, AssessParams, AssessmentModel, FeedbackInput};
use features::synth::{generate_sequence, Action, Mistake, SynthConfig};
use features::{Layout, SkeletonSequence};

fn squat(subject: usize, mistake: Option<Mistake>, repetition: usize) -> SkeletonSequence {
    let config = SynthConfig {
        layout: Layout::UiPrmd,
        ..SynthConfig::default()
    };
    generate_sequence(&config, subject, Action::Squat, mistake, repetition)
        .expect("synthetic squat")
        .skeleton
}

fn main() -> Result<(), assess::AssessError> {
    for (input, motion_weight) in [
        (FeedbackInput::Observed, 1.0),
        (FeedbackInput::Observed, 0.5),
        (FeedbackInput::Observed, 0.25),
        (FeedbackInput::BmuWeights, 1.0),
        (FeedbackInput::BmuWeights, 0.5),
    ] {
        let p = AssessParams {
            feedback_input: input,
            motion_weight,
            ..AssessParams::default()
        };
        let mut areas = Vec::new();
        let mut areas_b = Vec::new();
        for subject in 0..3 {
            let train: Vec<_> = (0..7).map(|r| squat(subject, None, r)).collect();
            let model = AssessmentModel::fit(&p, &train, "m")?;
            let score = |m: Option<Mistake>, r: usize| model.assess(&squat(subject, m, r));
            let mut correct = Vec::new();
            let mut correct_b = Vec::new();
            for r in 7..10 {
                let a = score(None, r)?;
                correct.push(a.score);
                correct_b.push(a.score_baseline);
            }
            for mistake in [Mistake::KneesIn, Mistake::TooShallow, Mistake::ForwardLean] {
                let mut wrong = Vec::new();
                let mut wrong_b = Vec::new();
                for r in 0..3 {
                    let a = score(Some(mistake), r)?;
                    wrong.push(a.score);
                    wrong_b.push(a.score_baseline);
                }
                areas.push(auc(&correct, &wrong).unwrap_or(f64::NAN));
                areas_b.push(auc(&correct_b, &wrong_b).unwrap_or(f64::NAN));
                if subject == 0 {
                    println!(
                        "  {mistake:?}: correct {correct:.3?} wrong {wrong:.3?} | base correct {correct_b:.3?} wrong {wrong_b:.3?}"
                    );
                }
            }
            if subject == 0 {
                println!(
                    "  nodes {:?} thresholds {:.3?} / {:.3?}",
                    model.node_counts(),
                    model.thresholds().calibrated,
                    model.thresholds().calibrated_baseline
                );
            }
        }
        println!(
            "{input:?} motion_weight {motion_weight}: AUC f_Omega {:.3?} f_b {:.3?}",
            areas, areas_b
        );
    }
    Ok(())
}
