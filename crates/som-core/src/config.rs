//! A flat, file-friendly description of any network: what a TOML or JSON config names.
//!
//! ```toml
//! network = "gamma-gwr"
//! max_nodes = 2000
//! activity_threshold = 0.76
//! context_depth = 2
//! ```
//! Every field but `network` is optional and falls back to the network's documented default, except
//! `max_nodes`, which must be given. A field that does not apply to the named network is an error, and
//! so is an unknown field, so a typo never passes silently.

use serde::{Deserialize, Serialize};

use crate::gamma_gwr::{ContextRule, GammaGwrParams};
use crate::gng::GngParams;
use crate::gwr::{EdgeAging, GwrParams, Habituation, Init, Pruning};
use crate::network::{NetworkKind, NetworkParams};

/// Why a config does not describe a valid network.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The node cap is missing.
    #[error("max_nodes must be given explicitly (the network grows up to it)")]
    MissingMaxNodes,
    /// A field that the named network does not have.
    #[error("'{field}' does not apply to network '{network}'")]
    NotApplicable {
        /// The field.
        field: &'static str,
        /// The network.
        network: &'static str,
    },
    /// A closed-form habituation constant given without `habituation = "closed-form"`.
    #[error("'{field}' applies only with habituation = \"closed-form\"")]
    OnlyWithClosedForm {
        /// The field.
        field: &'static str,
    },
    /// A file holds another network than the one expected there.
    #[error("network = \"{found}\" where a {expected} is expected")]
    WrongNetwork {
        /// The network expected.
        expected: &'static str,
        /// The network named.
        found: &'static str,
    },
    /// A parameter rule is broken.
    #[error(transparent)]
    Params(#[from] crate::error::ParamError),
}

