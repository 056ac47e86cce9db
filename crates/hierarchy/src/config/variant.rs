//! The variant language of the recognition protocols' candidate grid: changes to an architecture written as
//! `+`-separated tokens (`torso+online+cap2+d0.8`), so that a grid of candidates (and `SOM_RECOG_GRID` for
//! exploration) is one line each. [`variant`] applies them in order and validates the result.

use som_core::{NetworkKind, NetworkParams};

use super::ArchitectureConfig;
use crate::error::ConfigError;

/// Every GWR-type activity threshold moved in the distance domain: a_T = exp(-d_T) with d_T divided by
/// `scale` (scale > 1: towards 1, more nodes).
pub fn scale_thresholds(config: &ArchitectureConfig, scale: f64) -> ArchitectureConfig {
    // Moves every GWR-type activity threshold towards 1 (scale > 1: more nodes) or towards 0 in the
    // distance domain: a_T = exp(-d_T) with d_T divided by `scale`.
    let mut c = config.clone();
    if scale == 1.0 {
        // exp(-(-ln a)) is not always a to the bit (0.35 is not): 1 leaves every threshold as it is.
        return c;
    }
    for l in &mut c.layers {
        if let Some(a) = activity_threshold_mut(&mut l.network) {
            let d = -a.ln();
            *a = (-d / scale).exp().clamp(1e-6, 1.0);
        }
    }
    c
}

/// The activity threshold a_T of a GWR or Gamma-GWR layer's network (None for GNG).
pub fn activity_threshold_mut(p: &mut NetworkParams) -> Option<&mut f64> {
    match p {
        NetworkParams::Gwr(g) => Some(&mut g.activity_threshold),
        NetworkParams::GammaGwr(g) => Some(&mut g.gwr.activity_threshold),
        NetworkParams::Gng(_) => None,
    }
}

/// Layer-1 layers (those reading only `pose` and `motion`) trained on every `first`-th input row, higher
/// layers on every `rest`-th; Gamma-GWR layers keep theirs (they must see consecutive frames).
pub fn with_subsample(
    config: &ArchitectureConfig,
    first: usize,
    rest: usize,
) -> ArchitectureConfig {
    let mut c = config.clone();
    for l in &mut c.layers {
        if l.network.kind() == NetworkKind::GammaGwr {
            continue;
        }
        let layer1 = l.inputs.iter().all(|i| i == "pose" || i == "motion");
        l.subsample = if layer1 { first } else { rest };
    }
    c
}

