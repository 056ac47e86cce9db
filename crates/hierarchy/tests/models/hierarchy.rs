//! Integration tests of the hierarchy: configs, training on synthetic motion, persistence, streaming.

use features::encode::{hip_relative, PoseScaling};
use features::synth::{generate, Action, SynthConfig};
use features::Layout;
use hierarchy::{
    presets, ArchitectureConfig, ConfigError, DataError, Hierarchy, HierarchyError, SnapshotError,
    TrainingSequence,
};
use ndarray::Array2;
use som_core::GrowingNetwork;

const ACTIONS: [Action; 5] = [
    Action::Walk,
    Action::Wave,
    Action::Clap,
    Action::Squat,
    Action::PickUp,
];

/// (subject, label, poses) of one synthetic sequence.
pub(crate) type Labelled = (usize, u32, Array2<f64>);

/// Synthetic sequences: 4 subjects, 2 repetitions of 5 actions.
pub(crate) fn synthetic() -> (Vec<String>, Vec<Labelled>) {
    let config = SynthConfig {
        subjects: 4,
        repetitions: 2,
        actions: ACTIONS.to_vec(),
        include_mistakes: false,
        layout: Layout::Cad60,
        frame_rate: 15.0,
        seed: 3,
        noise_std: 0.005,
        dropout: 0.0,
    };
    let names: Vec<String> = ACTIONS.iter().map(|a| a.name().to_string()).collect();
    let seqs = generate(&config)
        .unwrap()
        .into_iter()
        .map(|s| {
            let label = names.iter().position(|n| *n == s.action).unwrap() as u32;
            let poses = hip_relative(&s.skeleton, PoseScaling::None).unwrap();
            (s.subject, label, poses)
        })
        .collect();
    (names, seqs)
}

/// Small networks so that the tests run fast in debug builds.
pub(crate) fn small(mut config: ArchitectureConfig) -> ArchitectureConfig {
    for l in &mut config.layers {
        l.epochs = 1;
        let cap = if l.name == "sts" || l.name == "integration" {
            300
        } else {
            120
        };
        l.network = match l.network.clone() {
            som_core::NetworkParams::Gwr(p) => som_core::NetworkParams::Gwr(p.max_nodes(cap)),
            som_core::NetworkParams::GammaGwr(mut p) => {
                p.gwr.max_nodes = cap;
                som_core::NetworkParams::GammaGwr(p)
            }
            som_core::NetworkParams::Gng(p) => som_core::NetworkParams::Gng(p.max_nodes(cap)),
        };
    }
    config
}

fn train_split(config: &ArchitectureConfig) -> (Hierarchy, Vec<(u32, Array2<f64>)>) {
    let (names, seqs) = synthetic();
    let train: Vec<TrainingSequence> = seqs
        .iter()
        .filter(|(s, _, _)| *s != 3)
        .map(|(_, l, p)| TrainingSequence::labelled(p.view(), *l))
        .collect();
    let (model, report) = Hierarchy::train(config, &names, &train, &mut |_| {}).unwrap();
    assert_eq!(report.layers.len(), config.layers.len());
    assert!(report.layers.iter().all(|l| l.nodes >= 2));
    let test = seqs
        .into_iter()
        .filter(|(s, _, _)| *s == 3)
        .map(|(_, l, p)| (l, p))
        .collect();
    (model, test)
}

fn accuracy(model: &Hierarchy, test: &[(u32, Array2<f64>)]) -> (f64, f64) {
    let (mut seq_ok, mut frame_ok, mut frames) = (0, 0, 0);
    for (label, poses) in test {
        let p = model.predict_sequence(poses.view()).unwrap();
        seq_ok += (p.label == Some(*label)) as usize;
        for d in &p.decisions {
            frames += 1;
            frame_ok += (d.label == Some(*label)) as usize;
        }
    }
    (
        seq_ok as f64 / test.len() as f64,
        frame_ok as f64 / frames as f64,
    )
}

#[test]
fn architecture_a_recognises_a_new_synthetic_person() {
    let (model, test) = train_split(&small(ArchitectureConfig::architecture_a()));
    let (seq, frame) = accuracy(&model, &test);
    assert!(seq >= 0.9, "sequence accuracy {seq}");
    assert!(frame >= 0.75, "frame accuracy {frame}");
}

#[test]
fn architecture_b_recognises_a_new_synthetic_person() {
    let (model, test) = train_split(&small(ArchitectureConfig::architecture_b()));
    let (seq, frame) = accuracy(&model, &test);
    assert!(seq >= 0.8, "sequence accuracy {seq}");
    assert!(frame >= 0.6, "frame accuracy {frame}");
}

#[test]
fn gng_layers_train_and_answer() {
    let config = small(ArchitectureConfig::architecture_a().with_gng_layers(50));
    let (model, test) = train_split(&config);
    assert!(model
        .layers()
        .iter()
        .all(|l| l.network().kind() == som_core::NetworkKind::Gng));
    let (seq, _) = accuracy(&model, &test);
    assert!(seq >= 0.6, "sequence accuracy {seq}");
}

