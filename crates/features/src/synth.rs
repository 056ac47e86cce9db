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
const WALK_SPEED: f64 = 1.25;

fn action_feet_planted(action: Action) -> bool {
    action != Action::Walk
}

/// A standard normal sample (Box-Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // in (0, 1], so the log is finite
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// SplitMix64 over a list of words: a stream id for ChaCha.
fn mix(words: &[u64]) -> u64 {
    let mut h: u64 = 0x9E37_79B9_7F4A_7C15;
    for &w in words {
        h ^= w;
        h = h.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = h;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        h = z ^ (z >> 31);
    }
    h
}

/// Per-repetition style.
struct Repetition {
    speed: f64,
    amplitude: f64,
    offset: [f64; 2],
    yaw: f64,
    phase: f64,
}

/// A segment direction: flexion (forwards) and abduction (away from the midline), radians.
#[derive(Clone, Copy)]
struct Dir {
    flex: f64,
    abd: f64,
}

fn deg(flex: f64, abd: f64) -> Dir {
    Dir {
        flex: flex.to_radians(),
        abd: abd.to_radians(),
    }
}

impl Dir {
    /// Unit vector in the heading frame; `side` is +1 for the left side (+x) and -1 for the right.
    fn vector(self, side: f64) -> [f64; 3] {
        let (sa, ca) = self.abd.sin_cos();
        let (sf, cf) = self.flex.sin_cos();
        [side * sa, -ca * cf, ca * sf]
    }

    fn lerp(self, other: Dir, w: f64) -> Dir {
        Dir {
            flex: self.flex + (other.flex - self.flex) * w,
            abd: self.abd + (other.abd - self.abd) * w,
        }
    }
}

/// Upper and lower segment of a limb (upper arm and forearm, or thigh and shank).
#[derive(Clone, Copy)]
struct Limb {
    upper: Dir,
    lower: Dir,
}

/// A pose: trunk flexion and lean (radians), limbs left then right.
#[derive(Clone, Copy)]
struct Pose {
    trunk_flex: f64,
    trunk_lean: f64,
    arms: [Limb; 2],
    legs: [Limb; 2],
}

