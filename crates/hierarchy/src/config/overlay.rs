//! Overlays: a partial architecture file laid over a whole one. An overlay has the keys of an
//! architecture file, any subset of them: top-level keys replace the architecture's, and each
//! `[layers.NAME]` table replaces the keys it gives in that layer (the layer must exist). A layer table
//! that changes `network` starts that layer's network from the new kind's defaults (its `max_nodes` kept
//! unless given), since the old kind's parameters may not apply.
//!
//! ```toml
//! # over architecture A: torso scaling, online labelling, twice the STS's nodes
//! torso_scaling = true
//! labelling = "online"
//! [layers.sts]
//! max_nodes = 2000
//! ```
//!
//! The tokens of [`super::variant`] are shorthands for overlays: [`ArchitectureConfig::overlay_to`]
//! writes the overlay that a spec amounts to on a given architecture, and laying it over that
//! architecture gives the spec's config exactly.

use toml::{Table, Value};

use super::parse::{LAYER_KEYS, TOP_KEYS};
use super::ArchitectureConfig;
use crate::error::ConfigError;

fn table(text: &str) -> Result<Table, ConfigError> {
    text.parse::<Table>()
        .map_err(|e| ConfigError::Toml(e.to_string().trim().to_string()))
}

impl ArchitectureConfig {
    /// This architecture with `overlay` (module documentation) laid over it, validated as a whole file.
    pub fn with_overlay(&self, overlay: &str) -> Result<ArchitectureConfig, ConfigError> {
        let over = table(overlay)?;
        let mut doc = table(&self.to_toml_string())?;
        for (k, v) in over {
            if !TOP_KEYS.contains(&k.as_str()) {
                return Err(ConfigError::UnknownKey {
                    table: "overlay".into(),
                    key: k,
                    expected: TOP_KEYS.join(", "),
                });
            }
            if k != "layers" {
                doc.insert(k, v);
                continue;
            }
            let Value::Table(layers) = v else {
                return Err(ConfigError::BadValue {
                    table: "overlay".into(),
                    key: "layers".into(),
                    message: "expected [layers.NAME] tables".into(),
                });
            };
            let Some(Value::Table(have)) = doc.get_mut("layers") else {
                return Err(ConfigError::NoLayers);
            };
            for (name, keys) in layers {
                let Value::Table(keys) = keys else {
                    return Err(ConfigError::BadValue {
                        table: format!("layers.{name}"),
                        key: name,
                        message: "expected a table of the layer's keys".into(),
                    });
                };
                let Some(Value::Table(layer)) = have.get_mut(&name) else {
                    return Err(ConfigError::VariantLayer(name));
                };
                if keys
                    .get("network")
                    .is_some_and(|n| layer.get("network") != Some(n))
                {
                    // A new kind of network: only the layer's own keys and the node cap carry over.
                    layer.retain(|k, _| LAYER_KEYS.contains(&k) || k == "max_nodes");
                }
                layer.extend(keys);
            }
        }
        ArchitectureConfig::from_toml_str(&toml::to_string(&doc).expect("a TOML table serializes"))
    }