#[test]
fn streaming_equals_batch_and_save_load_keeps_predictions() {
    let mut lagged = small(ArchitectureConfig::architecture_a());
    lagged.motion_lag = 4;
    lagged.normalization = hierarchy::Normalization::RobustMinMax;
    lagged.sequence_vote = hierarchy::SequenceVote::Histograms;
    lagged.layer_mut("sts").unwrap().input_weights = vec![1.0, 0.5];
    assert_eq!(
        ArchitectureConfig::from_toml_str(&lagged.to_toml_string()).unwrap(),
        lagged
    );
    // The readout options: k nearest top nodes and a window of frame histograms (architecture A, with
    // both sequence votes), a window alone over architecture B's Gamma-GWR top.
    let mut readout = small(ArchitectureConfig::architecture_a());
    readout.readout_neighbours = 3;
    readout.frame_window = 5;
    let mut readout_hist = readout.clone();
    readout_hist.sequence_vote = hierarchy::SequenceVote::Histograms;
    readout_hist.readout_neighbours = 4;
    let mut window_b = small(ArchitectureConfig::architecture_b());
    window_b.frame_window = 3;
    // Joint speeds as the motion, and strided windows.
    let mut speed = small(ArchitectureConfig::architecture_a());
    speed.motion = hierarchy::MotionEncoding::Speed;
    speed.motion_lag = 3;
    speed.torso_scaling = true;
    speed.head_relative_hands = true;
    assert_eq!(
        ArchitectureConfig::from_toml_str(&speed.to_toml_string()).unwrap(),
        speed
    );
    let strided = hierarchy::config::variant::variant(
        &small(ArchitectureConfig::architecture_a()),
        "stride2",
    )
    .unwrap();
    for config in [
        small(ArchitectureConfig::architecture_a()),
        small(ArchitectureConfig::architecture_b()),
        lagged,
        readout,
        readout_hist,
        window_b,
        speed,
        strided,
    ] {
        let (model, test) = train_split(&config);
        let back = Hierarchy::from_bytes(&model.to_bytes().unwrap()).unwrap();
        assert_eq!(back.to_bytes().unwrap(), model.to_bytes().unwrap());
        let mut stream = model.stream();
        let footprint = stream.footprint();
        for (_, poses) in &test {
            let batch = model.predict_sequence(poses.view()).unwrap();
            assert_eq!(back.predict_sequence(poses.view()).unwrap(), batch);
            stream.reset();
            let mut decisions = Vec::new();
            for (t, row) in poses.rows().into_iter().enumerate() {
                let out = stream.push(row.as_slice().unwrap()).unwrap();
                assert_eq!(out.frame, t);
                assert_eq!(out.label, batch.frames[t].label, "frame {t}");
                assert_eq!(out.confidence, batch.frames[t].confidence, "frame {t}");
                assert_eq!(out.layers.len(), model.layers().len());
                for (i, a) in out.layers.iter().enumerate() {
                    let start = model.layers()[i].start();
                    assert_eq!(a.ready, t >= start);
                    if a.ready {
                        let b = batch.layers[i][t - start];
                        assert_eq!(a.node, b.node, "layer {i} frame {t}");
                        assert!((a.activity - b.activity).abs() < 1e-9);
                    }
                }
                decisions.extend(out.decision);
            }
            assert_eq!(decisions, batch.decisions);
            assert_eq!(stream.footprint(), footprint, "a push grew a buffer");
        }
    }
}

/// A stream holding each sequence's first pose labels every frame as the padded batch does
/// (`select::padded_for_warm_up`, how the protocols score), with the sequence's own frame and decision
/// indices; after a reset it holds again; off, it is the plain stream.
#[test]
fn a_stream_holding_the_first_pose_equals_the_padded_batch() {
    let mut config = small(ArchitectureConfig::architecture_a());
    config.decision_interval = 3;
    config.frame_window = 5;
    let (model, test) = train_split(&config);
    let warm = model.warm_up();
    assert!(warm > 0);
    let mut stream = model.stream();
    stream.hold_first_pose(true);
    for (_, poses) in &test {
        let padded = hierarchy::select::padded_for_warm_up(&model, poses.view()).unwrap();
        let batch = model.predict_sequence(padded.view()).unwrap();
        stream.reset();
        let mut decisions = Vec::new();
        for (t, row) in poses.rows().into_iter().enumerate() {
            let out = stream.push(row.as_slice().unwrap()).unwrap();
            assert_eq!(out.frame, t);
            assert!(out.label.is_some(), "frame {t}");
            assert_eq!(out.label, batch.frames[warm + t].label, "frame {t}");
            assert_eq!(
                out.confidence,
                batch.frames[warm + t].confidence,
                "frame {t}"
            );
            decisions.extend(out.decision);
        }
        assert_eq!(stream.frames(), poses.nrows());
        let shifted: Vec<_> = batch
            .decisions
            .iter()
            .map(|d| hierarchy::Decision {
                frame: d.frame - warm,
                ..*d
            })
            .collect();
        assert_eq!(decisions, shifted);
    }
    // Off again: the plain stream, no label during the warm-up.
    stream.hold_first_pose(false);
    stream.reset();
    let poses = &test[0].1;
    let plain = model.predict_sequence(poses.view()).unwrap();
    for (t, row) in poses.rows().into_iter().enumerate() {
        let out = stream.push(row.as_slice().unwrap()).unwrap();
        assert_eq!(out.label, plain.frames[t].label, "frame {t}");
    }
    assert!(plain.frames[..warm].iter().all(|f| f.label.is_none()));
}

/// Every frame's label and confidence with the default readout (k = w = 1): the top BMU's own, as before
/// the readout options existed; and the sequence label the majority of those decisions.
fn assert_plain_readout(model: &Hierarchy, p: &hierarchy::SequencePrediction) {
    for f in &p.frames {
        match f.node {
            Some(n) => {
                assert_eq!(f.label, model.labels().predict(n), "frame {}", f.frame);
                assert_eq!(
                    f.confidence,
                    model.labels().confidence(n),
                    "frame {}",
                    f.frame
                );
            }
            None => assert_eq!(f.label, None),
        }
    }
}

#[test]
fn the_default_readout_is_the_chapters_and_readouts_score_without_retraining() {
    let plain = small(ArchitectureConfig::architecture_a());
    assert_eq!((plain.readout_neighbours, plain.frame_window), (1, 1));
    let (model, test) = train_split(&plain);
    // The same training with a different readout: the layers are the same, only the readout differs.
    let mut soft = plain.clone();
    soft.readout_neighbours = 5;
    soft.frame_window = 9;
    let (soft_model, _) = train_split(&soft);
    let readouts = [(1, 1), (5, 9), (1, 9), (5, 1)];
    let mut changed = 0;
    for (_, poses) in &test {
        let batch = model.predict_sequence(poses.view()).unwrap();
        assert_plain_readout(&model, &batch);
        let all = model
            .predict_sequence_readouts(poses.view(), &readouts)
            .unwrap();
        assert_eq!(all.len(), readouts.len());
        assert_eq!(all[0], batch);
        assert_eq!(all[1], soft_model.predict_sequence(poses.view()).unwrap());
        for p in &all {
            assert_eq!(p.layers, batch.layers);
        }
        changed += all[1]
            .frames
            .iter()
            .zip(&batch.frames)
            .filter(|(a, b)| a.label != b.label)
            .count();
    }
    // The soft readout is a different readout (it changes some frames' labels).
    assert!(changed > 0);
    // A k-nearest readout needs a top network without context: an error, not a panic.
    let (b, b_test) = train_split(&small(ArchitectureConfig::architecture_b()));
    let err = b
        .predict_sequence_readouts(b_test[0].1.view(), &[(1, 5), (3, 1)])
        .unwrap_err();
    assert!(err.to_string().contains("readout_neighbours"), "{err}");
    let p = b
        .predict_sequence_readouts(b_test[0].1.view(), &[(1, 1)])
        .unwrap();
    assert_plain_readout(&b, &p[0]);
}

