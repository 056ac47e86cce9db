//! Model files: one versioned MessagePack document (`rmp_serde::to_vec_named`) with a checksum trailer
//! (`som_core::persist`), holding the parameters, the unit, the normalisation, the thresholds, the stored
//! trajectories, the enrolment and the four networks, each as a `som-core` snapshot (which
//! validates itself on load). Loading checks the magic string and the version first, then every network, then
//! the model's consistency (dimensions, K, finite thresholds), so a model that loads is usable.

use serde::{Deserialize, Serialize};
use som_core::Network;

use crate::error::{AssessError, Result};
use crate::model::{network_gamma, network_gwr, validate, AssessmentModel, Enrolment, Thresholds};
use crate::normalise::Normaliser;
use crate::params::AssessParams;
use crate::trajectory::Trajectory;

/// The model format this build writes and reads.
pub const FORMAT_VERSION: u32 = 3;
/// The magic string at the head of every model file.
pub const MAGIC: &str = "assess/model";

#[derive(Serialize, Deserialize)]
struct ModelFile {
    magic: String,
    format_version: u32,
    params: AssessParams,
    unit: String,
    normaliser: Normaliser,
    thresholds: Thresholds,
    pose_network: Vec<u8>,
    motion_network: Vec<u8>,
    integration_network: Vec<u8>,
    baseline_network: Vec<u8>,
    #[serde(default)]
    trajectories: Vec<Trajectory>,
    #[serde(default)]
    enrolment: Option<Enrolment>,
}

impl AssessmentModel {
    /// Encodes the model as a versioned MessagePack file.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let file = ModelFile {
            magic: MAGIC.to_string(),
            format_version: FORMAT_VERSION,
            params: self.params.clone(),
            unit: self.unit.clone(),
            normaliser: self.normaliser.clone(),
            thresholds: self.thresholds.clone(),
            pose_network: Network::Gwr(self.pose_net.clone()).to_snapshot()?,
            motion_network: Network::Gwr(self.motion_net.clone()).to_snapshot()?,
            integration_network: Network::GammaGwr(self.integration.clone()).to_snapshot()?,
            baseline_network: Network::GammaGwr(self.baseline.clone()).to_snapshot()?,
            trajectories: self.trajectories.clone(),
            enrolment: self.enrolment.clone(),
        };
        rmp_serde::to_vec_named(&file)
            .map(som_core::persist::seal)
            .map_err(|e| AssessError::Encode(e.to_string()))
    }

    /// Decodes and validates a model file.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let (document, integrity) = som_core::persist::unseal(bytes)?;
        som_core::persist::check_header(document, MAGIC, FORMAT_VERSION)?;
        som_core::persist::require_checksum(integrity)?;
        let file: ModelFile =
            rmp_serde::from_slice(document).map_err(|e| AssessError::Decode(e.to_string()))?;
        let model = AssessmentModel {
            pose_net: network_gwr(Network::from_snapshot(&file.pose_network)?, "pose network")
                .map_err(AssessError::Invalid)?,
            motion_net: network_gwr(
                Network::from_snapshot(&file.motion_network)?,
                "motion network",
            )
            .map_err(AssessError::Invalid)?,
            integration: network_gamma(
                Network::from_snapshot(&file.integration_network)?,
                "integration network",
            )
            .map_err(AssessError::Invalid)?,
            baseline: network_gamma(
                Network::from_snapshot(&file.baseline_network)?,
                "baseline network",
            )
            .map_err(AssessError::Invalid)?,
            params: file.params,
            unit: file.unit,
            normaliser: file.normaliser,
            thresholds: file.thresholds,
            trajectories: file.trajectories,
            enrolment: file.enrolment,
            contexts: Default::default(),
            trajectory_index: Default::default(),
        };
        validate(&model).map_err(AssessError::Invalid)?;
        Ok(model)
    }
}
