//! Synthetic motion: seeded skeleton sequences of everyday actions and of exercises done right or with named
//! mistakes, in any [`Layout`]. The embedded default data when no dataset is found, and the test fixture.
//!
//! **Results measured on these sequences are synthetic results**; callers must say so wherever they report
//! them.
//!
//! # Model
//! A 26-point body (pelvis, spine, neck, head, shoulders, elbows, wrists, hands, hand tips, thumbs, hips,
//! knees, ankles, toes) is posed by forward kinematics from segment directions that are functions of a phase
//! (time over the sequence's duration); each layout's joints are read off it (see [`Layout`]; the layouts'
//! extra joints such as feet, collars and hand tips are placed where the sensor would put them). A segment's
//! direction is given by a flexion angle `f` (forwards, about the body's left-right axis) and an abduction angle
//! `a` (sideways, away from the body's midline): `d = (side * sin a, -cos a cos f, cos a sin f)` in the body's
//! heading frame (x to the person's left, y up, z forwards), so `f = a = 0` hangs straight down.
//! The trunk tilts by a flexion and a sideways lean. The pelvis height follows from the lowest ankle standing
//! at ankle height (8 cm times the body scale) above the floor `y = 0`; in every action but walking the feet
//! stay planted (the pelvis moves back as the person sits or squats).
//!
//! # World frame and units
//! Metres, y up, floor at `y = 0`, the person around the origin facing +z (the sensor is on the +z side), +x
//! the person's left. Walking goes along +x with the person facing +x (so that the gait shows in the front view
//! and in silhouettes), centred on `x = 0`.
//!
//! # Variation
//! Per subject: overall scale in `[0.88, 1.12]`, each segment length a further factor in `[0.95, 1.05]`, speed in
//! `[0.8, 1.25]` and movement amplitude in `[0.9, 1.1]`. Per repetition: speed and amplitude within 7 % and 5 %,
//! a position offset of up to 20 cm, a heading within 8 degrees (not for walking) and the gait phase. Then
//! Gaussian sensor noise of `noise_std` metres on every coordinate, and, when `dropout > 0`, joints lost at
//! random (confidence 0, position (0, 0, 0) as Kinect reports them).
//!
//! Every sequence has its own random stream derived from the seed, the subject, the action, the mistake and
//! the repetition, so the data of one sequence does not change when others are added or removed.
//!
//! # Names
//! One sequence of the default [`SynthConfig`] is named `<action>[-<mistake>]-s<subject>-r<repetition>`
//! ([`synthetic_ids`], [`parse_synthetic_id`]), e.g. `squat-knees-in-s1-r1`.

use std::f64::consts::PI;

use ndarray::{Array2, Array3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};
use crate::layout::Layout;
use crate::silhouette::{render_silhouettes, SilhouetteConfig};
use crate::skeleton::SkeletonSequence;

/// The synthetic actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Action {
    /// Walking across the view along +x, about 1.25 m/s.
    Walk,
    /// Sitting down onto an (invisible) chair, thighs horizontal at the end.
    SitDown,
    /// Standing up from sitting.
    StandUp,
    /// Bending down with trunk and knees and reaching towards the floor with the right hand, then back up.
    PickUp,
    /// Raising the right arm and waving the forearm in the frontal plane.
    Wave,
    /// Clapping the hands in front of the chest, two claps a second.
    Clap,
    /// One squat repetition (down to thighs about horizontal and up), arms forward. Exercise with mistakes.
    Squat,
    /// One repetition of left shoulder abduction (straight arm raised sideways to about 95 degrees and down).
    /// Exercise with mistakes.
    ShoulderAbduction,
}

/// The named mistakes of the exercises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mistake {
    /// Squat: the knees move inwards (valgus) on the way down, the feet stay.
    KneesIn,
    /// Squat: only 45 % of the depth.
    TooShallow,
    /// Squat: the trunk bends forward to 65 degrees instead of 35.
    ForwardLean,
    /// Shoulder abduction: the arm rises to 50 degrees only.
    TooLow,
    /// Shoulder abduction: full range, but the trunk leans 12 degrees away from the arm.
    TrunkLean,
}