#[test]
fn restricted_predictions_keep_to_their_classes_and_every_class_is_the_plain_soft_readout() {
    let plain = small(ArchitectureConfig::architecture_a());
    let (model, test) = train_split(&plain);
    let classes = model.class_names().len() as u32;
    let every: Vec<u32> = (0..classes).collect();
    let pair = [1u32, 3];
    let readouts = [(1, 1), (5, 9), (3, 1)];
    let mut moved = 0;
    for (_, poses) in &test {
        let free = model
            .predict_sequence_readouts(poses.view(), &readouts)
            .unwrap();
        let r = model
            .predict_sequence_restricted(poses.view(), &readouts, &[&every, &pair])
            .unwrap();
        assert_eq!((r.len(), r[0].len()), (2, readouts.len()));
        // Every class allowed: the soft readouts are the unrestricted ones to the bit.
        assert_eq!(r[0][1], free[1]);
        assert_eq!(r[0][2], free[2]);
        for p in &r[1] {
            assert_eq!(p.layers, free[0].layers);
            for f in &p.frames {
                assert!(f.label.is_none_or(|l| pair.contains(&l)), "{:?}", f.label);
            }
            assert!(p.label.is_none_or(|l| pair.contains(&l)));
            assert!(p.votes.majority.is_none_or(|l| pair.contains(&l)));
            assert!(p.votes.histograms.is_none_or(|l| pair.contains(&l)));
        }
        // A frame whose free label is among the pair keeps it under the plain readout (the
        // restriction only renormalises), unless the BMU's stored label broke a tie differently.
        for (a, b) in r[1][0].frames.iter().zip(&free[0].frames) {
            if b.label.is_some_and(|l| pair.contains(&l)) {
                assert_eq!(a.label, b.label, "frame {}", a.frame);
            } else if a.label != b.label {
                moved += 1;
            }
        }
    }
    assert!(moved > 0, "the restriction changed no frame");
    // The stream restricted the same way gives the batch's restricted labels frame by frame, with a
    // soft readout too; lifting the restriction gives the unrestricted labels again after a reset.
    let mut soft = plain.clone();
    soft.readout_neighbours = 5;
    soft.frame_window = 9;
    let (soft_model, _) = train_split(&soft);
    for (_, poses) in test.iter().take(3) {
        let batch = soft_model
            .predict_sequence_restricted(poses.view(), &[(5, 9)], &[&pair])
            .unwrap();
        let mut stream = soft_model.stream();
        stream.restrict_to(&pair).unwrap();
        for (t, row) in poses.rows().into_iter().enumerate() {
            let out = stream.push(row.as_slice().unwrap()).unwrap();
            assert_eq!(out.label, batch[0][0].frames[t].label, "frame {t}");
        }
        stream.unrestricted();
        stream.reset();
        let free = soft_model.predict_sequence(poses.view()).unwrap();
        for (t, row) in poses.rows().into_iter().enumerate() {
            let out = stream.push(row.as_slice().unwrap()).unwrap();
            assert_eq!(out.label, free.frames[t].label, "frame {t}");
        }
        assert!(stream.restrict_to(&[]).is_err());
        assert!(stream.restrict_to(&[classes]).is_err());
    }
    // An empty subset or an id that is no class: errors, not panics.
    let poses = test[0].1.view();
    let err = model
        .predict_sequence_restricted(poses, &[(1, 1)], &[&[]])
        .unwrap_err();
    assert!(err.to_string().contains("empty"), "{err}");
    let err = model
        .predict_sequence_restricted(poses, &[(1, 1)], &[&[0, classes]])
        .unwrap_err();
    assert!(
        err.to_string().contains(&format!("class {classes}")),
        "{err}"
    );
}

#[test]
fn presets_parse_to_the_builtin_configs_and_round_trip() {
    let a = ArchitectureConfig::from_toml_str(presets::ARCHITECTURE_A).unwrap();
    assert_eq!(a, ArchitectureConfig::architecture_a());
    let b = ArchitectureConfig::from_toml_str(presets::ARCHITECTURE_B).unwrap();
    assert_eq!(b, ArchitectureConfig::architecture_b());
    // The chapter's readout writes no readout keys, so files of it read as before.
    assert!(!a.to_toml_string().contains("frame_window"));
    assert!(!a.to_toml_string().contains("readout_neighbours"));
    let mut soft = a.clone();
    soft.readout_neighbours = 9;
    soft.frame_window = 31;
    assert!(soft.to_toml_string().contains("readout_neighbours = 9"));
    assert!(soft.to_toml_string().contains("frame_window = 31"));
    let mut windowed_b = b.clone();
    windowed_b.frame_window = 15;
    for c in [
        a,
        b,
        ArchitectureConfig::architecture_a().with_gng_layers(100),
        soft,
        windowed_b,
    ] {
        let text = c.to_toml_string();
        assert_eq!(
            ArchitectureConfig::from_toml_str(&text).unwrap(),
            c,
            "{text}"
        );
    }
}

fn parse(text: &str) -> ConfigError {
    ArchitectureConfig::from_toml_str(text).expect_err(text)
}

