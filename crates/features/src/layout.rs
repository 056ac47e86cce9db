//! Joint layouts of the skeleton sensors and datasets the project reads, with names and parent links.
//!
//! Every layout maps onto one common 13-joint body ([`COMMON13`]): the chapter's joint set without the feet
//! (head, neck, torso, shoulders, elbows, hands or wrists, hips, knees), so that one model can be trained across
//! sensors. The joint orders are those of the datasets' files (`docs/datasets.md`), 0-based.
//!
//! # Mapping choices onto the common body
//!
//! | common joint | CAD-60 | MSR Action3D | Kinect v1 | Kinect v2 | UI-PRMD |
//! | --- | --- | --- | --- | --- | --- |
//! | head | head | head | head | Head | head tip (5) |
//! | neck | neck | shoulder centre | shoulder centre | SpineShoulder | neck (3) |
//! | torso | torso | spine | spine | SpineMid | spine (1) |
//! | shoulders | shoulders | shoulders | shoulders | Shoulder* | upper arm (7 / 11) |
//! | elbows | elbows | elbows | elbows | Elbow* | forearm (8 / 12) |
//! | hands | hands | wrists | wrists | Wrist* | hand (9 / 13) |
//! | hips | hips | hips | hips | Hip* | upper leg (14 / 18) |
//! | knees | knees | knees | knees | Knee* | lower leg (15 / 19) |
//!
//! Why:
//! - *neck*: OpenNI's (CAD-60) neck sits between the shoulders, which is where the Kinect v1 "shoulder centre" and
//!   the Kinect v2 `SpineShoulder` are; the Kinect v2 `Neck` is about 8 cm higher. In UI-PRMD a joint's position
//!   is the start of the segment of that name: "neck" (3) is 0.7 cm above "chest" (2), at shoulder height.
//! - *head*: OpenNI's head is the centre of the head. UI-PRMD's "head" (4) is the top of the neck segment, about
//!   6 cm above the shoulders, while "head tip" (5) is about 20 cm above them, the centre of the head (as the
//!   Kinect v2 `Head`).
//! - *torso*: OpenNI's torso is the middle of the trunk. UI-PRMD's "spine" (1) is 28 cm above the waist, about
//!   halfway between waist and neck ("chest" (2) is at shoulder height, too high).
//! - *hands*: CAD-60 has no wrists, so its hands are used. The Kinect layouts have both; their wrists are tracked
//!   far more steadily than the hand points (which jitter with the fingers), and UI-PRMD's "hand" (9 / 13) is,
//!   like every UI-PRMD joint, the start of its segment, i.e. the wrist. So the common "hand" is a wrist wherever
//!   a wrist exists.
//! - UI-PRMD "upper arm" 7 / 11 is the shoulder joint, "forearm" 8 / 12 the elbow, "upper leg" 14 / 18 the hip
//!   and "lower leg" 15 / 19 the knee, for the same reason.
//! - *feet* are not part of the common body (the chapter drops them), but every layout but the common body has
//!   them ([`Layout::feet`]), for the encodings that read them beside it: the ankles where the layout has them
//!   (MSR Action3D, Kinect v1 and v2; steadier than the foot points, as the wrists are than the hands),
//!   CAD-60's feet (it has no ankles), UI-PRMD's "foot" 16 / 20 (the start of the foot segment: the ankle).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};

/// A named skeleton layout. The joint order is the order of the dataset's files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Layout {
    /// CAD-60 (OpenNI, 15 joints).
    Cad60,
    /// MSR Action3D (20 joints, its own order).
    MsrAction3d,
    /// Kinect v1 SDK order, as in UTKinect-Action3D (20 joints).
    KinectV1,
    /// Kinect v2 `JointType` 0-24 (25 joints).
    KinectV2,
    /// UI-PRMD Kinect (22 joints).
    UiPrmd,
    /// The common 13-joint body itself.
    Common13,
}

