//! Persistence: a trained hierarchy as one versioned MessagePack file.
//!
//! The file holds a magic string, the format version, the architecture config, the pose dimension, both
//! scalers, the class names, the top layer's label table and, per layer, the layer's som-core network
//! snapshot (itself versioned and validated by som-core). Loading checks the magic and the version first,
//! then re-validates the config, every network, and that every dimension, node count and class count agrees
//! with what the config implies.

use std::path::Path;

use serde::{Deserialize, Serialize};
use som_core::{GrowingNetwork, Network};

use crate::config::ArchitectureConfig;
use crate::error::{HierarchyError, Result, SnapshotError};
use crate::labels::LabelTable;
use crate::model::{resolve, Hierarchy, Layer};
use crate::normalize::Scaler;

/// The newest model format this build writes and reads: version 4 has the option version 3 did not
/// (`hand_spread`), version 3 those version 2 did not (a layer's `stride`, `motion = "speed"`,
/// `head_relative_hands`). A model is written in the oldest version that holds its options
/// ([`format_version`]), byte for byte as that version was, so builds that know only an older version
/// still read it and refuse, by its version, a model they would misread.
pub const FORMAT_VERSION: u32 = 4;

/// The format of the options before `hand_spread` (see [`FORMAT_VERSION`]); still read and written.
pub const FORMAT_VERSION_3: u32 = 3;

/// The oldest model format this build still reads and writes (see [`FORMAT_VERSION`]).
pub const FORMAT_VERSION_2: u32 = 2;

/// The format a model of `config` is written in: the oldest of [`FORMAT_VERSION_2`],
/// [`FORMAT_VERSION_3`] and [`FORMAT_VERSION`] that has every option it uses.
pub fn format_version(config: &crate::ArchitectureConfig) -> u32 {
    let v3 = config.head_relative_hands
        || config.motion != crate::MotionEncoding::Difference
        || config.layers.iter().any(|l| l.stride != 1);
    if config.hand_spread > 0 {
        FORMAT_VERSION
    } else if v3 {
        FORMAT_VERSION_3
    } else {
        FORMAT_VERSION_2
    }
}

/// The magic string at the head of every model file.
pub const MAGIC: &str = "hierarchy/model";

#[derive(Serialize, Deserialize)]
struct LayerFile {
    name: String,
    network: Vec<u8>,
}

#[derive(Serialize, Deserialize)]
struct ModelFile {
    magic: String,
    format_version: u32,
    config: ArchitectureConfig,
    pose_dim: usize,
    pose_scaler: Scaler,
    motion_scaler: Scaler,
    class_names: Vec<String>,
    labels: LabelTable,
    layers: Vec<LayerFile>,
}