#[test]
fn each_config_rule_has_its_error() {
    let layer = |extra: &str| format!("[layers.a]\ninputs = [\"pose\"]\nmax_nodes = 10\n{extra}\n");
    assert!(matches!(parse("seed = ["), ConfigError::Toml(_)));
    assert!(matches!(
        parse("colour = 1\n"),
        ConfigError::UnknownKey { .. }
    ));
    assert!(matches!(parse("name = \"x\"\n"), ConfigError::NoLayers));
    assert!(matches!(
        parse(&format!("motion_lag = 0\n{}", layer(""))),
        ConfigError::MotionLag(0)
    ));
    assert!(matches!(
        parse(&layer("input_weights = [1.0, 2.0]")),
        ConfigError::InputWeights { .. }
    ));
    assert!(matches!(
        parse(&layer("input_weights = [0.0]")),
        ConfigError::InputWeights { .. }
    ));
    assert!(ArchitectureConfig::from_toml_str(&layer("input_weights = [0.5]")).is_ok());
    assert!(
        matches!(parse(&layer("speed = 3")), ConfigError::UnknownKey { key, .. } if key == "speed")
    );
    assert!(matches!(
        parse("[layers.a]\ninputs = [\"pose\"]\n"),
        ConfigError::MissingKey { key, .. } if key == "max_nodes"
    ));
    assert!(matches!(
        parse("[layers.a]\nmax_nodes = 10\n"),
        ConfigError::MissingKey { key, .. } if key == "inputs"
    ));
    assert!(matches!(
        parse(&layer("network = \"som\"")),
        ConfigError::BadValue { .. }
    ));
    assert!(matches!(
        parse(&layer("window = -1")),
        ConfigError::BadValue { .. }
    ));
    assert!(matches!(
        parse(&layer("pool = \"median\"")),
        ConfigError::BadValue { .. }
    ));
    assert!(matches!(
        parse(&layer("init = \"nowhere\"")),
        ConfigError::BadValue { .. }
    ));
    assert!(matches!(
        parse(&layer("window = 0")),
        ConfigError::Window { value: 0, .. }
    ));
    assert!(matches!(
        parse(&layer("window = 65")),
        ConfigError::WindowTooLarge { .. }
    ));
    assert!(matches!(
        parse(&layer("epochs = 0")),
        ConfigError::Epochs { .. }
    ));
    assert!(matches!(
        parse(&layer("subsample = 0")),
        ConfigError::Subsample { .. }
    ));
    let err = parse(&layer("activity_threshold = 1.7"));
    assert!(matches!(err, ConfigError::Network { .. }));
    assert!(err.to_string().contains("activity_threshold"), "{err}");
    assert!(matches!(
        parse(&layer(
            "network = \"gamma-gwr\"\nsubsample = 2\nshuffle = false"
        )),
        ConfigError::ContextSubsample { .. }
    ));
    assert!(matches!(
        parse(&layer("network = \"gamma-gwr\"\nshuffle = true")),
        ConfigError::ContextSubsample { .. }
    ));
    assert!(matches!(
        parse("[layers.pose]\ninputs = [\"motion\"]\nmax_nodes = 10\n"),
        ConfigError::ReservedName(_)
    ));
    assert!(matches!(
        parse("[layers.a]\ninputs = []\nmax_nodes = 10\n"),
        ConfigError::NoInputs(_)
    ));
    assert!(matches!(
        parse("[layers.a]\ninputs = [\"pose\", \"pose\"]\nmax_nodes = 10\n"),
        ConfigError::DuplicateInput { .. }
    ));
    assert!(matches!(
        parse("[layers.a]\ninputs = [\"b\"]\nmax_nodes = 10\n"),
        ConfigError::UnknownInput { .. }
    ));
    assert!(matches!(
        parse("[layers.a]\ninputs = [\"b\"]\nmax_nodes = 10\n[layers.b]\ninputs = [\"a\"]\nmax_nodes = 10\n"),
        ConfigError::Cycle(_)
    ));
    assert!(matches!(
        parse("[layers.a]\ninputs = [\"pose\"]\nmax_nodes = 10\n[layers.b]\ninputs = [\"motion\"]\nmax_nodes = 10\n"),
        ConfigError::Tops(t) if t.len() == 2
    ));
    assert!(matches!(
        parse("[layers.a]\ninputs = [\"pose\", \"motion\"]\nmax_nodes = 10\n[layers.b]\ninputs = [\"a\"]\nmax_nodes = 10\n"),
        ConfigError::StreamsMeetEarly(l) if l == "a"
    ));
    assert!(matches!(
        parse(&format!("decision_interval = 0\n{}", layer(""))),
        ConfigError::DecisionInterval(0)
    ));
    assert!(matches!(
        parse(&format!("vote_window = 0\n{}", layer(""))),
        ConfigError::VoteWindow(0)
    ));
    // The readout keys.
    let bad_key = |e: ConfigError, want: &str| {
        assert!(
            matches!(&e, ConfigError::BadValue { key, .. } if key == want),
            "{e}"
        );
        assert!(e.to_string().contains(want), "{e}");
    };
    bad_key(
        parse(&format!("frame_window = 0\n{}", layer(""))),
        "frame_window",
    );
    bad_key(
        parse(&format!("frame_window = -2\n{}", layer(""))),
        "frame_window",
    );
    bad_key(
        parse(&format!("readout_neighbours = 0\n{}", layer(""))),
        "readout_neighbours",
    );
    bad_key(
        parse(&format!("readout_neighbours = 65\n{}", layer(""))),
        "readout_neighbours",
    );
    bad_key(
        parse(&format!("readout_neighbours = \"many\"\n{}", layer(""))),
        "readout_neighbours",
    );
    let gamma_top = "readout_neighbours = 3\n[layers.a]\ninputs = [\"pose\"]\nmax_nodes = 10\n\
                     network = \"gamma-gwr\"\nshuffle = false\n";
    let err = parse(gamma_top);
    bad_key(err.clone(), "readout_neighbours");
    assert!(err.to_string().contains("gamma-gwr"), "{err}");
    assert!(ArchitectureConfig::from_toml_str(
        &gamma_top.replace("readout_neighbours = 3", "frame_window = 7")
    )
    .is_ok());
    let mut b = ArchitectureConfig::architecture_b();
    b.readout_neighbours = 2;
    assert!(matches!(b.validate(), Err(ConfigError::BadValue { .. })));
    let ok = ArchitectureConfig::from_toml_str(&format!(
        "readout_neighbours = 64\nframe_window = 100\n{}",
        layer("")
    ))
    .unwrap();
    assert_eq!((ok.readout_neighbours, ok.frame_window), (64, 100));
    let mut c = ArchitectureConfig::architecture_a();
    c.layers[1].name = "pose1".into();
    assert!(matches!(c.validate(), Err(ConfigError::DuplicateLayer(_))));
    // A valid minimal file, with an integer where a float is expected and the `input` shorthand.
    let ok = ArchitectureConfig::from_toml_str(
        "[layers.a]\ninput = \"pose\"\nmax_nodes = 10\nactivity_threshold = 1\n",
    )
    .unwrap();
    assert_eq!(ok.layers[0].window, 1);
}