impl Action {
    /// Every action.
    pub const ALL: [Action; 8] = [
        Action::Walk,
        Action::SitDown,
        Action::StandUp,
        Action::PickUp,
        Action::Wave,
        Action::Clap,
        Action::Squat,
        Action::ShoulderAbduction,
    ];

    /// The action's label (kebab case, e.g. `sit-down`).
    pub fn name(self) -> &'static str {
        match self {
            Action::Walk => "walk",
            Action::SitDown => "sit-down",
            Action::StandUp => "stand-up",
            Action::PickUp => "pick-up",
            Action::Wave => "wave",
            Action::Clap => "clap",
            Action::Squat => "squat",
            Action::ShoulderAbduction => "shoulder-abduction",
        }
    }

    /// Parses [`Action::name`].
    pub fn from_name(name: &str) -> Result<Action> {
        Action::ALL
            .into_iter()
            .find(|a| a.name() == name)
            .ok_or_else(|| FeatureError::UnknownSynthName {
                kind: "action",
                name: name.to_owned(),
            })
    }

    /// The mistakes this action can be done with (empty for the everyday actions).
    pub fn mistakes(self) -> &'static [Mistake] {
        match self {
            Action::Squat => &[Mistake::KneesIn, Mistake::TooShallow, Mistake::ForwardLean],
            Action::ShoulderAbduction => &[Mistake::TooLow, Mistake::TrunkLean],
            _ => &[],
        }
    }

    /// Base duration in seconds at speed 1.
    fn duration(self) -> f64 {
        match self {
            Action::Walk | Action::PickUp | Action::Wave | Action::ShoulderAbduction => 3.0,
            Action::SitDown | Action::StandUp | Action::Clap | Action::Squat => 2.5,
        }
    }
}

impl Mistake {
    /// The mistake's name (kebab case, e.g. `knees-in`).
    pub fn name(self) -> &'static str {
        match self {
            Mistake::KneesIn => "knees-in",
            Mistake::TooShallow => "too-shallow",
            Mistake::ForwardLean => "forward-lean",
            Mistake::TooLow => "too-low",
            Mistake::TrunkLean => "trunk-lean",
        }
    }

    /// Parses [`Mistake::name`].
    pub fn from_name(name: &str) -> Result<Mistake> {
        [
            Mistake::KneesIn,
            Mistake::TooShallow,
            Mistake::ForwardLean,
            Mistake::TooLow,
            Mistake::TrunkLean,
        ]
        .into_iter()
        .find(|m| m.name() == name)
        .ok_or_else(|| FeatureError::UnknownSynthName {
            kind: "mistake",
            name: name.to_owned(),
        })
    }
}

/// What to generate. `Default`: 4 subjects, 3 repetitions, every action, with mistakes, Kinect v2 layout,
/// 30 Hz, seed 0, noise 5 mm, no dropout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthConfig {
    /// Number of simulated people (subject ids `0..subjects`).
    pub subjects: usize,
    /// Repetitions of each action (and of each mistake) per subject.
    pub repetitions: usize,
    /// Actions to generate, in this order.
    pub actions: Vec<Action>,
    /// Also generate every named mistake of each exercise, `repetitions` times.
    pub include_mistakes: bool,
    /// Joint layout of the output.
    pub layout: Layout,
    /// Frames per second, > 0 (30 as Kinect).
    pub frame_rate: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Standard deviation of the Gaussian noise on every coordinate, metres, >= 0.
    pub noise_std: f64,
    /// Probability, in `[0, 1)`, that a joint is lost in a frame. With 0 the sequences carry no confidences.
    pub dropout: f64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            subjects: 4,
            repetitions: 3,
            actions: Action::ALL.to_vec(),
            include_mistakes: true,
            layout: Layout::KinectV2,
            frame_rate: 30.0,
            seed: 0,
            noise_std: 0.005,
            dropout: 0.0,
        }
    }
}

