//! The localisation table: which body part the feedback blames, and where a documentation describes
//! the mistake, how often it is the described one.

use super::*;

/// What a documentation says the incorrect executions of a movement do wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Described {
    /// The joint groups ([`assess::localise::GROUPS`]) the description names.
    pub groups: &'static [&'static str],
    /// The description, in short.
    pub what: &'static str,
    /// Where it comes from.
    pub source: &'static str,
}

/// The synthetic substitute's mistakes, from the generator that makes them ([`features::synth`]).
pub fn described_synthetic(mistake: Mistake) -> Described {
    const SOURCE: &str =
        "features::synth (crates/features/src/synth/body.rs, the generator of the mistake)";
    match mistake {
        Mistake::KneesIn => Described {
            groups: &["left leg", "right leg"],
            what: "knees move inwards on the way down",
            source: SOURCE,
        },
        Mistake::TooShallow => Described {
            groups: &["left leg", "right leg", "head and trunk"],
            what: "45 % of the depth: less leg and trunk flexion",
            source: SOURCE,
        },
        Mistake::ForwardLean => Described {
            groups: &["head and trunk"],
            what: "trunk bends forward to 65 degrees instead of 35",
            source: SOURCE,
        },
        Mistake::TooLow => Described {
            groups: &["left arm"],
            what: "the (left) arm rises to 50 degrees only",
            source: SOURCE,
        },
        Mistake::TrunkLean => Described {
            groups: &["head and trunk"],
            what: "the trunk leans 12 degrees away from the arm",
            source: SOURCE,
        },
    }
}

/// The documented mistake of a tested incorrect repetition, if any (none for UI-PRMD: the sources this
/// project has describe none, see `no_description_real` in prose/ui-prmd-assessment.toml).
pub fn described(real: bool, movement: u32, repetition: u32) -> Option<Described> {
    if real {
        None
    } else {
        synthetic_mistake(movement, repetition).map(described_synthetic)
    }
}