/// A top layer whose window reaches back further than every training sequence is long gets no training
/// input: the error names it and its row count, and comes before any layer trains (the layers below it
/// would otherwise train for nothing; a model selection meets this on data sets of short clips).
#[test]
fn a_layer_without_training_inputs_fails_before_any_layer_trains() {
    let names = vec!["a".to_string(), "b".to_string()];
    let mut config = small(ArchitectureConfig::architecture_a());
    let top = config.layers.len() - 1;
    config.layers[top].stride = 60;
    let data: Vec<Array2<f64>> = (0..200)
        .map(|i| Array2::from_shape_fn((100, 4), |(t, j)| ((t * 7 + j * 3 + i) % 11) as f64))
        .collect();
    let seqs: Vec<TrainingSequence<'_>> = data
        .iter()
        .enumerate()
        .map(|(i, d)| TrainingSequence::labelled(d.view(), (i % 2) as u32))
        .collect();
    let mut calls = 0;
    let err = Hierarchy::train(&config, &names, &seqs, &mut |_| calls += 1).unwrap_err();
    match err {
        HierarchyError::Data(DataError::TooFewInputs { layer, rows }) => {
            assert_eq!(layer, config.layers[top].name);
            assert_eq!(rows, 0);
        }
        e => panic!("{e}"),
    }
    assert_eq!(calls, 0, "a layer trained before the error");
    // Without the long window the same data trains, and the progress is reported.
    config.layers[top].stride = 1;
    Hierarchy::train(&config, &names, &seqs, &mut |_| calls += 1).unwrap();
    assert!(calls > 0);
}

#[test]
fn bad_data_and_bad_files_are_errors_not_panics() {
    let names = vec!["a".to_string(), "b".to_string()];
    let config = small(ArchitectureConfig::architecture_a());
    let err = Hierarchy::train(&config, &names, &[], &mut |_| {}).unwrap_err();
    assert!(matches!(err, HierarchyError::Data(DataError::Empty)));
    let short = Array2::<f64>::zeros((3, 4));
    let err = Hierarchy::train(
        &config,
        &names,
        &[TrainingSequence::labelled(short.view(), 0)],
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(err, HierarchyError::Data(DataError::TooFewInputs { .. })),
        "{err}"
    );
    let mut nan = Array2::<f64>::zeros((30, 4));
    nan[[5, 2]] = f64::NAN;
    let err = Hierarchy::train(
        &config,
        &names,
        &[TrainingSequence::labelled(nan.view(), 0)],
        &mut |_| {},
    )
    .unwrap_err();
    assert!(matches!(
        err,
        HierarchyError::Data(DataError::NonFinite {
            frame: 5,
            column: 2,
            ..
        })
    ));
    let ok = Array2::from_shape_fn((40, 4), |(t, k)| ((t * (k + 1)) as f64 * 0.1).sin());
    let other = Array2::<f64>::zeros((40, 5));
    let err = Hierarchy::train(
        &config,
        &names,
        &[
            TrainingSequence::labelled(ok.view(), 0),
            TrainingSequence::labelled(other.view(), 1),
        ],
        &mut |_| {},
    )
    .unwrap_err();
    assert!(matches!(
        err,
        HierarchyError::Data(DataError::PoseDimension { .. })
    ));
    let err = Hierarchy::train(
        &config,
        &names,
        &[TrainingSequence::labelled(ok.view(), 7)],
        &mut |_| {},
    )
    .unwrap_err();
    assert!(matches!(
        err,
        HierarchyError::Data(DataError::LabelOutOfRange { .. })
    ));
    let err = Hierarchy::train(
        &config,
        &names,
        &[TrainingSequence::unlabelled(ok.view())],
        &mut |_| {},
    )
    .unwrap_err();
    assert!(matches!(err, HierarchyError::Data(DataError::NoLabels)));

    let (model, _) = Hierarchy::train(
        &config,
        &names,
        &[TrainingSequence::labelled(ok.view(), 1)],
        &mut |_| {},
    )
    .unwrap();
    let mut stream = model.stream();
    assert!(stream.push(&[0.0; 3]).is_err());
    assert!(stream.push(&[0.0, f64::INFINITY, 0.0, 0.0]).is_err());
    assert_eq!(stream.frames(), 0);
    assert!(model.predict_sequence(other.view()).is_err());
    // An empty sequence predicts nothing, without error.
    let empty = Array2::<f64>::zeros((0, 4));
    let p = model.predict_sequence(empty.view()).unwrap();
    assert!(p.frames.is_empty() && p.label.is_none());

    let bytes = model.to_bytes().unwrap();
    for i in (0..bytes.len() - som_core::persist::TRAILER_LEN).step_by(101) {
        let mut damaged = bytes.clone();
        damaged[i] ^= 0x10;
        assert!(
            matches!(
                Hierarchy::from_bytes(&damaged),
                Err(HierarchyError::Snapshot(SnapshotError::Damaged(_)))
            ),
            "byte {i}"
        );
    }
    assert!(matches!(
        Hierarchy::from_bytes(&bytes[..bytes.len() / 2]),
        Err(HierarchyError::Snapshot(SnapshotError::Decode(_)))
    ));
    assert!(matches!(
        Hierarchy::from_bytes(b"not a model"),
        Err(HierarchyError::Snapshot(SnapshotError::Decode(_)))
    ));
    #[derive(serde::Serialize)]
    struct Header {
        magic: &'static str,
        format_version: u32,
    }
    let future = rmp_serde::to_vec_named(&Header {
        magic: hierarchy::snapshot::MAGIC,
        format_version: 99,
    })
    .unwrap();
    assert!(matches!(
        Hierarchy::from_bytes(&future),
        Err(HierarchyError::Snapshot(SnapshotError::Version {
            found: 99,
            ..
        }))
    ));
    let dir = std::env::temp_dir().join(format!("hierarchy-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.msgpack");
    model.save(&path).unwrap();
    assert_eq!(Hierarchy::load(&path).unwrap().to_bytes().unwrap(), bytes);
    assert!(matches!(
        Hierarchy::load(dir.join("missing.msgpack")),
        Err(HierarchyError::Io { .. })
    ));
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(model.top().network().dim(), model.top().input_dim());
}

/// One trained model for the mutation test.
fn trained() -> &'static Hierarchy {
    static MODEL: std::sync::OnceLock<Hierarchy> = std::sync::OnceLock::new();
    MODEL.get_or_init(|| train_split(&small(ArchitectureConfig::architecture_b())).0)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 32, ..Default::default() })]

    /// Any mutation of a model file (bytes flipped, cut, inserted) is refused, or loads the same model.
    #[test]
    fn a_mutated_model_file_is_refused_or_identical(
        edits in proptest::collection::vec((0usize..1 << 20, 0u8..=255, 0u8..3), 1..4),
    ) {
        let bytes = trained().to_bytes().unwrap();
        let mut damaged = bytes.clone();
        som_core::persist::mutate(&mut damaged, &edits);
        if let Ok(loaded) = Hierarchy::from_bytes(&damaged) {
            proptest::prop_assert_eq!(loaded.to_bytes().unwrap(), bytes);
        }
    }
}

