//! Names of single synthetic sequences: `<action>[-<mistake>]-s<subject>-r<repetition>`, so that one
//! sequence of the generator can be asked for (`bench-eval render --dataset synthetic`).

use super::{Action, Mistake, SynthConfig};
use crate::error::{FeatureError, Result};

/// The subjects of synthetic sequences (`s1`..`s4`) and their repetitions (`r1`..`r3`): the default
/// [`SynthConfig`].
fn synth_limits() -> (usize, usize) {
    let c = SynthConfig::default();
    (c.subjects, c.repetitions)
}

/// Every synthetic sequence id: `<action>[-<mistake>]-s<subject>-r<repetition>`, subjects and repetitions
/// from 1 (the generator's subject 0 is `s1`), e.g. `squat-s1-r1`, `squat-knees-in-s1-r1`, `walk-s4-r3`.
pub fn synthetic_ids() -> Vec<String> {
    let (subjects, repetitions) = synth_limits();
    let mut ids = Vec::new();
    for action in Action::ALL {
        let mut variants = vec![action.name().to_string()];
        variants.extend(
            action
                .mistakes()
                .iter()
                .map(|m| format!("{}-{}", action.name(), m.name())),
        );
        for variant in variants {
            for s in 1..=subjects {
                for r in 1..=repetitions {
                    ids.push(format!("{variant}-s{s}-r{r}"));
                }
            }
        }
    }
    ids
}

/// What synthetic ids look like, with the actions and mistakes, for error messages.
pub fn synthetic_hint() -> String {
    let (subjects, repetitions) = synth_limits();
    format!(
        "synthetic ids are <action>[-<mistake>]-s<1..{subjects}>-r<1..{repetitions}>, e.g. squat-s1-r1, \
         squat-knees-in-s1-r1, walk-s2-r3; actions: {}; mistakes: squat {}, shoulder-abduction {}",
        Action::ALL.map(Action::name).join(", "),
        Action::Squat.mistakes().iter().map(|m| m.name()).collect::<Vec<_>>().join(", "),
        Action::ShoulderAbduction
            .mistakes()
            .iter()
            .map(|m| m.name())
            .collect::<Vec<_>>()
            .join(", "),
    )
}

/// Parses a synthetic id into action, mistake, 0-based subject and 0-based repetition.
pub fn parse_synthetic_id(id: &str) -> Result<(Action, Option<Mistake>, usize, usize)> {
    let bad = || FeatureError::UnknownSyntheticId { id: id.to_string() };
    let (rest, rep) = id.rsplit_once("-r").ok_or_else(bad)?;
    let (name, subject) = rest.rsplit_once("-s").ok_or_else(bad)?;
    let subject: usize = subject.parse().map_err(|_| bad())?;
    let rep: usize = rep.parse().map_err(|_| bad())?;
    let (subjects, repetitions) = synth_limits();
    if !(1..=subjects).contains(&subject) || !(1..=repetitions).contains(&rep) {
        return Err(bad());
    }
    // Action names contain hyphens (sit-down): take the longest action name that the name starts with.
    let action = Action::ALL
        .into_iter()
        .filter(|a| name == a.name() || name.starts_with(&format!("{}-", a.name())))
        .max_by_key(|a| a.name().len())
        .ok_or_else(bad)?;
    let mistake = match name
        .strip_prefix(action.name())
        .and_then(|m| m.strip_prefix('-'))
    {
        None => None,
        Some(m) => {
            let mistake = Mistake::from_name(m).map_err(|_| bad())?;
            if !action.mistakes().contains(&mistake) {
                return Err(bad());
            }
            Some(mistake)
        }
    };
    Ok((action, mistake, subject - 1, rep - 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_synthetic_id_parses_back() {
        let ids = synthetic_ids();
        // 8 actions + 3 squat mistakes + 2 abduction mistakes = 13 variants, 4 subjects, 3 repetitions.
        assert_eq!(ids.len(), 13 * 4 * 3);
        for id in &ids {
            parse_synthetic_id(id).unwrap();
        }
        assert_eq!(
            parse_synthetic_id("squat-knees-in-s1-r1").unwrap(),
            (Action::Squat, Some(Mistake::KneesIn), 0, 0)
        );
        assert_eq!(
            parse_synthetic_id("sit-down-s4-r3").unwrap(),
            (Action::SitDown, None, 3, 2)
        );
    }
}