impl Pose {
    fn standing() -> Pose {
        let arm = Limb {
            upper: deg(0.0, 6.0),
            lower: deg(8.0, 4.0),
        };
        let leg = Limb {
            upper: deg(0.0, 2.0),
            lower: deg(0.0, 0.0),
        };
        Pose {
            trunk_flex: 2f64.to_radians(),
            trunk_lean: 0.0,
            arms: [arm; 2],
            legs: [leg; 2],
        }
    }
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// 0 at both ends, 1 in the middle, raised cosine.
fn bump(phase: f64) -> f64 {
    (1.0 - (2.0 * PI * phase).cos()) / 2.0
}

/// Rises over the first `rise` of the phase, holds 1, falls over the last `rise`.
fn plateau(phase: f64, rise: f64) -> f64 {
    smoothstep(phase / rise) * smoothstep((1.0 - phase) / rise)
}

/// The pose of `action` at `phase` in `[0, 1]` (time `time` seconds from the start).
fn pose_at(
    action: Action,
    mistake: Option<Mistake>,
    phase: f64,
    time: f64,
    body: &Body,
    style: &Repetition,
) -> Pose {
    let mut pose = Pose::standing();
    let rest = pose;
    let amp = style.amplitude;
    match action {
        Action::Walk => {
            let cadence = 0.9 * style.speed;
            for (side, leg) in pose.legs.iter_mut().enumerate() {
                let c = 2.0 * PI * (cadence * time + style.phase + 0.5 * side as f64);
                let hip = 4.0 + 24.0 * amp * c.sin();
                let knee = 6.0 + 55.0 * amp * c.cos().max(0.0).powf(1.5);
                leg.upper = deg(hip, 2.0);
                leg.lower = deg(hip - knee, 0.0);
                // The arm of the other side swings with this leg.
                let arm = &mut pose.arms[1 - side];
                let swing = 18.0 * amp * c.sin();
                arm.upper = deg(swing, 6.0);
                arm.lower = deg(swing + 20.0, 4.0);
            }
            pose.trunk_flex = 4f64.to_radians();
        }
        Action::SitDown | Action::StandUp => {
            let mut w = smoothstep((phase - 0.15) / 0.7);
            if action == Action::StandUp {
                w = 1.0 - w;
            }
            let transit = (PI * w).sin();
            for leg in pose.legs.iter_mut() {
                leg.upper = deg(88.0 * w, 2.0 + 4.0 * w);
                leg.lower = deg(-15.0 * transit, 0.0);
            }
            for arm in pose.arms.iter_mut() {
                let upper = 20.0 * w + 12.0 * transit;
                arm.upper = deg(upper, 6.0 + 4.0 * w);
                arm.lower = deg(upper + 8.0 + 55.0 * w, 4.0);
            }
            pose.trunk_flex = (2.0 + 38.0 * amp * transit + 6.0 * w).to_radians();
        }
        Action::PickUp => {
            let w = if phase < 0.5 {
                smoothstep((phase - 0.1) / 0.3)
            } else {
                smoothstep((0.9 - phase) / 0.3)
            } * amp;
            for leg in pose.legs.iter_mut() {
                leg.upper = deg(60.0 * w, 2.0 + 3.0 * w);
                leg.lower = deg(-45.0 * w, 0.0);
            }
            pose.trunk_flex = (2.0 + 68.0 * w).to_radians();
            pose.arms[1].upper = deg(25.0 * w, 6.0);
            pose.arms[1].lower = deg(8.0 + 22.0 * w, 4.0);
            pose.arms[0].upper = deg(10.0 * w, 10.0 * w + 6.0);
            pose.arms[0].lower = deg(8.0 + 20.0 * w, 4.0);
        }
        Action::Wave => {
            let w = plateau(phase, 0.2);
            let wave = 25.0 * amp * (2.0 * PI * 1.6 * style.speed * time).sin();
            let raised = Limb {
                upper: deg(20.0, 75.0 * amp),
                lower: deg(160.0, wave),
            };
            let arm = &mut pose.arms[1];
            arm.upper = rest.arms[1].upper.lerp(raised.upper, w);
            arm.lower = rest.arms[1].lower.lerp(raised.lower, w);
        }
        Action::Clap => {
            let w = plateau(phase, 0.2);
            let upper_abd = 12.0f64;
            // Forearm adduction that brings the wrists to 7 cm from the midline (hands touching).
            let reach = (0.07 - body.half_shoulder - body.upper_arm * upper_abd.to_radians().sin())
                / body.forearm;
            let closed = reach.clamp(-1.0, 1.0).asin().to_degrees();
            let open = -25.0;
            let c = 0.5 + 0.5 * (2.0 * PI * 2.0 * style.speed * time).cos();
            let abd = closed + (open - closed) * c;
            for (side, arm) in pose.arms.iter_mut().enumerate() {
                arm.upper = rest.arms[side].upper.lerp(deg(50.0, upper_abd), w);
                arm.lower = rest.arms[side].lower.lerp(deg(85.0, abd), w);
            }
        }
        Action::Squat => {
            let w = smoothstep(bump(phase));
            let depth = if mistake == Some(Mistake::TooShallow) {
                0.45
            } else {
                1.0
            } * amp.min(1.05);
            let d = w * depth;
            for leg in pose.legs.iter_mut() {
                if mistake == Some(Mistake::KneesIn) {
                    leg.upper = deg(95.0 * d, 2.0 - 16.0 * w);
                    leg.lower = deg(-38.0 * d, 16.0 * w);
                } else {
                    leg.upper = deg(95.0 * d, 2.0 + 10.0 * d);
                    leg.lower = deg(-38.0 * d, 0.0);
                }
            }
            let lean = if mistake == Some(Mistake::ForwardLean) {
                65.0
            } else {
                35.0
            };
            pose.trunk_flex = (2.0 + lean * w * depth.max(0.7)).to_radians();
            for arm in pose.arms.iter_mut() {
                arm.upper = deg(85.0 * w, 6.0);
                arm.lower = deg(8.0 + 80.0 * w, 4.0);
            }
        }
        Action::ShoulderAbduction => {
            let w = smoothstep(bump(phase));
            let range = if mistake == Some(Mistake::TooLow) {
                50.0
            } else {
                95.0 * amp.min(1.05)
            };
            let abd = 6.0 + (range - 6.0) * w;
            pose.arms[0].upper = deg(5.0, abd);
            pose.arms[0].lower = deg(8.0, abd);
            if mistake == Some(Mistake::TrunkLean) {
                pose.trunk_lean = (-12.0 * w).to_radians();
            }
        }
    }
    pose
}

// Body points.
const PELVIS: usize = 0;
const SPINE_MID: usize = 1;
const SPINE_SHOULDER: usize = 2;
const NECK: usize = 3;
const HEAD: usize = 4;
const HEAD_TOP: usize = 5;
/// Arm points of side `s` (0 left, 1 right): shoulder, elbow, wrist, hand, hand tip, thumb.
const fn arm(s: usize, k: usize) -> usize {
    6 + 6 * s + k
}
/// Leg points of side `s`: hip, knee, ankle, toes.
const fn leg(s: usize, k: usize) -> usize {
    18 + 4 * s + k
}
const POINTS: usize = 26;
const SHOULDER: usize = 0;
const ELBOW: usize = 1;
const WRIST: usize = 2;
const HAND: usize = 3;
const HAND_TIP: usize = 4;
const THUMB: usize = 5;
const HIP: usize = 0;
const KNEE: usize = 1;
const ANKLE: usize = 2;
const TOES: usize = 3;

/// A subject's body proportions (metres) and movement style.
#[derive(Debug, Clone, Copy)]
struct Body {
    scale: f64,
    pelvis_to_spine: f64,
    spine_to_shoulders: f64,
    neck: f64,
    head: f64,
    half_shoulder: f64,
    half_hip: f64,
    upper_arm: f64,
    forearm: f64,
    hand: f64,
    thigh: f64,
    shank: f64,
    foot: f64,
    ankle_height: f64,
    speed: f64,
    amplitude: f64,
}

impl Body {
    fn sample(seed: u64, subject: usize) -> Body {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(mix(&[1, subject as u64]));
        let scale = rng.random_range(0.88..1.12);
        let mut seg = |base: f64| base * scale * rng.random_range(0.95..1.05);
        Body {
            pelvis_to_spine: seg(0.22),
            spine_to_shoulders: seg(0.25),
            neck: seg(0.08),
            head: seg(0.13),
            half_shoulder: seg(0.19),
            half_hip: seg(0.10),
            upper_arm: seg(0.29),
            forearm: seg(0.26),
            hand: seg(0.08),
            thigh: seg(0.44),
            shank: seg(0.42),
            foot: seg(0.15),
            ankle_height: 0.08 * scale,
            scale,
            speed: rng.random_range(0.8..1.25),
            amplitude: rng.random_range(0.9..1.1),
        }
    }

