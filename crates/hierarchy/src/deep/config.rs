//! The deep architecture file: image size, the patch layers of both pathways, the STS layer and training.
//!
//! Every key has a default, so an empty file is the default architecture. TOML:
//! ```toml
//! width = 60                 # pixels; frames are resized to this before they enter (the protocols do it)
//! height = 48
//! seed = 0                   # patch sampling, shuffling and network initialisation
//! [[pose_layers]]            # ventral pathway, on frames; one table per layer, bottom first
//! patch_size = 4
//! stride = 2
//! max_nodes = 48
//! [[pose_layers]]
//! patch_size = 3
//! stride = 2
//! [[motion_layers]]          # dorsal pathway, on absolute frame differences
//! patch_size = 4
//! stride = 2
//! [[motion_layers]]
//! patch_size = 3
//! stride = 2
//! [sts]
//! context_depth = 2          # K: a neuron is activated by the last K + 1 samples
//! max_nodes = 1500
//! ```
//! Patch sizes, strides and layer counts are not stated in the chapter (nor in Parisi et al. 2017); the
//! defaults were chosen on training data of the synthetic generator so that a 60 x 48 silhouette (180 x 144
//! downscaled by 3) shrinks to a 23 x 29 map after the first layer and an 11 x 14 map after the second.

use serde::{Deserialize, Serialize};
use som_core::{GammaGwrParams, GwrParams};

use super::error::DeepConfigError;

/// One patch layer: a Gamma-GWR (K = 0) over patches of its input map, followed by MAX pooling (Eq. 10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PatchLayerConfig {
    /// Side of the square patches, in units of the input map. Default 4 (first layer).
    pub patch_size: usize,
    /// Distance between the top-left corners of neighbouring patches. Default 2.
    pub stride: usize,
    /// The network's node cap. Default 48 (small networks keep the patch scan cheap).
    pub max_nodes: usize,
    /// a_T, on the root-mean-square distance per patch value (inputs are divided by the patch side so the
    /// threshold holds for any patch size). Default 0.9: a new prototype when a patch differs from its BMU
    /// by more than about 0.1 per pixel.
    pub activity_threshold: f64,
    /// h_T. Default 0.1 (Marsland 2002).
    pub firing_threshold: f64,
    /// eps_b. Default 0.1.
    pub bmu_learning_rate: f64,
    /// eps_n. Default 0.01.
    pub neighbor_learning_rate: f64,
    /// Patches drawn at random from each training frame (training only; inference pools every patch).
    /// Default 12.
    pub patches_per_frame: usize,
    /// Epochs of batch training over the drawn patches. Default 2.
    pub epochs: usize,
}

impl Default for PatchLayerConfig {
    fn default() -> Self {
        Self {
            patch_size: 4,
            stride: 2,
            max_nodes: 48,
            activity_threshold: 0.9,
            firing_threshold: 0.1,
            bmu_learning_rate: 0.1,
            neighbor_learning_rate: 0.01,
            patches_per_frame: 12,
            epochs: 2,
        }
    }
}

impl PatchLayerConfig {
    /// A layer with the given patch side and stride and the other defaults.
    pub fn new(patch_size: usize, stride: usize) -> Self {
        Self {
            patch_size,
            stride,
            ..Self::default()
        }
    }

    /// The som-core parameters of this layer's network (a Gamma-GWR with K = 0).
    pub fn network_params(&self) -> GammaGwrParams {
        GammaGwrParams::from_gwr(
            GwrParams::new(self.max_nodes)
                .activity_threshold(self.activity_threshold)
                .firing_threshold(self.firing_threshold)
                .bmu_learning_rate(self.bmu_learning_rate)
                .neighbor_learning_rate(self.neighbor_learning_rate),
            0,
        )
    }
}

