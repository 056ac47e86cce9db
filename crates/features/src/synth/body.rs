//! The synthetic body: joint directions, limb lengths, the pose of each action at a phase, and the mapping
//! of the 26 body points onto each joint layout.

use super::*;

pub(super) const WALK_SPEED: f64 = 1.25;

pub(super) fn action_feet_planted(action: Action) -> bool {
    action != Action::Walk
}

/// A standard normal sample (Box-Muller).
pub(super) fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // in (0, 1], so the log is finite
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// SplitMix64 over a list of words: a stream id for ChaCha.
pub(super) fn mix(words: &[u64]) -> u64 {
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
pub(super) struct Repetition {
    pub(super) speed: f64,
    pub(super) amplitude: f64,
    pub(super) offset: [f64; 2],
    pub(super) yaw: f64,
    pub(super) phase: f64,
}

/// A segment direction: flexion (forwards) and abduction (away from the midline), radians.
#[derive(Clone, Copy)]
pub(super) struct Dir {
    pub(super) flex: f64,
    pub(super) abd: f64,
}

pub(super) fn deg(flex: f64, abd: f64) -> Dir {
    Dir {
        flex: flex.to_radians(),
        abd: abd.to_radians(),
    }
}

impl Dir {
    /// Unit vector in the heading frame; `side` is +1 for the left side (+x) and -1 for the right.
    pub(super) fn vector(self, side: f64) -> [f64; 3] {
        let (sa, ca) = self.abd.sin_cos();
        let (sf, cf) = self.flex.sin_cos();
        [side * sa, -ca * cf, ca * sf]
    }

    pub(super) fn lerp(self, other: Dir, w: f64) -> Dir {
        Dir {
            flex: self.flex + (other.flex - self.flex) * w,
            abd: self.abd + (other.abd - self.abd) * w,
        }
    }
}

/// Upper and lower segment of a limb (upper arm and forearm, or thigh and shank).
#[derive(Clone, Copy)]
pub(super) struct Limb {
    pub(super) upper: Dir,
    pub(super) lower: Dir,
}

/// A pose: trunk flexion and lean (radians), limbs left then right.
#[derive(Clone, Copy)]
pub(super) struct Pose {
    pub(super) trunk_flex: f64,
    pub(super) trunk_lean: f64,
    pub(super) arms: [Limb; 2],
    pub(super) legs: [Limb; 2],
}

impl Pose {
    pub(super) fn standing() -> Pose {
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

pub(super) fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// 0 at both ends, 1 in the middle, raised cosine.
pub(super) fn bump(phase: f64) -> f64 {
    (1.0 - (2.0 * PI * phase).cos()) / 2.0
}

/// Rises over the first `rise` of the phase, holds 1, falls over the last `rise`.
pub(super) fn plateau(phase: f64, rise: f64) -> f64 {
    smoothstep(phase / rise) * smoothstep((1.0 - phase) / rise)
}

/// The pose of `action` at `phase` in `[0, 1]` (time `time` seconds from the start).
pub(super) fn pose_at(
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
pub(super) const PELVIS: usize = 0;
pub(super) const SPINE_MID: usize = 1;
pub(super) const SPINE_SHOULDER: usize = 2;
pub(super) const NECK: usize = 3;
pub(super) const HEAD: usize = 4;
pub(super) const HEAD_TOP: usize = 5;
/// Arm points of side `s` (0 left, 1 right): shoulder, elbow, wrist, hand, hand tip, thumb.
pub(super) const fn arm(s: usize, k: usize) -> usize {
    6 + 6 * s + k
}
/// Leg points of side `s`: hip, knee, ankle, toes.
pub(super) const fn leg(s: usize, k: usize) -> usize {
    18 + 4 * s + k
}
pub(super) const POINTS: usize = 26;
pub(super) const SHOULDER: usize = 0;
pub(super) const ELBOW: usize = 1;
pub(super) const WRIST: usize = 2;
pub(super) const HAND: usize = 3;
pub(super) const HAND_TIP: usize = 4;
pub(super) const THUMB: usize = 5;
pub(super) const HIP: usize = 0;
pub(super) const KNEE: usize = 1;
pub(super) const ANKLE: usize = 2;
pub(super) const TOES: usize = 3;

/// A subject's body proportions (metres) and movement style.
#[derive(Debug, Clone, Copy)]
pub(super) struct Body {
    pub(super) scale: f64,
    pub(super) pelvis_to_spine: f64,
    pub(super) spine_to_shoulders: f64,
    pub(super) neck: f64,
    pub(super) head: f64,
    pub(super) half_shoulder: f64,
    pub(super) half_hip: f64,
    pub(super) upper_arm: f64,
    pub(super) forearm: f64,
    pub(super) hand: f64,
    pub(super) thigh: f64,
    pub(super) shank: f64,
    pub(super) foot: f64,
    pub(super) ankle_height: f64,
    pub(super) speed: f64,
    pub(super) amplitude: f64,
}

impl Body {
    pub(super) fn sample(seed: u64, subject: usize) -> Body {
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
    pub(super) fn points(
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
pub(super) fn layout_table(layout: Layout) -> Vec<Vec<(usize, f64)>> {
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