impl SynthConfig {
    /// One recording of `action` by one person, without mistakes, in `layout` (a quick sample; the
    /// other fields are the defaults).
    pub fn single(layout: Layout, action: Action, seed: u64) -> SynthConfig {
        SynthConfig {
            subjects: 1,
            repetitions: 1,
            actions: vec![action],
            include_mistakes: false,
            layout,
            seed,
            ..SynthConfig::default()
        }
    }

    fn check(&self) -> Result<()> {
        if !(self.frame_rate.is_finite() && self.frame_rate > 0.0 && self.frame_rate <= 1000.0) {
            return Err(FeatureError::InvalidParameter {
                name: "frame_rate",
                value: self.frame_rate,
                expected: "in (0, 1000] frames per second",
            });
        }
        if !(self.noise_std.is_finite() && self.noise_std >= 0.0) {
            return Err(FeatureError::InvalidParameter {
                name: "noise_std",
                value: self.noise_std,
                expected: "finite and >= 0",
            });
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(FeatureError::InvalidParameter {
                name: "dropout",
                value: self.dropout,
                expected: "in [0, 1)",
            });
        }
        Ok(())
    }
}

/// One generated sequence with its labels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthSequence {
    /// Subject id.
    pub subject: usize,
    /// Repetition index within (subject, action, mistake).
    pub repetition: usize,
    /// Action label ([`Action::name`]).
    pub action: String,
    /// Whether the exercise is done right (always true for the everyday actions).
    pub correct: bool,
    /// The mistake's name ([`Mistake::name`]) when not correct.
    pub mistake: Option<String>,
    /// The joints, in metres, in the configured layout.
    pub skeleton: SkeletonSequence,
    /// Frames per second.
    pub frame_rate: f64,
}

impl SynthSequence {
    /// The sequence's silhouettes, `(frames, height, width)`, 0/255 ([`render_silhouettes`]).
    pub fn silhouettes(&self, config: &SilhouetteConfig) -> Result<Array3<u8>> {
        render_silhouettes(&self.skeleton, config)
    }
}

/// Generates every sequence of `config`: for each subject, each action, correct then each mistake (when
/// `include_mistakes`), each repetition. Deterministic for a given config.
pub fn generate(config: &SynthConfig) -> Result<Vec<SynthSequence>> {
    config.check()?;
    let mut out = Vec::new();
    for subject in 0..config.subjects {
        for &action in &config.actions {
            let mut variants = vec![None];
            if config.include_mistakes {
                variants.extend(action.mistakes().iter().copied().map(Some));
            }
            for mistake in variants {
                for repetition in 0..config.repetitions {
                    out.push(generate_sequence(
                        config, subject, action, mistake, repetition,
                    )?);
                }
            }
        }
    }
    Ok(out)
}