impl Hierarchy {
    /// Encodes the model as one versioned MessagePack document.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let mut layers = Vec::with_capacity(self.layers.len());
        for l in &self.layers {
            let network = l
                .network
                .to_snapshot()
                .map_err(|e| SnapshotError::Network {
                    layer: l.name.clone(),
                    source: e,
                })?;
            layers.push(LayerFile {
                name: l.name.clone(),
                network,
            });
        }
        let file = ModelFile {
            magic: MAGIC.into(),
            format_version: format_version(&self.config),
            config: self.config.clone(),
            pose_dim: self.pose_dim,
            pose_scaler: self.pose_scaler.clone(),
            motion_scaler: self.motion_scaler.clone(),
            class_names: self.class_names.clone(),
            labels: self.labels.clone(),
            layers,
        };
        rmp_serde::to_vec_named(&file)
            .map(som_core::persist::seal)
            .map_err(|e| SnapshotError::Encode(e.to_string()).into())
    }

    /// Decodes and validates a model.
    pub fn from_bytes(bytes: &[u8]) -> Result<Hierarchy> {
        let (document, integrity) =
            som_core::persist::unseal(bytes).map_err(SnapshotError::from)?;
        match som_core::persist::check_header(document, MAGIC, FORMAT_VERSION) {
            Err(som_core::persist::HeaderError::Version { found, .. })
                if found == FORMAT_VERSION_2 || found == FORMAT_VERSION_3 => {}
            other => other.map_err(SnapshotError::from)?,
        }
        som_core::persist::require_checksum(integrity).map_err(SnapshotError::from)?;
        let file: ModelFile =
            rmp_serde::from_slice(document).map_err(|e| SnapshotError::Decode(e.to_string()))?;
        let invalid = |m: String| HierarchyError::from(SnapshotError::Invalid(m));
        file.config
            .validate()
            .map_err(|e| invalid(format!("config: {e}")))?;
        if file.format_version != format_version(&file.config) {
            return Err(invalid(format!(
                "format version {} for a model whose options need version {}",
                file.format_version,
                format_version(&file.config)
            )));
        }
        if file.pose_dim == 0 {
            return Err(invalid("pose dimension 0".into()));
        }
        for (on, key) in [
            (file.config.head_relative_hands, "head_relative_hands"),
            (file.config.hand_spread > 0, "hand_spread"),
        ] {
            if on && !crate::scaling::is_body_width(file.pose_dim) {
                return Err(invalid(format!(
                    "{key} with a pose of {} values (39 or 45 expected)",
                    file.pose_dim
                )));
            }
        }
        let feature_dim = crate::scaling::feature_dim(&file.config, file.pose_dim);
        file.pose_scaler
            .validate(feature_dim)
            .map_err(|m| invalid(format!("pose {m}")))?;
        let motion_dim = file.config.motion.dim(feature_dim).ok_or_else(|| {
            invalid(format!(
                "motion \"speed\" with a pose of {feature_dim} values (not a multiple of 3)"
            ))
        })?;
        file.motion_scaler
            .validate(motion_dim)
            .map_err(|m| invalid(format!("motion {m}")))?;
        let order = file.config.order()?;
        let resolved = resolve(&file.config, feature_dim)?;
        if file.layers.len() != order.len() {
            return Err(invalid(format!(
                "{} layer networks for {} layers",
                file.layers.len(),
                order.len()
            )));
        }
        let mut layers = Vec::with_capacity(order.len());
        for ((lf, &ci), (sources, frame_dim, input_dim, start)) in
            file.layers.iter().zip(&order).zip(resolved)
        {
            let lc = &file.config.layers[ci];
            if lf.name != lc.name {
                return Err(invalid(format!(
                    "layer '{}' stored where '{}' belongs",
                    lf.name, lc.name
                )));
            }
            let network =
                Network::from_snapshot(&lf.network).map_err(|e| SnapshotError::Network {
                    layer: lf.name.clone(),
                    source: e,
                })?;
            if network.kind() != lc.network.kind() {
                return Err(invalid(format!(
                    "layer '{}' holds a {} network, its config says {}",
                    lf.name,
                    network.kind().name(),
                    lc.network.kind().name()
                )));
            }
            if network.dim() != input_dim {
                return Err(invalid(format!(
                    "layer '{}' network has dimension {}, the architecture implies {input_dim}",
                    lf.name,
                    network.dim()
                )));
            }
            layers.push(Layer {
                name: lf.name.clone(),
                weights: crate::model::layer_weights(lc),
                sources,
                window: lc.window,
                stride: lc.stride,
                pool: lc.pool,
                network,
                frame_dim,
                input_dim,
                start,
            });
        }
        let top_nodes = layers.last().map_or(0, |l| l.network.node_count());
        file.labels
            .validate(top_nodes, file.class_names.len())
            .map_err(invalid)?;
        Ok(Hierarchy {
            config: file.config,
            pose_dim: file.pose_dim,
            pose_scaler: file.pose_scaler,
            motion_scaler: file.motion_scaler,
            layers,
            labels: file.labels.finish(),
            class_names: file.class_names,
        })
    }

    /// Writes the model to a file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let bytes = self.to_bytes()?;
        som_core::persist::write_atomic(path, &bytes).map_err(|source| HierarchyError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Reads a model from a file.
    pub fn load(path: impl AsRef<Path>) -> Result<Hierarchy> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| HierarchyError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Hierarchy::from_bytes(&bytes)
    }
}
