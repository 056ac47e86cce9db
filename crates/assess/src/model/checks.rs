//! The consistency checks of a loaded model.

use super::*;

/// Checks a model's inner consistency (used on load).
pub(crate) fn validate(model: &AssessmentModel) -> std::result::Result<(), String> {
    model.params.check().map_err(|e| e.to_string())?;
    crate::normalise::validate(&model.normaliser.pose, POSE_DIM, "pose")?;
    crate::normalise::validate(&model.normaliser.motion, POSE_DIM, "motion")?;
    let dims = [
        (
            "pose network",
            GrowingNetwork::dim(&model.pose_net),
            POSE_DIM,
        ),
        (
            "motion network",
            GrowingNetwork::dim(&model.motion_net),
            POSE_DIM,
        ),
        (
            "integration network",
            GrowingNetwork::dim(&model.integration),
            OMEGA_DIM,
        ),
        (
            "baseline network",
            GrowingNetwork::dim(&model.baseline),
            POSE_DIM,
        ),
    ];
    for (name, got, want) in dims {
        if got != want {
            return Err(format!("{name} has dimension {got}, expected {want}"));
        }
    }
    for (name, net) in [
        ("integration", &model.integration),
        ("baseline", &model.baseline),
    ] {
        if GrowingNetwork::context_depth(net) != 1 {
            return Err(format!("{name} network must have K = 1"));
        }
    }
    for (i, tr) in model.trajectories.iter().enumerate() {
        if tr.pose.len() != tr.frames * POSE_DIM
            || tr.baseline.len() != tr.frames * POSE_DIM
            || tr.pose.iter().chain(&tr.baseline).any(|v| !v.is_finite())
        {
            return Err(format!(
                "trajectory {i} must hold {} x {POSE_DIM} finite values for both networks",
                tr.frames
            ));
        }
    }
    let t = &model.thresholds;
    let finite_positive = |v: f64| v.is_finite() && v >= 0.0;
    if !(finite_positive(t.fixed.threshold) && t.fixed.window >= 1) {
        return Err("fixed threshold or window out of range".into());
    }
    for v in [t.calibrated, t.calibrated_baseline].into_iter().flatten() {
        if !finite_positive(v) {
            return Err(format!("calibrated threshold {v} is not finite and >= 0"));
        }
    }
    if let Some(j) = &t.joints {
        if j.len() != JOINTS || j.iter().any(|v| !finite_positive(*v)) {
            return Err("per-joint thresholds must be 13 finite values >= 0".into());
        }
    }
    Ok(())
}

pub(crate) fn network_gwr(net: Network, what: &str) -> std::result::Result<Gwr, String> {
    match net {
        Network::Gwr(g) => Ok(g),
        other => Err(format!(
            "{what} must be a GWR, found {}",
            GrowingNetwork::kind(&other).name()
        )),
    }
}

pub(crate) fn network_gamma(net: Network, what: &str) -> std::result::Result<GammaGwr, String> {
    match net {
        Network::GammaGwr(g) => Ok(g),
        other => Err(format!(
            "{what} must be a Gamma-GWR, found {}",
            GrowingNetwork::kind(&other).name()
        )),
    }
}