/// The joints of the common body, in order. Hip-relative encodings use this order.
pub const COMMON13: [&str; 13] = [
    "head",
    "neck",
    "torso",
    "left_shoulder",
    "left_elbow",
    "left_hand",
    "right_shoulder",
    "right_elbow",
    "right_hand",
    "left_hip",
    "left_knee",
    "right_hip",
    "right_knee",
];

/// Indices into [`COMMON13`], for code that needs a particular common joint.
pub mod common {
    /// Head.
    pub const HEAD: usize = 0;
    /// Neck (between the shoulders).
    pub const NECK: usize = 1;
    /// Torso (middle of the trunk).
    pub const TORSO: usize = 2;
    /// Left shoulder.
    pub const LEFT_SHOULDER: usize = 3;
    /// Left elbow.
    pub const LEFT_ELBOW: usize = 4;
    /// Left hand or wrist.
    pub const LEFT_HAND: usize = 5;
    /// Right shoulder.
    pub const RIGHT_SHOULDER: usize = 6;
    /// Right elbow.
    pub const RIGHT_ELBOW: usize = 7;
    /// Right hand or wrist.
    pub const RIGHT_HAND: usize = 8;
    /// Left hip.
    pub const LEFT_HIP: usize = 9;
    /// Left knee.
    pub const LEFT_KNEE: usize = 10;
    /// Right hip.
    pub const RIGHT_HIP: usize = 11;
    /// Right knee.
    pub const RIGHT_KNEE: usize = 12;
}

/// Parent of each joint in [`COMMON13`] (`None` for the root, the torso).
const COMMON13_PARENTS: [Option<usize>; 13] = [
    Some(1),
    Some(2),
    None,
    Some(1),
    Some(3),
    Some(4),
    Some(1),
    Some(6),
    Some(7),
    Some(2),
    Some(9),
    Some(2),
    Some(11),
];

const CAD60_NAMES: [&str; 15] = [
    "head",
    "neck",
    "torso",
    "left_shoulder",
    "left_elbow",
    "right_shoulder",
    "right_elbow",
    "left_hip",
    "left_knee",
    "right_hip",
    "right_knee",
    "left_hand",
    "right_hand",
    "left_foot",
    "right_foot",
];
const CAD60_PARENTS: [Option<usize>; 15] = [
    Some(1),
    Some(2),
    None,
    Some(1),
    Some(3),
    Some(1),
    Some(5),
    Some(2),
    Some(7),
    Some(2),
    Some(9),
    Some(4),
    Some(6),
    Some(8),
    Some(10),
];
const CAD60_COMMON: [usize; 13] = [0, 1, 2, 3, 4, 11, 5, 6, 12, 7, 8, 9, 10];

const MSR_NAMES: [&str; 20] = [
    "left_shoulder",
    "right_shoulder",
    "shoulder_centre",
    "spine",
    "left_hip",
    "right_hip",
    "hip_centre",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
    "left_foot",
    "right_foot",
    "head",
];
const MSR_PARENTS: [Option<usize>; 20] = [
    Some(2),
    Some(2),
    Some(3),
    Some(6),
    Some(6),
    Some(6),
    None,
    Some(0),
    Some(1),
    Some(7),
    Some(8),
    Some(9),
    Some(10),
    Some(4),
    Some(5),
    Some(13),
    Some(14),
    Some(15),
    Some(16),
    Some(2),
];
const MSR_COMMON: [usize; 13] = [19, 2, 3, 0, 7, 9, 1, 8, 10, 4, 13, 5, 14];

const KINECT_V1_NAMES: [&str; 20] = [
    "hip_centre",
    "spine",
    "shoulder_centre",
    "head",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "left_hand",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "right_hand",
    "left_hip",
    "left_knee",
    "left_ankle",
    "left_foot",
    "right_hip",
    "right_knee",
    "right_ankle",
    "right_foot",
];
const KINECT_V1_PARENTS: [Option<usize>; 20] = [
    None,
    Some(0),
    Some(1),
    Some(2),
    Some(2),
    Some(4),
    Some(5),
    Some(6),
    Some(2),
    Some(8),
    Some(9),
    Some(10),
    Some(0),
    Some(12),
    Some(13),
    Some(14),
    Some(0),
    Some(16),
    Some(17),
    Some(18),
];
const KINECT_V1_COMMON: [usize; 13] = [3, 2, 1, 4, 5, 6, 8, 9, 10, 12, 13, 16, 17];

