//! Joint layouts of the skeleton sensors and datasets the project reads, with names and parent links.
//!
//! Every layout maps onto one common 13-joint body ([`COMMON13`]): the chapter's joint set without the feet.

use serde::{Deserialize, Serialize};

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