/// `train_until`: a `Break` from the progress callback stops the training with `Interrupted` (naming
/// the layer); always `Continue` gives the model `train` gives.
#[test]
fn train_until_stops_when_asked_and_otherwise_equals_train() {
    let (names, seqs) = synthetic();
    // Every sequence four times, so that a layer's epoch has more than the 4,096 rows between calls.
    let train: Vec<TrainingSequence> = (0..4)
        .flat_map(|_| seqs.iter())
        .map(|(_, l, p)| TrainingSequence::labelled(p.view(), *l))
        .collect();
    let rows: usize = seqs.iter().map(|(_, _, p)| 4 * p.nrows()).sum();
    assert!(rows > 4096, "{rows} rows");
    let config = small(ArchitectureConfig::architecture_a());
    let mut calls = 0;
    let err = Hierarchy::train_until(&config, &names, &train, &mut |_| {
        calls += 1;
        std::ops::ControlFlow::Break(())
    })
    .unwrap_err();
    assert_eq!(calls, 1);
    assert!(
        matches!(err, hierarchy::HierarchyError::Interrupted { ref layer, epoch: 1 } if !layer.is_empty()),
        "{err}"
    );
    // Continue throughout: the model of `train` (on the sequences once, to keep the test short).
    let once = &train[..seqs.len()];
    let (a, _) = Hierarchy::train_until(&config, &names, once, &mut |_| {
        std::ops::ControlFlow::Continue(())
    })
    .unwrap();
    let (b, _) = Hierarchy::train(&config, &names, once, &mut |_| {}).unwrap();
    assert_eq!(a.to_bytes().unwrap(), b.to_bytes().unwrap());
}

/// `torso_scaling`: the model scales raw 39-value frames itself, in training, batch and streaming: the
/// same model as training without it on frames scaled beforehand, the same answers from raw frames, and
/// the key survives the TOML round trip (written only when set).
#[test]
fn torso_scaling_is_applied_by_the_model_at_every_entry() {
    let (names, seqs) = synthetic();
    let mut scaled_config = small(ArchitectureConfig::architecture_a());
    let plain_config = scaled_config.clone();
    scaled_config.torso_scaling = true;
    let raw: Vec<TrainingSequence> = seqs
        .iter()
        .filter(|(s, _, _)| *s != 3)
        .map(|(_, l, p)| TrainingSequence::labelled(p.view(), *l))
        .collect();
    let pre: Vec<Array2<f64>> = seqs
        .iter()
        .filter(|(s, _, _)| *s != 3)
        .map(|(_, _, p)| hierarchy::torso_scaled(p.view()))
        .collect();
    let pre_seqs: Vec<TrainingSequence> = pre
        .iter()
        .zip(seqs.iter().filter(|(s, _, _)| *s != 3))
        .map(|(p, (_, l, _))| TrainingSequence::labelled(p.view(), *l))
        .collect();
    let (scaled, _) = Hierarchy::train(&scaled_config, &names, &raw, &mut |_| {}).unwrap();
    let (plain, _) = Hierarchy::train(&plain_config, &names, &pre_seqs, &mut |_| {}).unwrap();
    let (_, _, test) = seqs.iter().find(|(s, _, _)| *s == 3).unwrap();
    assert_eq!(test.ncols(), 39);
    assert!(
        hierarchy::torso_scaled(test.view()) != *test,
        "the scaling changes the frames"
    );
    let a = scaled.predict_sequence(test.view()).unwrap();
    let b = plain
        .predict_sequence(hierarchy::torso_scaled(test.view()).view())
        .unwrap();
    assert_eq!(a.label, b.label);
    let labels = |p: &hierarchy::SequencePrediction| -> Vec<Option<u32>> {
        p.frames.iter().map(|f| f.label).collect()
    };
    assert_eq!(labels(&a), labels(&b));
    // Streaming raw frames gives the batch answers.
    let mut stream = scaled.stream();
    let mut streamed = Vec::new();
    for row in test.rows() {
        streamed.push(stream.push(&row.to_vec()).unwrap().label);
    }
    assert_eq!(streamed, labels(&a));
    let text = scaled_config.to_toml_string();
    assert!(text.contains("torso_scaling = true"), "{text}");
    assert_eq!(
        ArchitectureConfig::from_toml_str(&text).unwrap(),
        scaled_config
    );
    assert!(!plain_config.to_toml_string().contains("torso_scaling"));
    let err = ArchitectureConfig::from_toml_str(
        &text.replace("torso_scaling = true", "torso_scaling = 1"),
    )
    .unwrap_err();
    assert!(err.to_string().contains("torso_scaling"), "{err}");
}

#[test]
fn torso_scaling_after_the_fact_matches_the_encoder() {
    let config = SynthConfig::single(Layout::Cad60, Action::ALL[0], 3);
    let s = generate(&config).unwrap().remove(0).skeleton;
    let poses = hip_relative(&s, PoseScaling::None).unwrap();
    let want = hip_relative(&s, PoseScaling::TorsoLength).unwrap();
    let got = hierarchy::torso_scaled(poses.view());
    assert_eq!(got.dim(), want.dim());
    for (a, b) in got.iter().zip(want.iter()) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
}