const KINECT_V2_NAMES: [&str; 25] = [
    "spine_base",
    "spine_mid",
    "neck",
    "head",
    "shoulder_left",
    "elbow_left",
    "wrist_left",
    "hand_left",
    "shoulder_right",
    "elbow_right",
    "wrist_right",
    "hand_right",
    "hip_left",
    "knee_left",
    "ankle_left",
    "foot_left",
    "hip_right",
    "knee_right",
    "ankle_right",
    "foot_right",
    "spine_shoulder",
    "hand_tip_left",
    "thumb_left",
    "hand_tip_right",
    "thumb_right",
];
const KINECT_V2_PARENTS: [Option<usize>; 25] = [
    None,
    Some(0),
    Some(20),
    Some(2),
    Some(20),
    Some(4),
    Some(5),
    Some(6),
    Some(20),
    Some(8),
    Some(9),
    Some(10),
    Some(0),
    Some(12),
    Some(13),
    Some(14),
    Some(0),
    Some(16),
    Some(17),
    Some(18),
    Some(1),
    Some(7),
    Some(7),
    Some(11),
    Some(11),
];
const KINECT_V2_COMMON: [usize; 13] = [3, 20, 1, 4, 5, 6, 8, 9, 10, 12, 13, 16, 17];

const UI_PRMD_NAMES: [&str; 22] = [
    "waist",
    "spine",
    "chest",
    "neck",
    "head",
    "head_tip",
    "left_collar",
    "left_upper_arm",
    "left_forearm",
    "left_hand",
    "right_collar",
    "right_upper_arm",
    "right_forearm",
    "right_hand",
    "left_upper_leg",
    "left_lower_leg",
    "left_foot",
    "left_toes",
    "right_upper_leg",
    "right_lower_leg",
    "right_foot",
    "right_toes",
];
const UI_PRMD_PARENTS: [Option<usize>; 22] = [
    None,
    Some(0),
    Some(1),
    Some(2),
    Some(3),
    Some(4),
    Some(2),
    Some(6),
    Some(7),
    Some(8),
    Some(2),
    Some(10),
    Some(11),
    Some(12),
    Some(0),
    Some(14),
    Some(15),
    Some(16),
    Some(0),
    Some(18),
    Some(19),
    Some(20),
];
const UI_PRMD_COMMON: [usize; 13] = [5, 3, 1, 7, 8, 9, 11, 12, 13, 14, 15, 18, 19];

const IDENTITY13: [usize; 13] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12];

impl Layout {
    /// Every layout, in declaration order.
    pub const ALL: [Layout; 6] = [
        Layout::Cad60,
        Layout::MsrAction3d,
        Layout::KinectV1,
        Layout::KinectV2,
        Layout::UiPrmd,
        Layout::Common13,
    ];

    /// Number of joints (15, 20, 20, 25, 22, 13).
    pub fn joint_count(self) -> usize {
        self.names().len()
    }