    /// The overlay that turns this architecture into `other`: the top-level keys and the layer keys whose
    /// values differ (keys `other` leaves at their defaults written out). None when the two differ in
    /// their layers' names or when no overlay of this form gives `other` exactly.
    pub fn overlay_to(&self, other: &ArchitectureConfig) -> Option<String> {
        let a = table(&self.to_toml_string()).ok()?;
        let b = table(&other.to_toml_string()).ok()?;
        let mut out = Table::new();
        let defaults = table(
            "frame_window = 1\nreadout_neighbours = 1\ntorso_scaling = false\nhand_spread = 0",
        )
        .ok()?;
        for (k, va) in &a {
            if k == "layers" {
                continue;
            }
            let vb = b.get(k).or_else(|| defaults.get(k))?;
            if vb != va {
                out.insert(k.clone(), vb.clone());
            }
        }
        for (k, vb) in &b {
            if k != "layers" && !a.contains_key(k) {
                out.insert(k.clone(), vb.clone());
            }
        }
        let (Some(Value::Table(la)), Some(Value::Table(lb))) = (a.get("layers"), b.get("layers"))
        else {
            return None;
        };
        if la.keys().ne(lb.keys()) {
            return None;
        }
        let mut layers = Table::new();
        for (name, ta) in la {
            let (Value::Table(ta), Some(Value::Table(tb))) = (ta, lb.get(name)) else {
                return None;
            };
            let mut t = Table::new();
            let kind_changed = ta.get("network") != tb.get("network");
            for (k, vb) in tb {
                if kind_changed || ta.get(k) != Some(vb) {
                    t.insert(k.clone(), vb.clone());
                }
            }
            if !t.is_empty() {
                layers.insert(name.clone(), Value::Table(t));
            }
        }
        if !layers.is_empty() {
            out.insert("layers".into(), Value::Table(layers));
        }
        let text = toml::to_string(&out).ok()?;
        (self.with_overlay(&text).ok()? == *other).then_some(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::variant::variant;
    use crate::config::Labelling;

    #[test]
    fn an_overlay_replaces_the_keys_it_gives_and_nothing_else() {
        let a = ArchitectureConfig::architecture_a();
        let o = a
            .with_overlay("torso_scaling = true\n[layers.sts]\nmax_nodes = 2000\nepochs = 3\n")
            .unwrap();
        assert!(o.torso_scaling);
        assert_eq!(o.layer("sts").unwrap().network.max_nodes(), 2000);
        assert_eq!(o.layer("sts").unwrap().epochs, 3);
        let mut back = o.clone();
        back.torso_scaling = false;
        back.layer_mut("sts").unwrap().epochs = a.layer("sts").unwrap().epochs;
        back.layer_mut("sts").unwrap().network = a.layer("sts").unwrap().network.clone();
        assert_eq!(back, a);
        assert_eq!(a.with_overlay("").unwrap(), a);
        // The hand spread, there and back.
        let spread = a.with_overlay("hand_spread = 15").unwrap();
        assert_eq!(spread.hand_spread, 15);
        assert_eq!(
            a.overlay_to(&spread).as_deref().map(str::trim),
            Some("hand_spread = 15")
        );
        let undo = spread.overlay_to(&a).unwrap();
        assert_eq!(spread.with_overlay(&undo).unwrap(), a);
    }

    #[test]
    fn bad_overlays_are_errors_that_name_the_key() {
        let a = ArchitectureConfig::architecture_a();
        let e = a.with_overlay("colour = 1").unwrap_err().to_string();
        assert!(e.contains("colour"), "{e}");
        let e = a
            .with_overlay("[layers.nope]\nwindow = 2")
            .unwrap_err()
            .to_string();
        assert!(e.contains("nope"), "{e}");
        let e = a
            .with_overlay("[layers.sts]\nwindow = 0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("window"), "{e}");
        assert!(a.with_overlay("labelling = ").is_err());
    }

    #[test]
    fn every_variant_spec_is_an_overlay_that_gives_it_exactly() {
        for base in [
            ArchitectureConfig::architecture_a(),
            ArchitectureConfig::architecture_b(),
        ] {
            for spec in [
                "preset",
                "torso+online+mirror+cap2+d0.8",
                "torso+online+mirror+cap2+d0.8+robust+lag5+hist",
                "torso+online+mirror+cap2+d0.8+robust+lag5+hist+mw=0.5",
                "torso+online+mirror+cap2+d0.8+robust+lag5+hist+speed+hands+ststride60",
                "torso+speed+hands+spread15",
                "sts5+ststride30",
                "gng",
                "sts1+zscore+ep12=3+epsts=2+sub2/1+lr0.2+nlr0.01+h0.2",
            ] {
                let v = variant(&base, spec).unwrap();
                let overlay = base.overlay_to(&v).unwrap_or_else(|| panic!("{spec}"));
                assert_eq!(
                    base.with_overlay(&overlay).unwrap(),
                    v,
                    "{spec}:\n{overlay}"
                );
                if spec == "preset" {
                    assert!(overlay.trim().is_empty(), "{overlay}");
                }
            }
        }
        let a = ArchitectureConfig::architecture_a();
        let v = variant(&a, "online").unwrap();
        assert_eq!(v.labelling, Labelling::Online);
        assert_eq!(a.overlay_to(&v).unwrap().trim(), "labelling = \"online\"");
    }
}
