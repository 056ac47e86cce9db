//! Reading the TOML tables of an architecture file: the keys, their defaults and their errors.

use super::*;

pub(super) const TOP_KEYS: [&str; 15] = [
    "name",
    "seed",
    "normalization",
    "labelling",
    "decision_interval",
    "vote_window",
    "sequence_vote",
    "motion_lag",
    "frame_window",
    "readout_neighbours",
    "torso_scaling",
    "motion",
    "head_relative_hands",
    "hand_spread",
    "layers",
];
pub(super) const LAYER_KEYS: [&str; 10] = [
    "input_weights",
    "input",
    "inputs",
    "window",
    "stride",
    "pool",
    "epochs",
    "subsample",
    "shuffle",
    "network",
];

pub(super) fn bad(table: &str, key: &str, message: impl Into<String>) -> ConfigError {
    ConfigError::BadValue {
        table: table.to_string(),
        key: key.to_string(),
        message: message.into(),
    }
}

pub(super) fn get_usize(
    t: &Table,
    table: &str,
    key: &str,
    default: usize,
) -> Result<usize, ConfigError> {
    match t.get(key) {
        None => Ok(default),
        Some(Value::Integer(i)) if *i >= 0 => Ok(*i as usize),
        Some(v) => Err(bad(
            table,
            key,
            format!("expected a non-negative integer, got {v}"),
        )),
    }
}

pub(super) fn get_bool(
    t: &Table,
    table: &str,
    key: &str,
    default: bool,
) -> Result<bool, ConfigError> {
    match t.get(key) {
        None => Ok(default),
        Some(Value::Boolean(b)) => Ok(*b),
        Some(v) => Err(bad(table, key, format!("expected true or false, got {v}"))),
    }
}

pub(super) fn get_enum<T: for<'de> Deserialize<'de>>(
    t: &Table,
    table: &str,
    key: &str,
    default: T,
) -> Result<T, ConfigError> {
    match t.get(key) {
        None => Ok(default),
        Some(v) => v
            .clone()
            .try_into()
            .map_err(|e| bad(table, key, format!("{e}"))),
    }
}

/// The default parameters of a network kind with a node cap.
pub fn default_network(kind: NetworkKind, max_nodes: usize) -> NetworkParams {
    match kind {
        NetworkKind::Gwr => NetworkParams::Gwr(GwrParams::new(max_nodes)),
        NetworkKind::GammaGwr => NetworkParams::GammaGwr(GammaGwrParams::new(max_nodes)),
        NetworkKind::Gng => NetworkParams::Gng(GngParams::new(max_nodes)),
    }
}

/// A network's parameters as the keys of a layer table: `som_core::NetworkConfig`'s serde form, every
/// parameter spelled out (the network's name included).
pub(super) fn network_table(p: &NetworkParams) -> Table {
    match Value::try_from(NetworkConfig::from_params(p)) {
        Ok(Value::Table(t)) => t,
        _ => Table::new(),
    }
}

/// The network of a layer table: every key that is not a layer key is a `som_core::NetworkConfig`
/// field, read by its serde derive and checked by `NetworkConfig::to_params`.
pub(super) fn parse_network(t: &Table, table: &str) -> Result<NetworkParams, ConfigError> {
    let fields = NetworkConfig::field_names();
    let mut rest = Table::new();
    for (k, v) in t {
        if fields.contains(&k.as_str()) {
            rest.insert(k.clone(), v.clone());
        } else if !LAYER_KEYS.contains(&k.as_str()) {
            let mut expected: Vec<&str> = LAYER_KEYS.to_vec();
            expected.extend(fields.iter().filter(|f| !LAYER_KEYS.contains(f)));
            return Err(ConfigError::UnknownKey {
                table: table.to_string(),
                key: k.clone(),
                expected: expected.join(", "),
            });
        }
    }
    if !rest.contains_key("max_nodes") {
        return Err(ConfigError::MissingKey {
            table: table.to_string(),
            key: "max_nodes".into(),
        });
    }
    let config: NetworkConfig = match Value::Table(rest.clone()).try_into() {
        Ok(c) => c,
        Err(e) => {
            // Name the key: the first one that fails on its own.
            let key = rest
                .iter()
                .find(|(k, v)| {
                    let mut one = Table::new();
                    one.insert((*k).clone(), (*v).clone());
                    Value::Table(one).try_into::<NetworkConfig>().is_err()
                })
                .map(|(k, _)| k.clone())
                .unwrap_or_else(|| "parameters".into());
            let message = format!("{e}");
            return Err(bad(table, &key, message.trim().to_string()));
        }
    };
    let layer = table.trim_start_matches("layers.").to_string();
    config.to_params().map_err(|e| match e {
        som_core::ConfigError::Params(source) => ConfigError::Network { layer, source },
        other => bad(table, "parameters", other.to_string()),
    })
}

pub(super) fn parse_layer(name: &str, t: &Table) -> Result<LayerConfig, ConfigError> {
    let table = format!("layers.{name}");
    let inputs: Vec<String> = match (t.get("inputs"), t.get("input")) {
        (Some(_), Some(_)) => return Err(bad(&table, "input", "give either input or inputs")),
        (Some(Value::Array(a)), None) => a
            .iter()
            .map(|v| match v {
                Value::String(s) => Ok(s.clone()),
                other => Err(bad(
                    &table,
                    "inputs",
                    format!("expected names, got {other}"),
                )),
            })
            .collect::<Result<_, _>>()?,
        (None, Some(Value::String(s))) | (Some(Value::String(s)), None) => vec![s.clone()],
        (Some(v), None) | (None, Some(v)) => {
            return Err(bad(
                &table,
                "inputs",
                format!("expected a list of names, got {v}"),
            ))
        }
        (None, None) => {
            return Err(ConfigError::MissingKey {
                table,
                key: "inputs".into(),
            })
        }
    };
    let network = parse_network(t, &table)?;
    let context = network.kind() == NetworkKind::GammaGwr;
    let shuffle = match t.get("shuffle") {
        None => !context,
        Some(Value::Boolean(b)) => *b,
        Some(v) => {
            return Err(bad(
                &table,
                "shuffle",
                format!("expected true or false, got {v}"),
            ))
        }
    };
    Ok(LayerConfig {
        name: name.to_string(),
        inputs,
        window: get_usize(t, &table, "window", 1)?,
        stride: get_usize(t, &table, "stride", 1)?,
        pool: get_enum(t, &table, "pool", Pool::Concat)?,
        epochs: get_usize(t, &table, "epochs", 1)?,
        subsample: get_usize(t, &table, "subsample", 1)?,
        shuffle,
        input_weights: match t.get("input_weights") {
            None => Vec::new(),
            Some(Value::Array(a)) => a
                .iter()
                .map(|v| match v {
                    Value::Float(f) => Ok(*f),
                    Value::Integer(i) => Ok(*i as f64),
                    other => Err(bad(
                        &table,
                        "input_weights",
                        format!("expected numbers, got {other}"),
                    )),
                })
                .collect::<Result<_, _>>()?,
            Some(v) => {
                return Err(bad(
                    &table,
                    "input_weights",
                    format!("expected a list of numbers, got {v}"),
                ))
            }
        },
        network,
    })
}