/// The localisation table: for the single-subject incorrect repetitions flagged by f_Omega (calibrated
/// threshold), per movement, how often the localisation ranks each joint group first, the joint named most
/// often, and, where a documentation describes the mistake, how often the first group is a described one;
/// the notes under the table follow it.
pub(super) fn localisation_table(
    prose: &Prose,
    single: &[Tested],
    data: &ExerciseData,
    movements: &[u32],
) -> Result<(String, serde_json::Value)> {
    let mut rows = Vec::new();
    let mut json_rows = Vec::new();
    let mut without = Vec::new();
    let (mut all_hits, mut all_checked) = (0usize, 0usize);
    let mut all_hits_scaled = 0usize;
    for &m in movements {
        let name = data
            .movements
            .get((m as usize).wrapping_sub(1))
            .cloned()
            .unwrap_or_else(|| format!("m{m:02}"));
        let flagged: Vec<&Tested> = single
            .iter()
            .filter(|t| t.movement == m && !t.correct && t.score > t.threshold)
            .collect();
        let located: Vec<&Tested> = flagged
            .iter()
            .copied()
            .filter(|t| t.located.is_some())
            .collect();
        let count = |names: Vec<&str>| -> Vec<(String, usize)> {
            let mut c: Vec<(String, usize)> = Vec::new();
            for n in names {
                match c.iter_mut().find(|(k, _)| k == n) {
                    Some(e) => e.1 += 1,
                    None => c.push((n.to_string(), 1)),
                }
            }
            c.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
            c
        };
        let groups = count(
            located
                .iter()
                .filter_map(|t| t.located.as_deref())
                .collect(),
        );
        let joints = count(
            located
                .iter()
                .filter_map(|t| t.located_joint.as_deref())
                .collect(),
        );
        let groups_scaled = count(
            located
                .iter()
                .filter_map(|t| t.located_scaled.as_deref())
                .collect(),
        );
        let (mut hits, mut checked, mut hits_scaled) = (0usize, 0usize, 0usize);
        let mut descriptions: Vec<Described> = Vec::new();
        for t in &located {
            if let Some(d) = described(data.real, t.movement, t.repetition) {
                checked += 1;
                if t.located.as_deref().is_some_and(|g| d.groups.contains(&g)) {
                    hits += 1;
                }
                if t.located_scaled
                    .as_deref()
                    .is_some_and(|g| d.groups.contains(&g))
                {
                    hits_scaled += 1;
                }
                if !descriptions.contains(&d) {
                    descriptions.push(d);
                }
            }
        }
        if descriptions.is_empty() {
            without.push(name.clone());
        }
        all_hits += hits;
        all_hits_scaled += hits_scaled;
        all_checked += checked;
        let agree = (checked > 0).then(|| hits as f64 / checked as f64);
        let listed = |c: &[(String, usize)]| {
            if c.is_empty() {
                "-".to_string()
            } else {
                c.iter()
                    .map(|(k, n)| format!("{k} {n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        };
        let described_cell = if descriptions.is_empty() {
            "none found".to_string()
        } else {
            descriptions
                .iter()
                .map(|d| format!("{} ({})", d.what, d.groups.join(" / ")))
                .collect::<Vec<_>>()
                .join("; ")
        };
        let mut sources: Vec<&str> = descriptions.iter().map(|d| d.source).collect();
        sources.dedup();
        rows.push(vec![
            name.clone(),
            flagged.len().to_string(),
            located.len().to_string(),
            listed(&groups),
            listed(&groups_scaled),
            joints
                .first()
                .map_or("-".into(), |(j, n)| format!("{j} ({n})")),
            described_cell,
            match agree {
                Some(a) => format!("{hits} / {checked} = {a:.2}"),
                None => "-".into(),
            },
            match checked {
                0 => "-".into(),
                c => format!("{hits_scaled} / {c} = {:.2}", hits_scaled as f64 / c as f64),
            },
            if sources.is_empty() {
                "-".into()
            } else {
                sources.join("; ")
            },
        ]);
        json_rows.push(json!({
            "movement": name,
            "flagged_incorrect": flagged.len(),
            "localised": located.len(),
            "top_groups": groups,
            "top_groups_scaled": groups_scaled,
            "agree_scaled": hits_scaled,
            "top_joints": joints,
            "described": checked,
            "agree": hits,
            "agreement": agree,
        }));
    }
    let mut text = markdown_table(
        &[
            "movement",
            "flagged incorrect",
            "localised",
            "first group (count)",
            "first group, scaled (count)",
            "joint named most",
            "described mistake (groups)",
            "first group described",
            "scaled: first group described",
            "source of the description",
        ],
        &rows,
    );
    text.push_str(&on_arms_note(prose, single, movements)?);
    if all_checked > 0 {
        let share = |n: usize| format!("{:.2}", n as f64 / all_checked as f64);
        text.push_str(&prose.text(
            "agreement",
            &[
                ("hits", all_hits.to_string()),
                ("checked", all_checked.to_string()),
                ("share", share(all_hits)),
                ("hits_scaled", all_hits_scaled.to_string()),
                ("share_scaled", share(all_hits_scaled)),
            ],
        )?);
    }
    if data.real {
        text.push_str(&prose.text("no_description_real", &[])?);
    }
    if !without.is_empty() {
        text.push_str(&prose.text("without_description", &[("movements", without.join(", "))])?);
    }
    Ok((
        text,
        json!({"rows": json_rows, "agree": all_hits, "agree_scaled": all_hits_scaled, "described": all_checked,
            "without_description": without}),
    ))
}

/// The note on how often an arm is ranked first (the trunk's mistakes can be): plain and scaled, over the
/// flagged incorrect repetitions of every movement; empty when none is localised.
fn on_arms_note(prose: &Prose, single: &[Tested], movements: &[u32]) -> Result<String> {
    let flagged = || {
        single
            .iter()
            .filter(|t| movements.contains(&t.movement) && !t.correct && t.score > t.threshold)
    };
    let localised: Vec<&str> = flagged().filter_map(|t| t.located.as_deref()).collect();
    if localised.is_empty() {
        return Ok(String::new());
    }
    let on_arms = localised.iter().filter(|g| g.ends_with(" arm")).count();
    let on_arms_scaled = flagged()
        .filter(|t| t.located.is_some())
        .filter_map(|t| t.located_scaled.as_deref())
        .filter(|g| g.ends_with(" arm"))
        .count();
    let share = |n: usize| format!("{:.2}", n as f64 / localised.len() as f64);
    prose.text(
        "on_arms",
        &[
            ("on_arms", on_arms.to_string()),
            ("localised", localised.len().to_string()),
            ("share", share(on_arms)),
            ("on_arms_scaled", on_arms_scaled.to_string()),
            ("share_scaled", share(on_arms_scaled)),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocols::heartbeat::Progress;

    fn context() -> Context {
        Context {
            datasets: None,
            out_dir: std::env::temp_dir(),
            quick: true,
            seed: 7,
            verbose: false,
            progress: Progress::default(),
        }
    }

    #[test]
    fn synthetic_mistakes_follow_the_generator_and_real_data_has_no_description() {
        assert_eq!(synthetic_mistake(1, 1), Some(Mistake::KneesIn));
        assert_eq!(synthetic_mistake(1, 3), Some(Mistake::ForwardLean));
        assert_eq!(synthetic_mistake(1, 4), Some(Mistake::KneesIn));
        assert_eq!(synthetic_mistake(2, 2), Some(Mistake::TrunkLean));
        assert_eq!(synthetic_mistake(3, 1), None);
        assert_eq!(synthetic_mistake(0, 1), None);
        assert_eq!(synthetic_mistake(1, 0), None);
        for m in 1..=10 {
            assert_eq!(described(true, m, 1), None);
        }
        let groups: Vec<&str> = assess::localise::GROUPS.iter().map(|(g, _)| *g).collect();
        for mistake in [
            Mistake::KneesIn,
            Mistake::TooShallow,
            Mistake::ForwardLean,
            Mistake::TooLow,
            Mistake::TrunkLean,
        ] {
            let d = described_synthetic(mistake);
            assert!(d.groups.iter().all(|g| groups.contains(g)), "{d:?}");
        }
    }

    #[test]
    fn the_table_counts_flagged_incorrect_repetitions_and_their_agreement() {
        let data = synthetic_data(7, 1).expect("synthetic data");
        let row = |repetition: u32, correct: bool, score: f64, group: Option<&str>| Tested {
            movement: 2,
            subject: 1,
            repetition,
            correct,
            enrolled: 0,
            score,
            score_baseline: score,
            threshold: 1.0,
            threshold_baseline: 1.0,
            peak: (0.0, 0.0),
            peak_baseline: (0.0, 0.0),
            sweep: Vec::new(),
            sweep_baseline: Vec::new(),
            located: group.map(str::to_string),
            located_joint: group.map(|_| "left_hand".to_string()),
            located_scaled: Some("head and trunk".to_string()),
        };
        let tested = vec![
            // Too low (odd repetitions): the left arm is described.
            row(1, false, 2.0, Some("left arm")),
            row(3, false, 2.0, Some("right leg")),
            // Trunk lean: head and trunk.
            row(2, false, 2.0, Some("head and trunk")),
            // Not flagged, correct, or not localised: not counted as agreeing or not.
            row(4, false, 0.5, Some("left arm")),
            row(5, true, 2.0, Some("left arm")),
            row(7, false, 2.0, None),
        ];
        let (text, json) = localisation_table(&prose().unwrap(), &tested, &data, &[1, 2]).unwrap();
        assert_eq!(json["agree"], 2, "{json}");
        assert_eq!(json["described"], 3, "{json}");
        // Scaled, every row says head and trunk: only the trunk lean agrees.
        assert_eq!(json["agree_scaled"], 1, "{json}");
        let m2 = &json["rows"][1];
        assert_eq!(m2["flagged_incorrect"], 4);
        assert_eq!(m2["localised"], 3);
        assert!(text.contains("2 / 3 = 0.67"), "{text}");
        assert!(
            text.contains("an arm is ranked first for 1 of 3 localised repetitions (0.33)"),
            "{text}"
        );
        // Movement 1 has no flagged repetitions, so no description was checked for it.
        assert!(
            text.contains("Movements without a description: squat (synthetic)."),
            "{text}"
        );
        let real = ExerciseData { real: true, ..data };
        let (text, json) = localisation_table(&prose().unwrap(), &tested, &real, &[2]).unwrap();
        assert_eq!(json["described"], 0);
        assert!(text.contains("No description of what UI-PRMD"), "{text}");
    }

    /// The whole path on the protocol's default data (synthetic, without SOM_DATASETS): single-subject
    /// models of the shoulder abduction, person 1, with the quick parameters. The arm that stays too low
    /// must be blamed on the left arm; every flagged repetition counts in the table. (The leaning trunk is
    /// blamed on the raised arm, whose hand moves most when the trunk leans: not asserted.)
    #[test]
    fn on_the_default_data_a_too_low_arm_is_blamed_on_that_arm() {
        let ctx = context();
        let data = synthetic_data(ctx.seed, 1).expect("synthetic data");
        let params = AssessParams::protocol(ctx.seed, true);
        let single = single_subject(&data, &[2], Some(&[1]), &params, &ctx).expect("runs");
        let too_low: Vec<&Tested> = single
            .iter()
            .filter(|t| !t.correct && t.score > t.threshold)
            .filter(|t| synthetic_mistake(t.movement, t.repetition) == Some(Mistake::TooLow))
            .collect();
        let on_arm = too_low
            .iter()
            .filter(|t| t.located.as_deref() == Some("left arm"))
            .count();
        assert!(
            too_low.len() >= 4,
            "{} too-low repetitions flagged",
            too_low.len()
        );
        assert!(on_arm + 1 >= too_low.len(), "{on_arm} of {}", too_low.len());
        let (text, json) = localisation_table(&prose().unwrap(), &single, &data, &[2]).unwrap();
        let flagged = single
            .iter()
            .filter(|t| !t.correct && t.score > t.threshold && t.located.is_some())
            .count() as u64;
        assert_eq!(json["described"].as_u64(), Some(flagged), "{text}");
        assert!(
            json["agree"].as_u64().unwrap_or(0) >= on_arm as u64,
            "{text}"
        );
    }
}