/// The STS layer: a Gamma-GWR over the concatenated pooled maps of both pathways, carrying the labels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StsConfig {
    /// K, the number of context levels: a neuron responds to the last K + 1 samples. Default 2.
    pub context_depth: usize,
    /// beta of the context recursion. Default 0.7.
    pub beta: f64,
    /// Node cap. Default 1500.
    pub max_nodes: usize,
    /// a_T on the root-mean-square distance (inputs are divided by the square root of their dimension).
    /// Default 0.92.
    pub activity_threshold: f64,
    /// h_T. Default 0.1.
    pub firing_threshold: f64,
    /// eps_b. Default 0.1.
    pub bmu_learning_rate: f64,
    /// eps_n. Default 0.01.
    pub neighbor_learning_rate: f64,
    /// Epochs of batch training. Default 3.
    pub epochs: usize,
    /// Passes over each sequence given to [`super::DeepModel::learn_sequence`]. Default 3.
    pub incremental_epochs: usize,
}

impl Default for StsConfig {
    fn default() -> Self {
        Self {
            context_depth: 2,
            beta: 0.7,
            max_nodes: 1500,
            activity_threshold: 0.92,
            firing_threshold: 0.1,
            bmu_learning_rate: 0.1,
            neighbor_learning_rate: 0.01,
            epochs: 3,
            incremental_epochs: 3,
        }
    }
}

impl StsConfig {
    /// The som-core parameters of the STS network.
    pub fn network_params(&self) -> GammaGwrParams {
        GammaGwrParams::from_gwr(
            GwrParams::new(self.max_nodes)
                .activity_threshold(self.activity_threshold)
                .firing_threshold(self.firing_threshold)
                .bmu_learning_rate(self.bmu_learning_rate)
                .neighbor_learning_rate(self.neighbor_learning_rate),
            self.context_depth,
        )
        .beta(self.beta)
    }
}

/// The whole deep architecture. `Default`: 60 x 48 frames, two layers per pathway (patch 4 stride 2, then
/// patch 3 stride 2), STS with K = 2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeepConfig {
    /// Frame width in pixels. Default 60.
    pub width: usize,
    /// Frame height in pixels. Default 48.
    pub height: usize,
    /// Seed of patch sampling, shuffling and initialisation. Default 0.
    pub seed: u64,
    /// The pose (ventral) pathway's layers, bottom first.
    pub pose_layers: Vec<PatchLayerConfig>,
    /// The motion (dorsal) pathway's layers, bottom first.
    pub motion_layers: Vec<PatchLayerConfig>,
    /// The integration layer.
    pub sts: StsConfig,
}

impl Default for DeepConfig {
    fn default() -> Self {
        let layers = vec![PatchLayerConfig::new(4, 2), PatchLayerConfig::new(3, 2)];
        Self {
            width: 60,
            height: 48,
            seed: 0,
            pose_layers: layers.clone(),
            motion_layers: layers,
            sts: StsConfig::default(),
        }
    }
}

/// The shape of one layer's input and output maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayerShape {
    /// Input map (height, width).
    pub input: (usize, usize),
    /// Output map (height, width): the patch grid, one pooled value per patch.
    pub output: (usize, usize),
    /// The receptive field of one output value in image pixels (its side).
    pub receptive_field: usize,
}