/// `stride`: a window of q vectors with stride s holds frames t - (q - 1) s, ..., t - s, t. Layer 2's
/// BMU at every frame is the node nearest to its layer-1 BMUs' weights at those frames; the warm-ups add
/// (q - 1) s per windowed layer; streaming gives the batch answers, the TOML and the model file keep the
/// stride, and a stride of 1 writes no key (the chapter's consecutive windows, the files as before).
#[test]
fn a_strided_window_reads_every_s_th_frame() {
    let plain = small(ArchitectureConfig::architecture_a());
    assert!(!plain.to_toml_string().contains("stride"));
    let strided = hierarchy::config::variant::variant(&plain, "stride4").unwrap();
    for l in &strided.layers {
        assert_eq!(l.stride, if l.window > 1 { 4 } else { 1 }, "{}", l.name);
    }
    let text = strided.to_toml_string();
    assert!(text.contains("stride = 4"), "{text}");
    assert_eq!(ArchitectureConfig::from_toml_str(&text).unwrap(), strided);
    let (model, test) = train_split(&strided);
    let layer = |name: &str| {
        model
            .layers()
            .iter()
            .position(|l| l.name() == name)
            .unwrap()
    };
    let (pose1, pose2, sts) = (layer("pose1"), layer("pose2"), layer("sts"));
    assert_eq!(model.layers()[pose2].stride(), 4);
    assert_eq!(model.layers()[pose2].start(), 8);
    // The STS reads pose2 (from 8) and motion2 (from 9) with its own window of 3 at stride 4.
    assert_eq!(model.layers()[sts].start(), 9 + 8);
    let net1 = model.layers()[pose1].network();
    let net2 = model.layers()[pose2].network();
    let (_, poses) = &test[0];
    let p = model.predict_sequence(poses.view()).unwrap();
    let mut checked = 0;
    for t in 8..poses.nrows() {
        let input: Vec<f64> = [t - 8, t - 4, t]
            .iter()
            .flat_map(|&f| net1.weight(p.layers[pose1][f].node).to_vec())
            .collect();
        let d = |n: usize| -> f64 {
            net2.weight(n)
                .iter()
                .zip(&input)
                .map(|(a, b)| (a - b) * (a - b))
                .sum()
        };
        let best = (0..net2.node_count())
            .min_by(|&a, &b| d(a).total_cmp(&d(b)))
            .unwrap();
        let got = p.layers[pose2][t - 8].node;
        assert!(
            got == best || d(got) == d(best),
            "frame {t}: BMU {got}, nearest {best}"
        );
        checked += 1;
    }
    assert!(checked > 20);
    let back = Hierarchy::from_bytes(&model.to_bytes().unwrap()).unwrap();
    assert_eq!(back.predict_sequence(poses.view()).unwrap(), p);
    let mut stream = model.stream();
    for (t, row) in poses.rows().into_iter().enumerate() {
        let out = stream.push(row.as_slice().unwrap()).unwrap();
        assert_eq!(out.label, p.frames[t].label, "frame {t}");
        assert_eq!(out.layers[sts].ready, t >= 17);
    }
    // A window spanning more than MAX_SPAN frames, or a stride of 0, is refused by name.
    let mut bad = plain.clone();
    bad.layer_mut("sts").unwrap().stride = 0;
    assert!(bad.validate().unwrap_err().to_string().contains("stride"));
    bad.layer_mut("sts").unwrap().stride = hierarchy::config::MAX_SPAN;
    assert!(bad.validate().unwrap_err().to_string().contains("stride"));
    assert!(hierarchy::config::variant::variant(&plain, "stride0").is_err());
    assert!(hierarchy::config::variant::variant(&plain, "stride1.5").is_err());
}

/// `motion = "speed"`: the motion stream carries one |P_t - P_(t-lag)| per joint (13 values for the
/// 39-value poses), the motion layer reads 13 values, the key is written only when set, and poses whose
/// width is not a multiple of 3 are refused by name.
#[test]
fn joint_speeds_as_the_motion() {
    let mut out = [0.0; 2];
    hierarchy::MotionEncoding::Speed.encode(
        &[3.0, 4.0, 0.0, 1.0, 1.0, 1.0],
        &[0.0, 0.0, 0.0, 1.0, 1.0, 2.0],
        &mut out,
    );
    assert_eq!(out, [5.0, 1.0]);
    assert_eq!(hierarchy::MotionEncoding::Speed.dim(39), Some(13));
    assert_eq!(hierarchy::MotionEncoding::Speed.dim(11), None);
    assert_eq!(hierarchy::MotionEncoding::Difference.dim(11), Some(11));
    let plain = small(ArchitectureConfig::architecture_a());
    assert!(!plain.to_toml_string().contains("motion ="));
    let config = hierarchy::config::variant::variant(&plain, "speed").unwrap();
    assert!(config.to_toml_string().contains("motion = \"speed\""));
    let (model, test) = train_split(&config);
    assert_eq!(model.motion_dim(), 13);
    assert_eq!(model.layer("motion1").unwrap().input_dim(), 13);
    assert_eq!(model.layer("motion2").unwrap().input_dim(), 3 * 13);
    assert_eq!(model.motion_scaler().dim(), 13);
    let (label, poses) = &test[0];
    assert!(
        model
            .predict_sequence(poses.view())
            .unwrap()
            .label
            .is_some(),
        "{label}"
    );
    // 11 values (not whole joints) are refused.
    let err = train_on_first_columns(&config, 11);
    assert!(err.to_string().contains("motion"), "{err}");
    assert!(err.to_string().contains("11"), "{err}");
}

/// `head_relative_hands`: the layers read the 39 values plus both hands minus the head (after the torso
/// scaling); the model still reads raw 39-value frames, in batch and streaming alike, saves and loads,
/// writes the key only when set, and refuses other widths by name.
#[test]
fn hands_relative_to_the_head_are_appended_inside_the_model() {
    let mut frame = vec![0.0; 39];
    frame[0..3].copy_from_slice(&[0.0, 4.0, 0.0]); // head
    frame[3..6].copy_from_slice(&[0.0, 2.0, 0.0]); // neck: torso length 2
    frame[15..18].copy_from_slice(&[1.0, 4.0, 1.0]); // left hand
    frame[24..27].copy_from_slice(&[-2.0, 0.0, 0.0]); // right hand
    let mut config = small(ArchitectureConfig::architecture_a());
    assert!(!config.to_toml_string().contains("head_relative_hands"));
    config.head_relative_hands = true;
    config.torso_scaling = true;
    let mut out = vec![0.0; hierarchy::scaling::feature_dim(&config, 39)];
    assert_eq!(out.len(), 45);
    hierarchy::scaling::frame_features(&config, &frame, &mut out);
    assert_eq!(&out[39..45], &[0.5, 0.0, 0.5, -1.0, -2.0, 0.0]);
    assert_eq!(out[1], 2.0);
    let text = config.to_toml_string();
    assert!(text.contains("head_relative_hands = true"), "{text}");
    assert_eq!(ArchitectureConfig::from_toml_str(&text).unwrap(), config);
    let (model, test) = train_split(&config);
    assert_eq!((model.pose_dim(), model.feature_dim()), (39, 45));
    assert_eq!(model.layer("pose1").unwrap().input_dim(), 45);
    let (_, poses) = &test[0];
    let batch = model.predict_sequence(poses.view()).unwrap();
    let back = Hierarchy::from_bytes(&model.to_bytes().unwrap()).unwrap();
    assert_eq!(back.predict_sequence(poses.view()).unwrap(), batch);
    let mut stream = model.stream();
    for (t, row) in poses.rows().into_iter().enumerate() {
        let out = stream.push(row.as_slice().unwrap()).unwrap();
        assert_eq!(out.label, batch.frames[t].label, "frame {t}");
    }
    assert!(stream.push(&[0.0; 45]).is_err());
    let err = train_on_first_columns(&config, 36);
    assert!(err.to_string().contains("head_relative_hands"), "{err}");
}