    /// The body points of `pose` in the heading frame, pelvis above the origin at the height where the lowest
    /// ankle is at ankle height. With `planted`, shifted horizontally so the ankles' midpoint stays where it
    /// is in `standing` (the points of the standing pose).
    fn points(
        &self,
        pose: &Pose,
        planted: bool,
        standing: Option<&[[f64; 3]; POINTS]>,
    ) -> [[f64; 3]; POINTS] {
        let mut p = [[0.0; 3]; POINTS];
        let add = |a: [f64; 3], d: [f64; 3], len: f64| {
            [a[0] + d[0] * len, a[1] + d[1] * len, a[2] + d[2] * len]
        };
        let (sl, cl) = pose.trunk_lean.sin_cos();
        let (sf, cf) = pose.trunk_flex.sin_cos();
        let up = [sl, cl * cf, cl * sf];
        // The trunk's left axis: +x made orthogonal to the trunk's up vector.
        let left = {
            let d = up[0];
            let v = [1.0 - d * up[0], -d * up[1], -d * up[2]];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / n, v[1] / n, v[2] / n]
        };
        p[PELVIS] = [0.0; 3];
        p[SPINE_MID] = add(p[PELVIS], up, self.pelvis_to_spine);
        p[SPINE_SHOULDER] = add(p[SPINE_MID], up, self.spine_to_shoulders);
        p[NECK] = add(p[SPINE_SHOULDER], up, self.neck);
        p[HEAD] = add(p[NECK], up, self.head);
        p[HEAD_TOP] = add(p[HEAD], up, 0.1 * self.scale);
        for s in 0..2 {
            let side = if s == 0 { 1.0 } else { -1.0 };
            let limb = pose.arms[s];
            let shoulder = add(
                add(p[SPINE_SHOULDER], left, side * self.half_shoulder),
                up,
                -0.03 * self.scale,
            );
            let ud = limb.upper.vector(side);
            let ld = limb.lower.vector(side);
            p[arm(s, SHOULDER)] = shoulder;
            p[arm(s, ELBOW)] = add(shoulder, ud, self.upper_arm);
            p[arm(s, WRIST)] = add(p[arm(s, ELBOW)], ld, self.forearm);
            p[arm(s, HAND)] = add(p[arm(s, WRIST)], ld, self.hand);
            p[arm(s, HAND_TIP)] = add(p[arm(s, HAND)], ld, 0.07 * self.scale);
            p[arm(s, THUMB)] = add(
                add(p[arm(s, WRIST)], ld, 0.05 * self.scale),
                [0.0, 0.0, 1.0],
                0.03 * self.scale,
            );
            let leg_limb = pose.legs[s];
            let hip = [side * self.half_hip, -0.05 * self.scale, 0.0];
            p[leg(s, HIP)] = hip;
            p[leg(s, KNEE)] = add(hip, leg_limb.upper.vector(side), self.thigh);
            p[leg(s, ANKLE)] = add(p[leg(s, KNEE)], leg_limb.lower.vector(side), self.shank);
            p[leg(s, TOES)] = add(p[leg(s, ANKLE)], [0.0, -0.33, 0.944], self.foot);
        }
        let lowest = p[leg(0, ANKLE)][1].min(p[leg(1, ANKLE)][1]);
        let lift = self.ankle_height - lowest;
        let (mut dx, mut dz) = (0.0, 0.0);
        if let (true, Some(standing)) = (planted, standing) {
            let mid = |q: &[[f64; 3]; POINTS], k: usize| {
                (q[leg(0, ANKLE)][k] + q[leg(1, ANKLE)][k]) / 2.0
            };
            dx = mid(standing, 0) - mid(&p, 0);
            dz = mid(standing, 2) - mid(&p, 2);
        }
        for q in p.iter_mut() {
            q[0] += dx;
            q[1] += lift;
            q[2] += dz;
        }
        p
    }
}