/// Generates one sequence: `subject`'s body and style, `action` done right (`mistake` = `None`) or with a
/// mistake of [`Action::mistakes`], repetition `repetition`. The same arguments always give the same data.
pub fn generate_sequence(
    config: &SynthConfig,
    subject: usize,
    action: Action,
    mistake: Option<Mistake>,
    repetition: usize,
) -> Result<SynthSequence> {
    config.check()?;
    if let Some(m) = mistake {
        if !action.mistakes().contains(&m) {
            return Err(FeatureError::UnknownSynthName {
                kind: "mistake",
                name: format!("{} (for {})", m.name(), action.name()),
            });
        }
    }
    let body = Body::sample(config.seed, subject);
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let action_index = Action::ALL.iter().position(|a| *a == action).unwrap_or(0) as u64;
    let mistake_index = mistake.map_or(0, |m| m as u64 + 1);
    rng.set_stream(mix(&[
        2,
        subject as u64,
        action_index,
        mistake_index,
        repetition as u64,
    ]));
    let style = Repetition {
        speed: body.speed * rng.random_range(0.93..1.07),
        amplitude: body.amplitude * rng.random_range(0.95..1.05),
        offset: [rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2)],
        yaw: if action == Action::Walk {
            PI / 2.0
        } else {
            rng.random_range(-8.0..8.0f64).to_radians()
        },
        phase: rng.random_range(0.0..1.0),
    };
    let duration = action.duration() / style.speed;
    let frames = ((duration * config.frame_rate).round() as usize).max(2);
    let layout = config.layout;
    let table = layout_table(layout);
    let standing = body.points(&Pose::standing(), action_feet_planted(action), None);
    let mut positions = Array3::zeros((frames, layout.joint_count(), 3));
    let mut confidence = Array2::ones((frames, layout.joint_count()));
    for t in 0..frames {
        let time = t as f64 / config.frame_rate;
        let phase = t as f64 / (frames - 1) as f64;
        let pose = pose_at(action, mistake, phase, time, &body, &style);
        let mut points = body.points(&pose, action_feet_planted(action), Some(&standing));
        // Place and turn the body in the world.
        let (sin_yaw, cos_yaw) = style.yaw.sin_cos();
        let advance = if action == Action::Walk {
            WALK_SPEED * body.scale * style.speed * (time - duration / 2.0)
        } else {
            0.0
        };
        for p in points.iter_mut() {
            let (x, z) = (p[0], p[2] + advance);
            p[0] = x * cos_yaw + z * sin_yaw + style.offset[0];
            p[2] = -x * sin_yaw + z * cos_yaw + style.offset[1];
        }
        for (j, sources) in table.iter().enumerate() {
            let mut v = [0.0; 3];
            for &(point, weight) in sources {
                for k in 0..3 {
                    v[k] += weight * points[point][k];
                }
            }
            let lost = config.dropout > 0.0 && rng.random::<f64>() < config.dropout;
            for (k, value) in v.iter().enumerate() {
                positions[[t, j, k]] = if lost {
                    0.0
                } else {
                    value + config.noise_std * gaussian(&mut rng)
                };
            }
            if lost {
                confidence[[t, j]] = 0.0;
            }
        }
    }
    let confidence = (config.dropout > 0.0).then_some(confidence);
    Ok(SynthSequence {
        subject,
        repetition,
        action: action.name().to_owned(),
        correct: mistake.is_none(),
        mistake: mistake.map(|m| m.name().to_owned()),
        skeleton: SkeletonSequence::new(layout, positions, confidence)?,
        frame_rate: config.frame_rate,
    })
}

/// Walking speed at body scale 1 and speed 1, metres a second.
mod body;
mod ids;

use body::*;
pub use ids::*;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_layout_joint_has_a_source() {
        for layout in Layout::ALL {
            let table = layout_table(layout);
            assert_eq!(table.len(), layout.joint_count());
            for (name, entry) in layout.names().iter().zip(&table) {
                // HEAD_TOP is the fallback; no layout joint should need it.
                assert!(
                    entry.iter().all(|&(p, _)| p != HEAD_TOP && p < POINTS),
                    "{layout} {name}"
                );
                let total: f64 = entry.iter().map(|&(_, w)| w).sum();
                assert!((total - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn gaussian_has_unit_variance() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let samples: Vec<f64> = (0..20_000).map(|_| gaussian(&mut rng)).collect();
        let mean = samples.iter().sum::<f64>() / samples.len() as f64;
        let var = samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / samples.len() as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }

    #[test]
    fn standing_pose_has_feet_on_the_floor_and_head_above() {
        let body = Body::sample(0, 0);
        let p = body.points(&Pose::standing(), true, None);
        assert!((p[leg(0, ANKLE)][1] - body.ankle_height).abs() < 1e-9);
        assert!(p[HEAD][1] > 1.3 && p[HEAD][1] < 1.9, "{}", p[HEAD][1]);
        assert!(p[arm(0, SHOULDER)][0] > 0.0, "left is +x");
    }

    #[test]
    fn names_round_trip() {
        for a in Action::ALL {
            assert_eq!(Action::from_name(a.name()).unwrap(), a);
            for &m in a.mistakes() {
                assert_eq!(Mistake::from_name(m.name()).unwrap(), m);
            }
        }
        assert!(Action::from_name("jump").is_err());
        assert!(Mistake::from_name("late").is_err());
    }
}