/// Declares [`NetworkConfig`] and everything derived from its field list, from one table. Each entry
/// is a parameter's doc line (also its `--help`), optional extra clap arguments (`#[arg(...)]`), its
/// name and type, the networks it applies to and how it maps to the parameter structs:
///
/// - `[gwr]`: GWR and Gamma-GWR, the field of that name in [`GwrParams`] (Gamma-GWR's `gwr` part);
///   `[gamma]`: Gamma-GWR only, in [`GammaGwrParams`]; `[gng]`: GNG, in [`GngParams`];
/// - `field`: the struct field of the same name and type; `optional`: the same where the struct's field
///   is itself an `Option`; `by_hand`: mapped in [`NetworkConfig::from_params`] /
///   [`NetworkConfig::to_params`] themselves (`network`, and the habituation rule with its constants).
///
/// It writes the struct (serde and clap attributes), [`NetworkConfig::field_names`],
/// [`NetworkConfig::field_names_for`], [`NetworkConfig::overlay`], the field-by-field halves of the
/// conversion and the "does not apply" check.
macro_rules! network_config {
    // One field's conversion, from the parameter struct of `$want` (`@from`) or into it (`@to`).
    (@from field [$($t:ident)*] $want:ident $c:ident $p:ident $f:ident) => {
        network_config!(@if $want [$($t)*] { $c.$f = Some($p.$f.clone()); });
    };
    (@from optional [$($t:ident)*] $want:ident $c:ident $p:ident $f:ident) => {
        network_config!(@if $want [$($t)*] { $c.$f = $p.$f.clone(); });
    };
    (@to field [$($t:ident)*] $want:ident $c:ident $p:ident $f:ident) => {
        network_config!(@if $want [$($t)*] { if let Some(v) = &$c.$f { $p.$f = v.clone(); } });
    };
    (@to optional [$($t:ident)*] $want:ident $c:ident $p:ident $f:ident) => {
        network_config!(@if $want [$($t)*] { if let Some(v) = &$c.$f { $p.$f = Some(v.clone()); } });
    };
    (@$dir:ident by_hand [$($t:ident)*] $want:ident $c:ident $p:ident $f:ident) => {};
    // The code when `$want` is among the tags.
    (@if gwr [gwr $($r:ident)*] { $($code:tt)* }) => { $($code)* };
    (@if gamma [gamma $($r:ident)*] { $($code:tt)* }) => { $($code)* };
    (@if gng [gng $($r:ident)*] { $($code:tt)* }) => { $($code)* };
    (@if $want:ident [$o:ident $($r:ident)*] { $($code:tt)* }) => {
        network_config!(@if $want [$($r)*] { $($code)* });
    };
    (@if $want:ident [] { $($code:tt)* }) => {};
    (
        $(#[$outer:meta])*
        pub struct NetworkConfig {
            $(
                $(#[doc = $doc:literal])+
                $(#[arg($($arg:tt)*)])?
                $f:ident: $ty:ty => [$($t:ident),+] $map:ident;
            )+
        }
    ) => {
        $(#[$outer])*
        #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields)]
        #[cfg_attr(feature = "clap", derive(clap::Args))]
        pub struct NetworkConfig {
            $(
                $(#[doc = $doc])+
                #[serde(skip_serializing_if = "Option::is_none")]
                #[cfg_attr(feature = "clap", arg(long $(, $($arg)*)?))]
                pub $f: Option<$ty>,
            )+
        }

        impl NetworkConfig {
            /// The field names, as written in files, in the struct's order.
            pub fn field_names() -> &'static [&'static str] {
                &[$(stringify!($f)),+]
            }

            /// The fields that apply to `kind`, in the struct's order (`network` and `max_nodes` among
            /// them).
            pub fn field_names_for(kind: NetworkKind) -> Vec<&'static str> {
                let tags: &[&[Tag]] = &[$(&[$(Tag::$t),+]),+];
                Self::field_names()
                    .iter()
                    .zip(tags)
                    .filter(|(_, t)| t.iter().any(|t| t.applies_to(kind)))
                    .map(|(n, _)| *n)
                    .collect()
            }

            /// Fields set in `other` replace those here (command-line flags over a config file).
            pub fn overlay(&mut self, other: &NetworkConfig) {
                $( if other.$f.is_some() { self.$f = other.$f.clone(); } )+
            }

            /// The first field that is set but does not apply to `kind`.
            fn stray_field(&self, kind: NetworkKind) -> Option<&'static str> {
                $(
                    if self.$f.is_some() && ![$(Tag::$t),+].iter().any(|t| t.applies_to(kind)) {
                        return Some(stringify!($f));
                    }
                )+
                None
            }

            /// The fields mapped one to one, from the parameter struct of the tag `$want`.
            fn set_from_gwr(&mut self, p: &GwrParams) {
                $( network_config!(@from $map [$($t)+] gwr self p $f); )+
            }
            fn set_from_gamma(&mut self, p: &GammaGwrParams) {
                $( network_config!(@from $map [$($t)+] gamma self p $f); )+
            }
            fn set_from_gng(&mut self, p: &GngParams) {
                $( network_config!(@from $map [$($t)+] gng self p $f); )+
            }
            /// The fields mapped one to one, into the parameter struct of each tag.
            fn apply_to_gwr(&self, p: &mut GwrParams) {
                $( network_config!(@to $map [$($t)+] gwr self p $f); )+
            }
            fn apply_to_gamma(&self, p: &mut GammaGwrParams) {
                $( network_config!(@to $map [$($t)+] gamma self p $f); )+
            }
            fn apply_to_gng(&self, p: &mut GngParams) {
                $( network_config!(@to $map [$($t)+] gng self p $f); )+
            }
        }
    };
}

/// The networks a [`NetworkConfig`] field applies to (the tags of `network_config!`'s table).
#[allow(non_camel_case_types)]
#[derive(Clone, Copy)]
enum Tag {
    /// GWR and Gamma-GWR (the field is [`GwrParams`]').
    gwr,
    /// Gamma-GWR only.
    gamma,
    /// GNG.
    gng,
}

impl Tag {
    fn applies_to(self, kind: NetworkKind) -> bool {
        matches!(
            (self, kind),
            (Tag::gwr, NetworkKind::Gwr | NetworkKind::GammaGwr)
                | (Tag::gamma, NetworkKind::GammaGwr)
                | (Tag::gng, NetworkKind::Gng)
        )
    }
}

network_config! {
    /// The flat config: the one description of a network's parameters. It is what a TOML or JSON
    /// config names, what an architecture file's layer table holds beside its layer keys, what
    /// `bench-eval train` takes as flags (the same names in kebab case, `--activity-threshold`; with
    /// som-core's `clap` feature this struct is the flag set) and what the Python estimators take as
    /// keyword arguments. Field names are the parameter names of [`GwrParams`], [`GammaGwrParams`] and
    /// [`GngParams`]. Fields that are not set (or do not apply to the network) are left out when it is
    /// written.
    ///
    /// Adding a network parameter: its field in the network's parameter struct (with default, setter
    /// and check) and one entry in this table (its doc line, which is also the flag's help, and the
    /// networks it applies to); every file format, the command line, the conversion both ways and the
    /// errors follow (docs/ARCHITECTURE.md lists the places).
    pub struct NetworkConfig {
        /// Which network: gwr, gamma-gwr or gng (GWR when not given in a file; the command line asks for it).
        network: NetworkKind => [gwr, gamma, gng] by_hand;
        /// The node cap (required): the network grows up to it.
        max_nodes: usize => [gwr, gng] field;
        /// a_T, the activity threshold below which a node is inserted (GWR, Gamma-GWR; default 0.85).
        activity_threshold: f64 => [gwr] field;
        /// h_T, the habituation threshold: a BMU fresher than this is trained instead of split (GWR, Gamma-GWR; default 0.1).
        firing_threshold: f64 => [gwr] field;
        /// eps_b, the BMU's learning rate (default 0.1 GWR, 0.2 GNG).
        bmu_learning_rate: f64 => [gwr, gng] field;
        /// eps_n, the neighbours' learning rate (default 0.01 GWR, 0.006 GNG).
        neighbor_learning_rate: f64 => [gwr, gng] field;
        /// tau_b of the discrete habituation rule (GWR, Gamma-GWR; default 0.3).
        bmu_habituation_rate: f64 => [gwr] field;
        /// tau_n of the discrete habituation rule (GWR, Gamma-GWR; default 0.1).
        neighbor_habituation_rate: f64 => [gwr] field;
        /// kappa of the habituation rule (GWR, Gamma-GWR; default 1.05).
        kappa: f64 => [gwr] field;
        /// The habituation rule: discrete (the chapter's Eq. 2, default) or closed-form (Marsland 2002) (GWR, Gamma-GWR).
        habituation: HabituationForm => [gwr] by_hand;
        /// tau_b of the closed-form habituation (only with habituation = closed-form; default 3.33).
        bmu_tau: f64 => [gwr] by_hand;
        /// tau_n of the closed-form habituation (only with habituation = closed-form; default 14.3).
        neighbor_tau: f64 => [gwr] by_hand;
        /// The age at which an edge is removed (default 50 GWR, 88 GNG).
        max_edge_age: u32 => [gwr, gng] field;
        /// How the two initial nodes are placed: random-samples (default), first or bounding-box.
        init: Init => [gwr, gng] field;
        /// Which edges age at each step: bmu (default) or global (GWR, Gamma-GWR).
        edge_aging: EdgeAging => [gwr] field;
        /// When old edges and isolated nodes are removed: every-step (default) or per-epoch (GWR, Gamma-GWR).
        pruning: Pruning => [gwr] field;
        /// a_dec of the label histograms' decay (0 = off, the default).
        label_decay: f64 => [gwr, gng] field;
        /// K, the number of context descriptors (Gamma-GWR; default 1).
        context_depth: usize => [gamma] field;
        /// beta of the context recursion (Gamma-GWR; default 0.7).
        beta: f64 => [gamma] field;
        /// alpha_0..alpha_K, the weights of the distance's terms; on the command line comma-separated (Gamma-GWR; default: the chapter's decreasing weights).
        #[arg(value_delimiter = ',')]
        context_weights: Vec<f64> => [gamma] optional;
        /// The context recursion: gamma-memory (default) or chapter-literal (Gamma-GWR).
        context_rule: ContextRule => [gamma] field;
        /// lambda, the steps between insertions (GNG; default 100).
        insertion_interval: usize => [gng] field;
        /// alpha, the error reduction at an insertion (GNG; default 0.5).
        error_reduction: f64 => [gng] field;
        /// d, the global error decay per step (GNG; default 0.995).
        error_decay: f64 => [gng] field;
    }
}

/// The habituation rule's name in a config (its constants are fields of their own).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum HabituationForm {
    /// [`Habituation::Discrete`].
    Discrete,
    /// [`Habituation::ClosedForm`].
    ClosedForm,
}

impl NetworkConfig {
    /// The config of existing parameters (every field that applies set).
    pub fn from_params(params: &NetworkParams) -> Self {
        let mut c = NetworkConfig::default();
        let gwr_part = |c: &mut NetworkConfig, p: &GwrParams| {
            c.set_from_gwr(p);
            c.habituation = Some(match p.habituation {
                Habituation::Discrete => HabituationForm::Discrete,
                Habituation::ClosedForm { .. } => HabituationForm::ClosedForm,
            });
            if let Habituation::ClosedForm {
                bmu_tau,
                neighbor_tau,
            } = p.habituation
            {
                c.bmu_tau = Some(bmu_tau);
                c.neighbor_tau = Some(neighbor_tau);
            }
        };
        c.network = Some(params.kind());
        match params {
            NetworkParams::Gwr(p) => gwr_part(&mut c, p),
            NetworkParams::GammaGwr(p) => {
                gwr_part(&mut c, &p.gwr);
                c.set_from_gamma(p);
            }
            NetworkParams::Gng(p) => c.set_from_gng(p),
        }
        c
    }

    /// Checked parameters for the named network (GWR when none is named).
    pub fn to_params(&self) -> Result<NetworkParams, ConfigError> {
        let kind = self.network.unwrap_or(NetworkKind::Gwr);
        let max_nodes = self.max_nodes.ok_or(ConfigError::MissingMaxNodes)?;
        if let Some(field) = self.stray_field(kind) {
            return Err(ConfigError::NotApplicable {
                field,
                network: kind.name(),
            });
        }
        let params = match kind {
            NetworkKind::Gwr | NetworkKind::GammaGwr => {
                let mut g = GwrParams::new(max_nodes);
                self.apply_to_gwr(&mut g);
                let closed = self.habituation == Some(HabituationForm::ClosedForm);
                for (field, set) in [
                    ("bmu_tau", self.bmu_tau.is_some()),
                    ("neighbor_tau", self.neighbor_tau.is_some()),
                ] {
                    if set && !closed {
                        return Err(ConfigError::OnlyWithClosedForm { field });
                    }
                }
                if closed {
                    g.habituation = Habituation::ClosedForm {
                        bmu_tau: self.bmu_tau.unwrap_or(Habituation::MARSLAND_BMU_TAU),
                        neighbor_tau: self
                            .neighbor_tau
                            .unwrap_or(Habituation::MARSLAND_NEIGHBOR_TAU),
                    };
                }
                if kind == NetworkKind::Gwr {
                    NetworkParams::Gwr(g)
                } else {
                    let mut p = GammaGwrParams::from_gwr(g, 1);
                    self.apply_to_gamma(&mut p);
                    NetworkParams::GammaGwr(p)
                }
            }
            NetworkKind::Gng => {
                let mut g = GngParams::new(max_nodes);
                self.apply_to_gng(&mut g);
                NetworkParams::Gng(g)
            }
        };
        params.check()?;
        Ok(params)
    }
}

// The serde form of every parameter type: the flat config, checked when read.
impl From<NetworkParams> for NetworkConfig {
    fn from(p: NetworkParams) -> Self {
        NetworkConfig::from_params(&p)
    }
}

impl TryFrom<NetworkConfig> for NetworkParams {
    type Error = ConfigError;
    fn try_from(c: NetworkConfig) -> Result<Self, ConfigError> {
        c.to_params()
    }
}

macro_rules! one_network {
    ($ty:ty, $variant:ident, $kind:ident) => {
        impl From<$ty> for NetworkConfig {
            fn from(p: $ty) -> Self {
                NetworkConfig::from_params(&NetworkParams::$variant(p))
            }
        }

        impl TryFrom<NetworkConfig> for $ty {
            type Error = ConfigError;
            fn try_from(mut c: NetworkConfig) -> Result<Self, ConfigError> {
                let kind = *c.network.get_or_insert(NetworkKind::$kind);
                match c.to_params()? {
                    NetworkParams::$variant(p) => Ok(p),
                    _ => Err(ConfigError::WrongNetwork {
                        expected: NetworkKind::$kind.name(),
                        found: kind.name(),
                    }),
                }
            }
        }
    };
}

one_network!(GwrParams, Gwr, Gwr);
one_network!(GammaGwrParams, GammaGwr, GammaGwr);
one_network!(GngParams, Gng, Gng);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_names_are_the_serialized_keys() {
        let names = NetworkConfig::field_names();
        assert_eq!(names.len(), 24);
        assert_eq!(names[0], "network");
        let closed = GwrParams::new(5).habituation(Habituation::marsland());
        let gamma = NetworkParams::GammaGwr(
            GammaGwrParams::from_gwr(closed, 2).context_weights(vec![0.5, 0.3, 0.2]),
        );
        let gng = NetworkParams::Gng(GngParams::new(5));
        let mut written: Vec<String> = Vec::new();
        for p in [gamma, gng] {
            let v = serde_json::to_value(NetworkConfig::from_params(&p)).unwrap();
            written.extend(v.as_object().unwrap().keys().cloned());
        }
        for k in &written {
            assert!(names.contains(&k.as_str()), "{k}");
        }
        for n in names {
            assert!(written.iter().any(|k| k == n), "{n} is never written");
        }
    }

    /// Parameters of every network with every field away from its default.
    fn far_from_defaults() -> [NetworkParams; 3] {
        let gwr = GwrParams::new(77)
            .activity_threshold(0.61)
            .firing_threshold(0.21)
            .bmu_learning_rate(0.31)
            .neighbor_learning_rate(0.041)
            .bmu_habituation_rate(0.51)
            .neighbor_habituation_rate(0.061)
            .kappa(1.2)
            .habituation(Habituation::ClosedForm {
                bmu_tau: 2.5,
                neighbor_tau: 11.0,
            })
            .max_edge_age(33)
            .init(Init::BoundingBox)
            .edge_aging(EdgeAging::Global)
            .pruning(Pruning::PerEpoch)
            .label_decay(0.02);
        let gamma = GammaGwrParams::from_gwr(gwr.clone(), 2)
            .beta(0.45)
            .context_weights(vec![0.5, 0.3, 0.2])
            .context_rule(ContextRule::ChapterLiteral);
        let mut gng = GngParams::new(44);
        gng.bmu_learning_rate = 0.15;
        gng.neighbor_learning_rate = 0.004;
        gng.max_edge_age = 70;
        gng.init = Init::First;
        gng.label_decay = 0.03;
        gng.insertion_interval = 25;
        gng.error_reduction = 0.4;
        gng.error_decay = 0.99;
        [
            NetworkParams::Gwr(gwr),
            NetworkParams::GammaGwr(gamma),
            NetworkParams::Gng(gng),
        ]
    }

    #[test]
    fn the_table_converts_every_field_both_ways() {
        for p in far_from_defaults() {
            let kind = p.kind();
            let cfg = NetworkConfig::from_params(&p);
            assert_eq!(cfg.to_params().unwrap(), p, "{kind:?}");
            // Every field that applies is written, and no other.
            let json = serde_json::to_value(&cfg).unwrap();
            let written: Vec<&str> = json
                .as_object()
                .unwrap()
                .keys()
                .map(|k| k.as_str())
                .collect();
            let mut expected = NetworkConfig::field_names_for(kind);
            expected.sort_unstable();
            let mut written = written;
            written.sort_unstable();
            assert_eq!(written, expected, "{kind:?}");
            // Each field on its own reaches the parameters (a field the conversion dropped would leave
            // the default).
            let defaults = NetworkConfig::from_params(
                &NetworkConfig {
                    network: Some(kind),
                    max_nodes: Some(77),
                    ..Default::default()
                }
                .to_params()
                .unwrap(),
            );
            for name in NetworkConfig::field_names_for(kind) {
                if ["network", "max_nodes", "neighbor_tau", "bmu_tau"].contains(&name) {
                    continue;
                }
                let mut one = serde_json::json!({"network": kind.name(), "max_nodes": 77});
                one[name] = json[name].clone();
                if name == "context_weights" {
                    // Three weights need K = 2.
                    one["context_depth"] = json["context_depth"].clone();
                }
                let got: NetworkConfig = serde_json::from_value(one).unwrap();
                let got = NetworkConfig::from_params(&got.to_params().unwrap());
                assert_ne!(
                    serde_json::to_value(&got).unwrap()[name],
                    serde_json::to_value(&defaults).unwrap()[name],
                    "{kind:?}: {name} is not converted"
                );
            }
        }
    }

    #[test]
    fn a_field_of_another_network_is_refused_by_name() {
        let mut values = serde_json::Map::new();
        for p in far_from_defaults() {
            let json = serde_json::to_value(NetworkConfig::from_params(&p)).unwrap();
            values.extend(json.as_object().unwrap().clone());
        }
        assert_eq!(values.len(), NetworkConfig::field_names().len());
        for kind in [NetworkKind::Gwr, NetworkKind::GammaGwr, NetworkKind::Gng] {
            let applies = NetworkConfig::field_names_for(kind);
            for name in NetworkConfig::field_names() {
                if applies.contains(name) {
                    continue;
                }
                let mut one = serde_json::json!({"network": kind.name(), "max_nodes": 10});
                one[*name] = values[*name].clone();
                let cfg: NetworkConfig = serde_json::from_value(one).unwrap();
                assert_eq!(
                    cfg.to_params().unwrap_err(),
                    ConfigError::NotApplicable {
                        field: name,
                        network: kind.name()
                    }
                );
            }
        }
        assert_eq!(
            NetworkConfig::field_names_for(NetworkKind::Gng),
            [
                "network",
                "max_nodes",
                "bmu_learning_rate",
                "neighbor_learning_rate",
                "max_edge_age",
                "init",
                "label_decay",
                "insertion_interval",
                "error_reduction",
                "error_decay"
            ]
        );
    }

    #[test]
    fn every_parameter_type_is_written_flat_and_checked_when_read() {
        let gwr = GwrParams::new(50)
            .activity_threshold(0.7)
            .habituation(Habituation::ClosedForm {
                bmu_tau: 2.0,
                neighbor_tau: 9.5,
            });
        let json = serde_json::to_value(&gwr).unwrap();
        assert_eq!(json["network"], "gwr");
        assert_eq!(json["habituation"], "closed-form");
        assert_eq!(json["bmu_tau"], 2.0);
        assert_eq!(serde_json::from_value::<GwrParams>(json).unwrap(), gwr);

        let gamma = GammaGwrParams::from_gwr(gwr.clone(), 2).beta(0.6);
        let json = serde_json::to_value(&gamma).unwrap();
        assert_eq!(
            (json["network"].clone(), json["context_depth"].clone()),
            ("gamma-gwr".into(), 2.into())
        );
        assert!(json.get("gwr").is_none(), "flat, not nested: {json}");
        assert_eq!(
            serde_json::from_value::<GammaGwrParams>(json).unwrap(),
            gamma
        );

        let gng = GngParams::new(30);
        let any = NetworkParams::Gng(gng.clone());
        let json = serde_json::to_value(&any).unwrap();
        assert_eq!(
            serde_json::from_value::<NetworkParams>(json.clone()).unwrap(),
            any
        );
        assert_eq!(
            serde_json::from_value::<GngParams>(json.clone()).unwrap(),
            gng
        );
        // The wrong network where one is expected, and a broken rule, are refused on read.
        let err = serde_json::from_value::<GwrParams>(json)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("network = \"gng\" where a gwr is expected"),
            "{err}"
        );
        let bad = serde_json::json!({"network": "gwr", "max_nodes": 10, "activity_threshold": 1.5});
        let err = serde_json::from_value::<NetworkParams>(bad)
            .unwrap_err()
            .to_string();
        assert!(err.contains("activity_threshold"), "{err}");
        let nested = serde_json::json!({"max_nodes": 10, "habituation": {"form": "discrete"}});
        assert!(serde_json::from_value::<GwrParams>(nested).is_err());
    }

    #[test]
    fn closed_form_constants_round_trip_and_need_the_closed_form() {
        let p = NetworkParams::Gwr(GwrParams::new(9).habituation(Habituation::ClosedForm {
            bmu_tau: 2.0,
            neighbor_tau: 9.0,
        }));
        let cfg = NetworkConfig::from_params(&p);
        assert_eq!(cfg.bmu_tau, Some(2.0));
        assert_eq!(cfg.to_params().unwrap(), p);
        let json = serde_json::to_string(&cfg).unwrap();
        assert!(json.contains("\"habituation\":\"closed-form\""), "{json}");
        let stray = NetworkConfig {
            max_nodes: Some(5),
            bmu_tau: Some(2.0),
            ..Default::default()
        };
        assert_eq!(
            stray.to_params().unwrap_err(),
            ConfigError::OnlyWithClosedForm { field: "bmu_tau" }
        );
    }

    #[test]
    fn round_trip_and_errors() {
        let cfg = NetworkConfig {
            network: Some(NetworkKind::GammaGwr),
            max_nodes: Some(100),
            context_depth: Some(2),
            activity_threshold: Some(0.76),
            ..Default::default()
        };
        let p = cfg.to_params().unwrap();
        assert_eq!(NetworkConfig::from_params(&p).to_params().unwrap(), p);
        let missing = NetworkConfig {
            network: Some(NetworkKind::Gwr),
            ..Default::default()
        };
        assert_eq!(
            missing.to_params().unwrap_err(),
            ConfigError::MissingMaxNodes
        );
        let wrong = NetworkConfig {
            network: Some(NetworkKind::Gng),
            max_nodes: Some(5),
            beta: Some(0.5),
            ..Default::default()
        };
        assert!(wrong
            .to_params()
            .unwrap_err()
            .to_string()
            .contains("'beta' does not apply"));
        let bad = NetworkConfig {
            max_nodes: Some(5),
            activity_threshold: Some(1.7),
            ..Default::default()
        };
        assert!(bad
            .to_params()
            .unwrap_err()
            .to_string()
            .contains("activity_threshold must be in (0, 1], got 1.7"));
    }
}