/// For each joint of `layout`, the body points (with weights summing to 1) it is read from.
fn layout_table(layout: Layout) -> Vec<Vec<(usize, f64)>> {
    let one = |p: usize| vec![(p, 1.0)];
    let between = |a: usize, b: usize, w: f64| vec![(a, 1.0 - w), (b, w)];
    let mut table = Vec::with_capacity(layout.joint_count());
    for name in layout.names() {
        let side = if name.contains("left") { 0 } else { 1 };
        let has = |part: &str| name.contains(part);
        let entry = match (layout, *name) {
            (Layout::UiPrmd, "waist") => one(PELVIS),
            (Layout::UiPrmd, "spine") => one(SPINE_MID),
            (Layout::UiPrmd, "chest") => one(SPINE_SHOULDER),
            (Layout::UiPrmd, "neck") => between(SPINE_SHOULDER, NECK, 0.1),
            (Layout::UiPrmd, "head") => one(NECK),
            (Layout::UiPrmd, "head_tip") => one(HEAD),
            (Layout::UiPrmd, _) if has("collar") => {
                between(SPINE_SHOULDER, arm(side, SHOULDER), 0.1)
            }
            (Layout::UiPrmd, _) if has("upper_arm") => one(arm(side, SHOULDER)),
            (Layout::UiPrmd, _) if has("forearm") => one(arm(side, ELBOW)),
            (Layout::UiPrmd, _) if has("hand") => one(arm(side, WRIST)),
            (Layout::UiPrmd, _) if has("upper_leg") => one(leg(side, HIP)),
            (Layout::UiPrmd, _) if has("lower_leg") => one(leg(side, KNEE)),
            (Layout::UiPrmd, _) if has("toes") => one(leg(side, TOES)),
            (Layout::UiPrmd, _) if has("foot") => one(leg(side, ANKLE)),
            (Layout::Cad60, "neck") | (Layout::Common13, "neck") => one(SPINE_SHOULDER),
            (Layout::Cad60, "torso") | (Layout::Common13, "torso") => one(SPINE_MID),
            (Layout::Cad60, _) if has("foot") => between(leg(side, ANKLE), leg(side, TOES), 0.4),
            // The common body's hand is a wrist where the layouts have wrists (see `layout`).
            (Layout::Common13, _) if has("hand") => one(arm(side, WRIST)),
            (_, "hip_centre") | (_, "spine_base") => one(PELVIS),
            (_, "spine") => between(PELVIS, SPINE_MID, 0.45),
            (_, "spine_mid") => one(SPINE_MID),
            (_, "shoulder_centre") | (_, "spine_shoulder") => one(SPINE_SHOULDER),
            (_, "neck") => one(NECK),
            (_, "head") => one(HEAD),
            _ if has("hand_tip") => one(arm(side, HAND_TIP)),
            _ if has("thumb") => one(arm(side, THUMB)),
            _ if has("shoulder") => one(arm(side, SHOULDER)),
            _ if has("elbow") => one(arm(side, ELBOW)),
            _ if has("wrist") => one(arm(side, WRIST)),
            _ if has("hand") => one(arm(side, HAND)),
            _ if has("hip") => one(leg(side, HIP)),
            _ if has("knee") => one(leg(side, KNEE)),
            _ if has("ankle") => one(leg(side, ANKLE)),
            _ if has("foot") => one(leg(side, TOES)),
            _ => one(HEAD_TOP),
        };
        table.push(entry);
    }
    table
}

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
