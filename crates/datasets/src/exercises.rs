//! Exercise repetitions for motion assessment: every UI-PRMD repetition with its movement, person,
//! repetition number and correctness as typed fields ([`load_ui_prmd`]), or the seeded synthetic
//! substitute of squats and shoulder abductions that the assessment runs on when the real data is absent
//! ([`synthetic`]).

use std::path::Path;

use features::synth::{generate_sequence, Action, Mistake, SynthConfig};
use features::{Layout, SkeletonSequence};

use crate::LoadError;

/// One repetition of an exercise.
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

/// The repetitions of a data set, with what they are.
#[derive(Debug, Clone)]
pub struct ExerciseData {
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

/// Loads every UI-PRMD repetition below `dir` (the `ui-prmd` folder).
pub fn load_ui_prmd(dir: &Path) -> Result<ExerciseData, LoadError> {
    let ds = crate::ui_prmd::load(dir)?;
    let mut repetitions = Vec::with_capacity(ds.sequences.len());
    for s in ds.sequences {
        let movement = s.movement.ok_or_else(|| LoadError::Format {
            file: s.id.clone(),
            message: "the sequence has no movement number".into(),
        })?;
        let skeleton = SkeletonSequence::new(s.layout, s.positions, None).map_err(|e| {
            LoadError::Sequence {
                id: s.id.clone(),
                error: e,
            }
        })?;
        repetitions.push(Repetition {
            movement,
            subject: s.subject,
            repetition: s.repetition.unwrap_or(0),
            correct: s.correct.unwrap_or(true),
            skeleton,
        });
    }
    Ok(ExerciseData {
        repetitions,
        movements: crate::ui_prmd::MOVEMENTS
            .iter()
            .map(|m| m.to_string())
            .collect(),
        unit: "cm".into(),
        source: "UI-PRMD Kinect (real)".into(),
        real: true,
    })
}

/// The exercises of the synthetic substitute, movement 1 and 2.
pub const SYNTHETIC_ACTIONS: [Action; 2] = [Action::Squat, Action::ShoulderAbduction];

/// Synthetic substitute: squats and shoulder abductions, `subjects` people, 10 correct and 10 incorrect
/// repetitions each (the mistakes in turn, [`synthetic_mistake`]), UI-PRMD layout, 1 cm sensor noise.
pub fn synthetic(seed: u64, subjects: usize) -> Result<ExerciseData, LoadError> {
    let config = SynthConfig {
        layout: Layout::UiPrmd,
        seed,
        noise_std: 0.01,
        ..SynthConfig::default()
    };
    let generated = |subject: usize, action: Action, mistake: Option<Mistake>, r: usize| {
        generate_sequence(&config, subject, action, mistake, r).map_err(|e| LoadError::Sequence {
            id: format!("synthetic {} of person {}", action.name(), subject + 1),
            error: e,
        })
    };
    let mut repetitions = Vec::new();
    for (m, action) in SYNTHETIC_ACTIONS.into_iter().enumerate() {
        for subject in 0..subjects {
            for r in 0..10 {
                let ok = generated(subject, action, None, r)?;
                let Some(mistake) = synthetic_mistake(m as u32 + 1, r as u32 + 1) else {
                    return Err(LoadError::Format {
                        file: "synthetic exercises".into(),
                        message: format!("{} has no mistakes to simulate", action.name()),
                    });
                };
                let bad = generated(subject, action, Some(mistake), r)?;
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
    Ok(ExerciseData {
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

/// The mistake of the synthetic substitute's incorrect repetition `repetition` (from 1) of `movement`
/// (from 1): the exercise's mistakes in turn. None for another movement.
pub fn synthetic_mistake(movement: u32, repetition: u32) -> Option<Mistake> {
    let action = SYNTHETIC_ACTIONS.get((movement as usize).checked_sub(1)?)?;
    let mistakes: &[Mistake] = action.mistakes();
    let r = (repetition as usize).checked_sub(1)?;
    mistakes.get(r % mistakes.len().max(1)).copied()
}

/// The single-subject split of the assessment (the chapter's Section 4): of one person's repetitions of
/// one movement in repetition order, fold `fold` (0..3) tests the correct and incorrect repetitions whose
/// index mod 3 is `fold`, and the other correct ones train. Returns (train, test).
pub fn fold_split<'a>(
    correct: &[&'a Repetition],
    incorrect: &[&'a Repetition],
    fold: usize,
) -> (Vec<&'a Repetition>, Vec<&'a Repetition>) {
    let in_fold = |reps: &[&'a Repetition], keep: bool| -> Vec<&'a Repetition> {
        reps.iter()
            .enumerate()
            .filter(|(i, _)| (i % 3 == fold) == keep)
            .map(|(_, r)| *r)
            .collect()
    };
    let train = in_fold(correct, false);
    let mut test = in_fold(correct, true);
    test.extend(in_fold(incorrect, true));
    (train, test)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_synthetic_substitute_has_ten_correct_and_ten_incorrect_repetitions_per_person() {
        let data = synthetic(3, 2).unwrap();
        assert!(!data.real);
        assert_eq!(data.movements.len(), SYNTHETIC_ACTIONS.len());
        assert_eq!(data.repetitions.len(), 2 * 2 * 20);
        for m in 1..=2 {
            for s in 1..=2 {
                let of = |c: bool| {
                    data.repetitions
                        .iter()
                        .filter(|r| r.movement == m && r.subject == s && r.correct == c)
                        .count()
                };
                assert_eq!((of(true), of(false)), (10, 10));
            }
        }
        assert!(synthetic_mistake(3, 1).is_none() && synthetic_mistake(1, 0).is_none());
    }

    #[test]
    fn the_folds_test_every_repetition_once_and_never_train_on_a_tested_one() {
        let data = synthetic(3, 1).unwrap();
        let of = |c: bool| -> Vec<&Repetition> {
            data.repetitions
                .iter()
                .filter(|r| r.movement == 1 && r.correct == c)
                .collect()
        };
        let (correct, incorrect) = (of(true), of(false));
        let mut tested = 0;
        for fold in 0..3 {
            let (train, test) = fold_split(&correct, &incorrect, fold);
            assert!(train.iter().all(|r| r.correct));
            assert!(train
                .iter()
                .all(|t| !test.iter().any(|x| std::ptr::eq(*t, *x))));
            tested += test.len();
        }
        assert_eq!(tested, correct.len() + incorrect.len());
    }
}