    /// Joint names (snake case), in the dataset's order.
    pub fn names(self) -> &'static [&'static str] {
        match self {
            Layout::Cad60 => &CAD60_NAMES,
            Layout::MsrAction3d => &MSR_NAMES,
            Layout::KinectV1 => &KINECT_V1_NAMES,
            Layout::KinectV2 => &KINECT_V2_NAMES,
            Layout::UiPrmd => &UI_PRMD_NAMES,
            Layout::Common13 => &COMMON13,
        }
    }

    /// Parent of each joint (`None` for the one root), forming a tree over all joints.
    pub fn parents(self) -> &'static [Option<usize>] {
        match self {
            Layout::Cad60 => &CAD60_PARENTS,
            Layout::MsrAction3d => &MSR_PARENTS,
            Layout::KinectV1 => &KINECT_V1_PARENTS,
            Layout::KinectV2 => &KINECT_V2_PARENTS,
            Layout::UiPrmd => &UI_PRMD_PARENTS,
            Layout::Common13 => &COMMON13_PARENTS,
        }
    }

    /// For each joint of [`COMMON13`] (in that order), the index of the joint of this layout that stands for it.
    /// The module documentation gives and explains each choice.
    pub fn to_common13(self) -> &'static [usize; 13] {
        match self {
            Layout::Cad60 => &CAD60_COMMON,
            Layout::MsrAction3d => &MSR_COMMON,
            Layout::KinectV1 => &KINECT_V1_COMMON,
            Layout::KinectV2 => &KINECT_V2_COMMON,
            Layout::UiPrmd => &UI_PRMD_COMMON,
            Layout::Common13 => &IDENTITY13,
        }
    }

    /// The limb segments to draw, as `(parent, child)` joint index pairs: one per non-root joint.
    pub fn bones(self) -> Vec<(usize, usize)> {
        self.parents()
            .iter()
            .enumerate()
            .filter_map(|(child, parent)| parent.map(|p| (p, child)))
            .collect()
    }

    /// The joints that stand for the left and the right foot: the ankles where the layout has them
    /// (MSR Action3D, Kinect v1 and v2), else its feet (CAD-60's feet; UI-PRMD's `left_foot` and
    /// `right_foot`, the joints between the lower legs and the toes). None for the common body, which
    /// has no feet.
    pub fn feet(self) -> Option<[usize; 2]> {
        let find = |names: &[&str]| names.iter().find_map(|n| self.joint_index(n));
        Some([
            find(&["left_ankle", "ankle_left", "left_foot", "foot_left"])?,
            find(&["right_ankle", "ankle_right", "right_foot", "foot_right"])?,
        ])
    }

    /// Index of the joint named `name` (exact, snake case), if the layout has it.
    pub fn joint_index(self, name: &str) -> Option<usize> {
        self.names().iter().position(|n| *n == name)
    }

    /// The canonical name of the layout, as used in configuration files and the CLI
    /// (`cad60`, `msr-action3d`, `kinect-v1`, `kinect-v2`, `ui-prmd`, `common13`).
    pub fn name(self) -> &'static str {
        match self {
            Layout::Cad60 => "cad60",
            Layout::MsrAction3d => "msr-action3d",
            Layout::KinectV1 => "kinect-v1",
            Layout::KinectV2 => "kinect-v2",
            Layout::UiPrmd => "ui-prmd",
            Layout::Common13 => "common13",
        }
    }

    /// Parses a layout name, ignoring case, `-` and `_`. Besides the canonical names it accepts the aliases
    /// `cad-60`, `openni`, `msr`, `msraction3d`, `utkinect`, `kinect1`, `kinect2`, `kimore`, `uiprmd`, `common`.
    pub fn from_name(name: &str) -> Result<Layout> {
        let key: String = name
            .chars()
            .filter(|c| *c != '-' && *c != '_' && !c.is_whitespace())
            .flat_map(char::to_lowercase)
            .collect();
        let layout = match key.as_str() {
            "cad60" | "openni" => Layout::Cad60,
            "msraction3d" | "msr" => Layout::MsrAction3d,
            "kinectv1" | "kinect1" | "utkinect" | "utkinectaction3d" => Layout::KinectV1,
            "kinectv2" | "kinect2" | "kimore" => Layout::KinectV2,
            "uiprmd" => Layout::UiPrmd,
            "common13" | "common" => Layout::Common13,
            _ => {
                return Err(FeatureError::UnknownLayout {
                    name: name.to_owned(),
                })
            }
        };
        Ok(layout)
    }
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Layout {
    type Err = FeatureError;

    fn from_str(s: &str) -> Result<Layout> {
        Layout::from_name(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Walks up from every joint; a tree reaches the single root in fewer steps than there are joints.
    fn assert_tree(layout: Layout) {
        let parents = layout.parents();
        assert_eq!(parents.len(), layout.joint_count(), "{layout}");
        let roots = parents.iter().filter(|p| p.is_none()).count();
        assert_eq!(roots, 1, "{layout} must have one root");
        for start in 0..parents.len() {
            let mut joint = start;
            let mut steps = 0;
            while let Some(parent) = parents[joint] {
                assert!(
                    parent < parents.len(),
                    "{layout}: parent {parent} out of range"
                );
                assert_ne!(parent, joint, "{layout}: joint {joint} is its own parent");
                joint = parent;
                steps += 1;
                assert!(
                    steps < parents.len(),
                    "{layout}: cycle through joint {start}"
                );
            }
        }
    }

    #[test]
    fn parents_form_trees() {
        for layout in Layout::ALL {
            assert_tree(layout);
        }
    }

    #[test]
    fn joint_counts_match_the_datasets() {
        let counts: Vec<usize> = Layout::ALL.iter().map(|l| l.joint_count()).collect();
        assert_eq!(counts, vec![15, 20, 20, 25, 22, 13]);
    }

    #[test]
    fn common13_mapping_is_in_range_distinct_and_named_consistently() {
        for layout in Layout::ALL {
            let map = layout.to_common13();
            let mut seen = std::collections::HashSet::new();
            for (common_index, &joint) in map.iter().enumerate() {
                assert!(joint < layout.joint_count(), "{layout}");
                assert!(seen.insert(joint), "{layout}: joint {joint} used twice");
                let name = layout.names()[joint];
                let common_name = COMMON13[common_index];
                // Sides must agree: a left joint maps to a left common joint.
                for side in ["left", "right"] {
                    if common_name.contains(side) {
                        assert!(name.contains(side), "{layout}: {common_name} -> {name}");
                    }
                }
            }
        }
    }

    #[test]
    fn common13_parents_of_common13_layout_follow_the_mapping_of_cad60() {
        // CAD-60 is the chapter's own body: its parent links restricted to the 13 joints are the common ones.
        let map = Layout::Cad60.to_common13();
        for (common_index, parent) in COMMON13_PARENTS.iter().enumerate() {
            let cad_parent = Layout::Cad60.parents()[map[common_index]];
            assert_eq!(
                cad_parent,
                parent.map(|p| map[p]),
                "{}",
                COMMON13[common_index]
            );
        }
    }

    #[test]
    fn names_round_trip() {
        for layout in Layout::ALL {
            assert_eq!(Layout::from_name(layout.name()).unwrap(), layout);
            assert_eq!(layout.to_string().parse::<Layout>().unwrap(), layout);
        }
        assert_eq!(Layout::from_name("CAD-60").unwrap(), Layout::Cad60);
        assert_eq!(Layout::from_name("UTKinect").unwrap(), Layout::KinectV1);
        assert!(matches!(
            Layout::from_name("openpose"),
            Err(FeatureError::UnknownLayout { .. })
        ));
    }

    #[test]
    fn bones_are_parent_links() {
        for layout in Layout::ALL {
            let bones = layout.bones();
            assert_eq!(bones.len(), layout.joint_count() - 1);
            for (parent, child) in bones {
                assert_eq!(layout.parents()[child], Some(parent));
            }
        }
    }

    #[test]
    fn ui_prmd_parents_match_the_kinematics_document() {
        let expected: [i64; 22] = [
            -1, 0, 1, 2, 3, 4, 2, 6, 7, 8, 2, 10, 11, 12, 0, 14, 15, 16, 0, 18, 19, 20,
        ];
        let got: Vec<i64> = Layout::UiPrmd
            .parents()
            .iter()
            .map(|p| p.map_or(-1, |p| p as i64))
            .collect();
        assert_eq!(got, expected);
    }
}