/// Applies a candidate spec to `base`: `+`-separated tokens, applied in order.
/// - `preset`: no change; `dX`: every GWR distance threshold (-ln a_T) times X;
/// - `at:LAYER=A`: that layer's a_T; `ep12=E`: epochs of layers 1-2; `epsts=E`: epochs of the top layer;
/// - `stsQ` (`sts1`, `sts3`, ...): the top layer's window q; `zscore`/`minmax`: normalisation; `online`/`frozen`:
///   labelling; `hist`: sequences labelled by summed label histograms; `robust`: 1st-99th percentile
///   min-max; `lagX`: motion over X frames; `mw=X`: the top
///   layer's weight on its motion inputs; `lrX`/`nlrX`: GWR BMU / neighbour learning rate; `hX`: GWR firing threshold h_T;
///   `hands`: both hands relative to the head appended to every frame
///   ([`ArchitectureConfig::head_relative_hands`]); `spreadW`: each hand coordinate's spread over the
///   last W frames appended to every frame ([`ArchitectureConfig::hand_spread`]); `speed`: the motion stream carries one speed per joint ([`crate::MotionEncoding::Speed`]);
///   `strideX`: every layer with a window of more than one vector takes every X-th frame into it
///   ([`crate::LayerConfig::stride`]); `ststrideX`: the top layer's stride only; `capX`: node caps times X; `gng`: GNG layers (one insertion every 100 inputs); `subA/B`: layer-1 /
///   higher-layer subsampling; `mirror`: no change to the architecture, the protocol adds mirrored
///   training copies (bench-eval's recognition protocols); `feet`: no change to the architecture either,
///   the candidate reads both feet beside the 13 joints (`crate::select::Candidate::feet`); `torso`: every frame divided by its torso length, by the
///   hierarchy itself ([`ArchitectureConfig::torso_scaling`]).
pub fn variant(base: &ArchitectureConfig, spec: &str) -> Result<ArchitectureConfig, ConfigError> {
    let mut c = base.clone();
    let num = |t: &str, p: &str| -> Result<f64, ConfigError> {
        t[p.len()..]
            .parse::<f64>()
            .map_err(|error| ConfigError::VariantNumber {
                token: t.to_string(),
                error,
            })
    };
    for t in spec.split('+').map(str::trim).filter(|t| !t.is_empty()) {
        let top = c
            .layers
            .iter()
            .position(|l| l.inputs.len() > 1)
            .unwrap_or(c.layers.len() - 1);
        match t {
            "preset" | "mirror" | "feet" => {}
            "torso" => c.torso_scaling = true,
            "zscore" => c.normalization = crate::config::Normalization::ZScore,
            "minmax" => c.normalization = crate::config::Normalization::MinMax,
            "online" => c.labelling = crate::config::Labelling::Online,
            "frozen" => c.labelling = crate::config::Labelling::Frozen,
            "gng" => c = c.with_gng_layers(100),
            "hist" => c.sequence_vote = crate::SequenceVote::Histograms,
            "robust" => c.normalization = crate::config::Normalization::RobustMinMax,
            "speed" => c.motion = crate::config::MotionEncoding::Speed,
            "hands" => c.head_relative_hands = true,
            _ if t.starts_with("lag") => c.motion_lag = num(t, "lag")? as usize,
            _ if t.starts_with("spread") => c.hand_spread = num(t, "spread")? as usize,
            _ if t.starts_with("mw=") => {
                // The top layer's factor on its motion-side inputs (inputs whose name has "motion").
                let w = num(t, "mw=")?;
                let l = &mut c.layers[top];
                l.input_weights = l
                    .inputs
                    .iter()
                    .map(|i| if i.contains("motion") { w } else { 1.0 })
                    .collect();
            }
            _ if t.starts_with("ststride") => {
                // The top layer's stride only: its window reaches further back at the same cost. A top
                // layer without a window (architecture B's) is left as it is, so that the candidate is
                // the one without the token (and the memo serves its training).
                let s = num(t, "ststride")?;
                if s < 1.0 || s.fract() != 0.0 {
                    return Err(ConfigError::VariantToken(t.to_string()));
                }
                if c.layers[top].window > 1 {
                    c.layers[top].stride = s as usize;
                }
            }
            _ if t.starts_with("sts") => {
                // The top layer's window, in vectors of its inputs (`sts1`: no temporal context).
                let q = num(t, "sts")?;
                if q < 1.0 || q.fract() != 0.0 {
                    return Err(ConfigError::VariantToken(t.to_string()));
                }
                c.layers[top].window = q as usize;
            }
            _ if t.starts_with("stride") => {
                // Every windowed layer's stride (a dilation of its window).
                let s = num(t, "stride")?;
                if s < 1.0 || s.fract() != 0.0 {
                    return Err(ConfigError::VariantToken(t.to_string()));
                }
                for l in c.layers.iter_mut().filter(|l| l.window > 1) {
                    l.stride = s as usize;
                }
            }
            _ if t.starts_with("at:") => {
                let (layer, v) = t[3..]
                    .split_once('=')
                    .ok_or_else(|| ConfigError::VariantToken(t.to_string()))?;
                let v: f64 = v.parse().map_err(|error| ConfigError::VariantTokenNumber {
                    token: t.to_string(),
                    error,
                })?;
                let l = c
                    .layer_mut(layer)
                    .ok_or_else(|| ConfigError::VariantLayer(layer.to_string()))?;
                if let Some(a) = activity_threshold_mut(&mut l.network) {
                    *a = v;
                }
            }
            _ if t.starts_with("ep12=") => {
                let e = num(t, "ep12=")? as usize;
                for (i, l) in c.layers.iter_mut().enumerate() {
                    if i != top {
                        l.epochs = e;
                    }
                }
            }
            _ if t.starts_with("epsts=") => c.layers[top].epochs = num(t, "epsts=")? as usize,
            _ if t.starts_with("sub") => {
                let (x, y) = t[3..]
                    .split_once('/')
                    .ok_or_else(|| ConfigError::VariantToken(t.to_string()))?;
                let x = x.parse().map_err(ConfigError::VariantInteger)?;
                c = with_subsample(&c, x, y.parse().map_err(ConfigError::VariantInteger)?);
            }
            _ if t.starts_with("cap") => {
                let x = num(t, "cap")?;
                for l in &mut c.layers {
                    let n = ((l.network.max_nodes() as f64) * x).round().max(2.0) as usize;
                    match &mut l.network {
                        NetworkParams::Gwr(g) => g.max_nodes = n,
                        NetworkParams::GammaGwr(g) => g.gwr.max_nodes = n,
                        NetworkParams::Gng(g) => g.max_nodes = n,
                    }
                }
            }
            _ if t.starts_with("nlr")
                || t.starts_with("lr")
                || t.starts_with('h')
                || t.starts_with('d') =>
            {
                let (p, x) = if let Some(r) = t.strip_prefix("nlr") {
                    ("nlr", r)
                } else if let Some(r) = t.strip_prefix("lr") {
                    ("lr", r)
                } else {
                    t.split_at(1)
                };
                let x: f64 = x.parse().map_err(|error| ConfigError::VariantTokenNumber {
                    token: t.to_string(),
                    error,
                })?;
                if p == "d" {
                    c = scale_thresholds(&c, 1.0 / x);
                    continue;
                }
                for l in &mut c.layers {
                    let g = match &mut l.network {
                        NetworkParams::Gwr(g) => g,
                        NetworkParams::GammaGwr(g) => &mut g.gwr,
                        NetworkParams::Gng(_) => continue,
                    };
                    match p {
                        "nlr" => g.neighbor_learning_rate = x,
                        "lr" => g.bmu_learning_rate = x,
                        _ => g.firing_threshold = x,
                    }
                }
            }
            _ => return Err(ConfigError::UnknownVariantToken(t.to_string())),
        }
    }
    c.validate().map_err(|e| ConfigError::Variant {
        spec: spec.to_string(),
        error: Box::new(e),
    })?;
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_apply_their_tokens() {
        let base = ArchitectureConfig::architecture_a();
        let v = variant(&base, "online+sts1+cap2+at:pose1=0.5").unwrap();
        assert_eq!(v.labelling, crate::config::Labelling::Online);
        assert_eq!(v.layer("sts").unwrap().window, 1);
        assert_eq!(
            v.layer("pose1").unwrap().network.max_nodes(),
            2 * base.layer("pose1").unwrap().network.max_nodes()
        );
        match &v.layer("pose1").unwrap().network {
            NetworkParams::Gwr(g) => assert_eq!(g.activity_threshold, 0.5),
            other => panic!("not GWR: {other:?}"),
        }
        assert!(variant(&base, "nonsense").is_err());
        // The top layer's window and stride, and only the top layer's.
        let v = variant(&base, "sts5+ststride60").unwrap();
        let top = v.layers.last().unwrap();
        assert_eq!((top.window, top.stride, top.span()), (5, 60, 241));
        for (a, b) in v.layers.iter().zip(&base.layers).take(v.layers.len() - 1) {
            assert_eq!((a.window, a.stride), (b.window, b.stride), "{}", a.name);
        }
        assert_eq!(
            variant(&base, "stride2+ststride9")
                .unwrap()
                .layers
                .last()
                .unwrap()
                .stride,
            9
        );
        let b = ArchitectureConfig::architecture_b();
        assert_eq!(b.layer("integration").unwrap().window, 1);
        assert_eq!(variant(&b, "ststride60").unwrap(), b);
    }

    #[test]
    fn bad_tokens_are_named() {
        let base = ArchitectureConfig::architecture_a();
        let message = |spec: &str| variant(&base, spec).unwrap_err().to_string();
        assert_eq!(message("nonsense"), "unknown variant token nonsense");
        assert_eq!(message("capx"), "bad number in variant token capx");
        assert_eq!(message("at:pose1"), "bad token at:pose1");
        assert_eq!(message("at:nowhere=0.5"), "no layer nowhere");
        assert_eq!(message("sub4/x"), "invalid digit found in string");
        assert_eq!(message("ststride0"), "bad token ststride0");
        assert_eq!(message("ststride2.5"), "bad token ststride2.5");
        assert_eq!(message("sts0"), "bad token sts0");
        assert_eq!(message("stsx"), "bad number in variant token stsx");
        assert!(message("at:pose1=2").starts_with("variant at:pose1=2: layer 'pose1': "));
    }
}