impl DeepConfig {
    /// Parses and checks a TOML architecture file.
    pub fn from_toml_str(text: &str) -> Result<Self, DeepConfigError> {
        let config: DeepConfig =
            toml::from_str(text).map_err(|e| DeepConfigError::Toml(e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// The configuration as TOML text.
    pub fn to_toml_string(&self) -> Result<String, DeepConfigError> {
        toml::to_string(self).map_err(|e| DeepConfigError::Toml(e.to_string()))
    }

    /// The layers of a pathway (`false` = pose, `true` = motion).
    pub fn pathway(&self, motion: bool) -> &[PatchLayerConfig] {
        if motion {
            &self.motion_layers
        } else {
            &self.pose_layers
        }
    }

    /// The map shapes along a pathway, bottom first.
    pub fn shapes(&self, motion: bool) -> Result<Vec<LayerShape>, DeepConfigError> {
        let pathway = if motion { "motion" } else { "pose" };
        let (mut h, mut w) = (self.height, self.width);
        let mut field = 1;
        let mut jump = 1;
        let mut out = Vec::new();
        for (layer, l) in self.pathway(motion).iter().enumerate() {
            if l.patch_size == 0 {
                return Err(DeepConfigError::PatchSize {
                    pathway,
                    layer,
                    value: 0,
                });
            }
            if l.stride == 0 {
                return Err(DeepConfigError::Stride {
                    pathway,
                    layer,
                    value: 0,
                });
            }
            if l.patch_size > h || l.patch_size > w {
                return Err(DeepConfigError::PatchTooLarge {
                    pathway,
                    layer,
                    size: l.patch_size,
                    height: h,
                    width: w,
                });
            }
            let output = (
                (h - l.patch_size) / l.stride + 1,
                (w - l.patch_size) / l.stride + 1,
            );
            field += (l.patch_size - 1) * jump;
            jump *= l.stride;
            out.push(LayerShape {
                input: (h, w),
                output,
                receptive_field: field,
            });
            (h, w) = output;
        }
        Ok(out)
    }

    /// The length of a pathway's output vector (its last pooled map, flattened).
    pub fn pathway_dim(&self, motion: bool) -> Result<usize, DeepConfigError> {
        let shapes = self.shapes(motion)?;
        Ok(shapes.last().map_or(0, |s| s.output.0 * s.output.1))
    }

    /// The STS input dimension: both pathways' output lengths.
    pub fn sts_dim(&self) -> Result<usize, DeepConfigError> {
        Ok(self.pathway_dim(false)? + self.pathway_dim(true)?)
    }

    /// Checks every rule; returns the first broken one.
    pub fn validate(&self) -> Result<(), DeepConfigError> {
        if !(1..=4096).contains(&self.width) || !(1..=4096).contains(&self.height) {
            return Err(DeepConfigError::ImageSize {
                width: self.width,
                height: self.height,
            });
        }
        for motion in [false, true] {
            let pathway = if motion { "motion" } else { "pose" };
            let layers = self.pathway(motion);
            if layers.is_empty() {
                return Err(DeepConfigError::NoLayers { pathway });
            }
            self.shapes(motion)?;
            for (layer, l) in layers.iter().enumerate() {
                if l.patches_per_frame == 0 {
                    return Err(DeepConfigError::PatchesPerFrame { pathway, layer });
                }
                if l.epochs == 0 {
                    return Err(DeepConfigError::Epochs {
                        what: format!("{pathway} layer {layer} epochs"),
                    });
                }
                l.network_params()
                    .check()
                    .map_err(|source| DeepConfigError::Network {
                        what: format!("{pathway} layer {layer}"),
                        source,
                    })?;
            }
        }
        if self.sts.epochs == 0 {
            return Err(DeepConfigError::Epochs {
                what: "sts epochs".into(),
            });
        }
        if self.sts.incremental_epochs == 0 {
            return Err(DeepConfigError::Epochs {
                what: "sts incremental_epochs".into(),
            });
        }
        self.sts
            .network_params()
            .check()
            .map_err(|source| DeepConfigError::Network {
                what: "sts".into(),
                source,
            })?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_shapes_grow_the_receptive_field() {
        let c = DeepConfig::default();
        c.validate().unwrap();
        let s = c.shapes(false).unwrap();
        assert_eq!(s[0].output, (23, 29));
        assert_eq!(s[1].output, (11, 14));
        assert_eq!(s[0].receptive_field, 4);
        assert_eq!(s[1].receptive_field, 8);
        assert_eq!(c.sts_dim().unwrap(), 2 * 11 * 14);
    }

    #[test]
    fn toml_round_trip_and_unknown_keys() {
        let c = DeepConfig::default();
        let text = c.to_toml_string().unwrap();
        assert_eq!(DeepConfig::from_toml_str(&text).unwrap(), c);
        assert_eq!(DeepConfig::from_toml_str("").unwrap(), c);
        assert!(matches!(
            DeepConfig::from_toml_str("widht = 3"),
            Err(DeepConfigError::Toml(_))
        ));
    }
}