/// The error of training `config` on the synthetic sequences cut to their first `columns` values.
fn train_on_first_columns(config: &ArchitectureConfig, columns: usize) -> HierarchyError {
    let (names, seqs) = synthetic();
    let narrow: Vec<Array2<f64>> = seqs
        .iter()
        .map(|(_, _, p)| p.slice(ndarray::s![.., 0..columns]).to_owned())
        .collect();
    let train: Vec<TrainingSequence> = narrow
        .iter()
        .zip(&seqs)
        .map(|(p, (_, l, _))| TrainingSequence::labelled(p.view(), *l))
        .collect();
    Hierarchy::train(config, &names, &train, &mut |_| {}).unwrap_err()
}

/// The model format: version 2 for a model without the options version 2 lacks (byte for byte as
/// before, so older builds read it), version 3 with a stride, joint speeds or head-relative hands,
/// version 4 with the hand spread; a model relabelled as an older version (which an older build would
/// misread) is refused.
#[test]
fn models_are_written_in_the_oldest_format_that_holds_their_options() {
    use hierarchy::snapshot::{format_version, FORMAT_VERSION, FORMAT_VERSION_2, FORMAT_VERSION_3};
    let plain = small(ArchitectureConfig::architecture_a());
    assert_eq!(format_version(&plain), FORMAT_VERSION_2);
    for spec in ["hands", "speed", "stride2"] {
        let c = hierarchy::config::variant::variant(&plain, spec).unwrap();
        assert_eq!(format_version(&c), FORMAT_VERSION_3, "{spec}");
    }
    for spec in ["spread15", "hands+spread15"] {
        let c = hierarchy::config::variant::variant(&plain, spec).unwrap();
        assert_eq!(format_version(&c), FORMAT_VERSION, "{spec}");
    }
    for (spec, v) in [("hands", FORMAT_VERSION_3), ("spread9", FORMAT_VERSION)] {
        let config = hierarchy::config::variant::variant(&plain, spec).unwrap();
        let (model, _) = train_split(&config);
        let bytes = model.to_bytes().unwrap();
        for older in (FORMAT_VERSION_2..v).rev() {
            let relabelled = with_version(&bytes, older as u8);
            let err = Hierarchy::from_bytes(&relabelled).unwrap_err().to_string();
            assert!(err.contains(&format!("format version {older}")), "{err}");
            // The same document with its version set back loads (the relabelling alone broke it).
            let back = with_version(&relabelled, v as u8);
            assert_eq!(back, bytes);
        }
        assert!(Hierarchy::from_bytes(&bytes).is_ok());
    }
}

/// `hand_spread`: each hand coordinate's standard deviation over the last n frames (fewer at the
/// start) appended after the head-relative hands, inside the model; batch, streaming (after a reset
/// too) and a saved model agree frame by frame; the key is written only when set; other widths and an
/// over-long window are refused by name.
#[test]
fn the_hand_spread_is_appended_inside_the_model_and_streams_as_it_batches() {
    let mut config = small(ArchitectureConfig::architecture_a());
    assert!(!config.to_toml_string().contains("hand_spread"));
    config.hand_spread = 3;
    config.head_relative_hands = true;
    // The spread by hand: left hand x over 1, 2 and 3 frames of 0, 2, 4 (then 2, 4, 6).
    let mut poses = Array2::<f64>::zeros((4, 39));
    for t in 0..4 {
        poses[[t, 15]] = 2.0 * t as f64;
        poses[[t, 25]] = 1.0;
    }
    let prepared = hierarchy::scaling::prepared(&config, poses.view()).unwrap();
    assert_eq!(prepared.ncols(), 51);
    let want = [0.0, 1.0, (8.0f64 / 3.0).sqrt(), (8.0f64 / 3.0).sqrt()];
    for (t, w) in want.iter().enumerate() {
        assert!((prepared[[t, 45]] - w).abs() < 1e-12, "frame {t}");
        // The right hand's y never moves; nothing else of the hands moves either.
        assert_eq!(&prepared.row(t).as_slice().unwrap()[46..51], &[0.0; 5]);
    }
    let text = config.to_toml_string();
    assert!(text.contains("hand_spread = 3"), "{text}");
    assert_eq!(ArchitectureConfig::from_toml_str(&text).unwrap(), config);
    let (model, test) = train_split(&config);
    assert_eq!((model.pose_dim(), model.feature_dim()), (39, 51));
    assert_eq!(model.layer("pose1").unwrap().input_dim(), 51);
    let back = Hierarchy::from_bytes(&model.to_bytes().unwrap()).unwrap();
    let mut stream = model.stream();
    let footprint = stream.footprint();
    for (_, poses) in test.iter().take(2) {
        let batch = model.predict_sequence(poses.view()).unwrap();
        assert_eq!(back.predict_sequence(poses.view()).unwrap(), batch);
        stream.reset();
        for (t, row) in poses.rows().into_iter().enumerate() {
            let out = stream.push(row.as_slice().unwrap()).unwrap();
            assert_eq!(out.label, batch.frames[t].label, "frame {t}");
            assert_eq!(out.confidence, batch.frames[t].confidence, "frame {t}");
        }
    }
    assert_eq!(stream.footprint(), footprint, "pushing grows no buffer");
    let err = train_on_first_columns(&config, 36);
    assert!(err.to_string().contains("head_relative_hands"), "{err}");
    config.head_relative_hands = false;
    let err = train_on_first_columns(&config, 36);
    assert!(err.to_string().contains("hand_spread"), "{err}");
    config.hand_spread = hierarchy::config::MAX_HAND_SPREAD + 1;
    let err = config.validate().unwrap_err().to_string();
    assert!(err.contains("hand_spread"), "{err}");
}

/// A sealed model file with its format version (the first `format_version` key's fixint) set to `v`.
fn with_version(bytes: &[u8], v: u8) -> Vec<u8> {
    let (document, _) = som_core::persist::unseal(bytes).unwrap();
    let mut document = document.to_vec();
    let key = b"format_version";
    let at = document
        .windows(key.len())
        .position(|w| w == key)
        .expect("the version key")
        + key.len();
    assert!(document[at] <= 0x7f, "a positive fixint");
    document[at] = v;
    som_core::persist::seal(document)
}
