//! Model selection (`hierarchy::select`): readouts from one training, the leave-one-subject-out choice,
//! independence of the thread count.

use crate::hierarchy::{small, synthetic};
use hierarchy::select::LabelledSequence;
use hierarchy::{ArchitectureConfig, DataError, HierarchyError};

/// The class names and the synthetic sequences of the subjects and labels `keep` accepts.
fn labelled(keep: impl Fn(usize, u32) -> bool) -> (Vec<String>, Vec<LabelledSequence>) {
    let (names, seqs) = synthetic();
    let out = seqs
        .iter()
        .filter(|(s, l, _)| keep(*s, *l))
        .enumerate()
        .map(|(i, (s, l, p))| LabelledSequence {
            id: format!("seq{i}"),
            subject: *s as u32,
            label: *l,
            poses: p.clone(),
            feet: None,
        })
        .collect();
    (names, out)
}

#[test]
fn model_selection_leaves_one_subject_out_and_does_not_depend_on_the_thread_count() {
    use hierarchy::select;
    let (names, labelled) = labelled(|s, _| s < 3);
    let refs: Vec<&LabelledSequence> = labelled.iter().collect();
    assert_eq!(select::subjects(&refs), vec![0, 1, 2]);
    let base = small(ArchitectureConfig::architecture_a());
    let specs = ["preset".to_string(), "mirror".to_string()];
    let grid = select::candidates(&base, &specs, true, 7).unwrap();
    assert_eq!(grid.len(), 2);
    assert!(!grid[0].mirror && grid[1].mirror);
    assert_eq!(
        grid[0].readouts[0],
        (1, 1),
        "the chapter's readout comes first"
    );
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| select::select(&(), &grid, &names, &refs).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert_eq!((one.candidate, one.readout), (two.candidate, two.readout));
    for (a, b) in one.scores.iter().flatten().zip(two.scores.iter().flatten()) {
        assert_eq!(a.f_frame.to_bits(), b.f_frame.to_bits());
        assert_eq!(a.sequence_accuracy.to_bits(), b.sequence_accuracy.to_bits());
    }
    // The choice is the best mean validation F, and it beats chance on these five actions.
    let best = one
        .scores
        .iter()
        .flatten()
        .map(|v| v.f_frame)
        .fold(f64::NEG_INFINITY, f64::max);
    let r = grid[one.candidate]
        .readouts
        .iter()
        .position(|&r| r == one.readout)
        .unwrap();
    assert_eq!(one.scores[one.candidate][r].f_frame, best);
    assert!(best > 2.0 / names.len() as f64, "validation F {best}");
    // The scores are the means over the folds that leave one training subject out.
    let fold = |held: u32| {
        let tr: Vec<&LabelledSequence> =
            refs.iter().copied().filter(|s| s.subject != held).collect();
        let te: Vec<&LabelledSequence> =
            refs.iter().copied().filter(|s| s.subject == held).collect();
        select::evaluate_readouts(&grid[0].config, &names, &tr, &te, &grid[0].readouts).unwrap()
    };
    let folds: Vec<_> = (0..3).map(fold).collect();
    for r in 0..grid[0].readouts.len() {
        let mean = folds
            .iter()
            .map(|f| f[r].confusion.metrics().f_score)
            .sum::<f64>()
            / 3.0;
        assert!((one.scores[0][r].f_frame - mean).abs() < 1e-12);
    }
    // The sequence vote: of the chosen pair, the vote with the higher validation sequence accuracy (a
    // tie keeps the candidate's own), and `chosen` carries it.
    let v = one.scores[one.candidate][r];
    let own = grid[one.candidate].config.sequence_vote;
    let want = if v.sequence_accuracy_majority > v.sequence_accuracy_histograms {
        hierarchy::SequenceVote::Majority
    } else if v.sequence_accuracy_histograms > v.sequence_accuracy_majority {
        hierarchy::SequenceVote::Histograms
    } else {
        own
    };
    assert_eq!(one.sequence_vote, want);
    assert_eq!(one.chosen(&grid).config.sequence_vote, want);
    assert_eq!(
        v.sequence_accuracy.to_bits(),
        v.sequence_accuracy_by(own).to_bits(),
        "the candidate's own vote is one of the two"
    );
    assert!(matches!(
        select::select(&(), &[], &names, &refs),
        Err(HierarchyError::Data(DataError::NoCandidates))
    ));
}

#[test]
fn a_sliding_majority_follows_the_last_w_decisions() {
    use hierarchy::select::sliding_majority;
    let l = [Some(0), Some(1), Some(1), None, Some(0), Some(0), Some(0)];
    let m = sliding_majority(&l, 3, 2);
    let want = [0, 0, 1, 1, 0, 0, 0].map(Some);
    assert_eq!(m, want.to_vec());
    assert_eq!(sliding_majority(&[None, None], 5, 2), vec![None, None]);
}

#[test]
fn the_readout_grid_starts_with_the_chapters_and_keeps_k_1_over_a_context_top() {
    use hierarchy::select::{readout_grid, FRAME_WINDOWS, READOUT_NEIGHBOURS};
    let a = ArchitectureConfig::architecture_a();
    let ra = readout_grid(&a, false);
    assert_eq!(ra.len(), READOUT_NEIGHBOURS.len() * FRAME_WINDOWS.len());
    assert_eq!(ra[0], (1, 1));
    assert!(ra.contains(&(9, 31)));
    // Architecture B's top is a Gamma-GWR: the window only.
    let rb = readout_grid(&ArchitectureConfig::architecture_b(), false);
    assert_eq!(
        rb,
        FRAME_WINDOWS.iter().map(|&w| (1, w)).collect::<Vec<_>>()
    );
    assert_eq!(readout_grid(&a, true), vec![(1, 1), (1, 5), (3, 1), (3, 5)]);
}

#[test]
fn readouts_scored_in_one_training_equal_a_config_with_that_readout() {
    use hierarchy::select::{evaluate, evaluate_readouts};
    let (names, labelled) = labelled(|s, l| s < 2 && l < 3);
    let classes = names[..3].to_vec();
    // Subject 1 trains: the model test above trains on subject 0's sequences with the same
    // architecture, and two trainings of one key at once would keep either one's time.
    let train: Vec<&LabelledSequence> = labelled.iter().filter(|s| s.subject == 1).collect();
    let test: Vec<&LabelledSequence> = labelled.iter().filter(|s| s.subject == 0).collect();
    let arch = small(ArchitectureConfig::architecture_a());
    let readouts = [(1, 1), (3, 5), (1, 15)];
    let all = evaluate_readouts(&arch, &classes, &train, &test, &readouts).unwrap();
    assert_eq!(all.len(), 3);
    for (e, &(k, w)) in all.iter().zip(&readouts) {
        let mut c = arch.clone();
        c.readout_neighbours = k;
        c.frame_window = w;
        let one = evaluate(&c, &classes, &train, &test).unwrap();
        assert_eq!(one.confusion, e.confusion, "readout {k} {w}");
        assert_eq!(one.sequence_confusion, e.sequence_confusion);
        assert_eq!(one.window_confusion, e.window_confusion);
        assert_eq!(
            one.sequence_confusion_majority,
            e.sequence_confusion_majority
        );
        assert_eq!(
            one.sequence_confusion_histograms,
            e.sequence_confusion_histograms
        );
    }
}

#[test]
fn both_sequence_votes_come_with_every_prediction_and_the_configured_one_is_the_label() {
    use hierarchy::{Hierarchy, SequenceVote, TrainingSequence};
    let (names, labelled) = labelled(|s, l| s < 2 && l < 3);
    let classes = names[..3].to_vec();
    let seqs: Vec<TrainingSequence> = labelled
        .iter()
        .filter(|s| s.subject == 0)
        .map(|s| TrainingSequence::labelled(s.poses.view(), s.label))
        .collect();
    let mut by_vote = Vec::new();
    for vote in [SequenceVote::Majority, SequenceVote::Histograms] {
        let mut arch = small(ArchitectureConfig::architecture_a());
        arch.sequence_vote = vote;
        let (model, _) = Hierarchy::train(&arch, &classes, &seqs, &mut |_| {}).unwrap();
        let mut votes = Vec::new();
        for s in labelled.iter().filter(|s| s.subject == 1) {
            let p = model.predict_sequence(s.poses.view()).unwrap();
            assert_eq!(p.label, p.votes.get(vote));
            assert_eq!(
                p.votes.majority,
                hierarchy::majority(p.decisions.iter().map(|d| d.label), classes.len())
            );
            votes.push(p.votes);
        }
        by_vote.push(votes);
    }
    // The vote changes only how the sequence is labelled, not training or the frames.
    assert_eq!(by_vote[0], by_vote[1]);
}

#[test]
fn a_candidate_written_as_an_overlay_reads_back_the_same() {
    use hierarchy::select::{self, Candidate};
    let base = small(ArchitectureConfig::architecture_a());
    let specs: Vec<String> = select::DEFAULT_GRID.iter().map(|s| s.to_string()).collect();
    for c in select::candidates(&base, &specs, false, 7).unwrap() {
        let text = c.overlay(&base, 7).unwrap();
        assert_eq!(text.contains("mirror = true\n"), c.mirror);
        assert_eq!(text.contains("feet = true\n"), c.feet);
        let back = Candidate::from_overlay(&base, &c.name, &text, false, 7).unwrap();
        assert_eq!(back.config, c.config, "{}:\n{text}", c.name);
        assert_eq!(
            (back.mirror, back.feet, &back.readouts),
            (c.mirror, c.feet, &c.readouts)
        );
    }
    assert!(select::DEFAULT_GRID.iter().any(|s| s.ends_with("+feet")));
    let e = Candidate::from_overlay(&base, "x", "mirror = 2", false, 7).unwrap_err();
    assert!(e.to_string().contains("mirror"), "{e}");
    let e = Candidate::from_overlay(&base, "x", "feet = \"yes\"", false, 7).unwrap_err();
    assert!(e.to_string().contains("feet"), "{e}");
}

#[test]
fn a_candidate_with_the_feet_trains_and_reads_them_beside_the_joints_and_mirrors_them() {
    use hierarchy::select::{self, LabelledSequence};
    let (names, plain) = labelled(|s, _| s < 3);
    // Stand-in feet: 6 values a frame derived from the frame (the knees pushed down), so they differ
    // between the frames and between the sides.
    let feet_of = |p: &ndarray::Array2<f64>| {
        ndarray::Array2::from_shape_fn((p.nrows(), 6), |(t, c)| {
            let knee = if c < 3 { 10 } else { 12 };
            p[[t, 3 * knee + c % 3]] - if c % 3 == 1 { 0.4 } else { 0.0 }
        })
    };
    let with: Vec<LabelledSequence> = plain
        .iter()
        .map(|s| LabelledSequence {
            feet: Some(feet_of(&s.poses)),
            ..s.clone()
        })
        .collect();
    // The same data as 45-value frames, read by a candidate without the feet.
    let wide: Vec<LabelledSequence> = with
        .iter()
        .map(|s| LabelledSequence {
            poses: s.input(45).into_owned(),
            feet: None,
            ..s.clone()
        })
        .collect();
    assert!(with
        .iter()
        .all(|s| s.has_feet() && s.input(45).ncols() == 45));
    assert_eq!(
        with[0].input(39).ncols(),
        39,
        "a 39-value model reads the poses as they are"
    );
    let base = small(ArchitectureConfig::architecture_a());
    let specs = [
        "torso+mirror+hands+feet".to_string(),
        "torso+mirror+hands".to_string(),
    ];
    let grid = select::candidates(&base, &specs, true, 7).unwrap();
    assert!(grid[0].feet && !grid[1].feet && grid[0].mirror);
    let part = |v: &[LabelledSequence], test: bool| -> Vec<LabelledSequence> {
        v.iter()
            .filter(|s| (s.subject == 2) == test)
            .cloned()
            .collect()
    };
    fn refs(v: &[LabelledSequence]) -> Vec<&LabelledSequence> {
        v.iter().collect()
    }
    let (tr, te) = (part(&with, false), part(&with, true));
    let (sets_tr, sets_te) = select::candidate_sets(&grid[0], &refs(&tr), &refs(&te));
    assert!(sets_tr
        .iter()
        .chain(&sets_te)
        .all(|s| s.poses.ncols() == 45));
    // The mirrored copy of a sequence with its feet is the mirror of the 45-value frames.
    let n = tr.len();
    assert_eq!(sets_tr.len(), 2 * n);
    assert_eq!(
        sets_tr[n].poses,
        features::encode::mirrored(&wide.iter().find(|w| w.id == tr[0].id).unwrap().poses)
    );
    // Candidate `c` trained on `data`'s subjects other than 2, tested on subject 2: the frame and
    // sequence confusion counts of each readout.
    let scores = |c: usize, data: &[LabelledSequence]| {
        let (tr, te) = (part(data, false), part(data, true));
        select::evaluate_candidate_readouts(
            &grid[c],
            &names,
            &refs(&tr),
            &refs(&te),
            &grid[c].readouts,
        )
        .unwrap()
        .into_iter()
        .map(|e| (e.confusion.counts, e.sequence_confusion.counts))
        .collect::<Vec<_>>()
    };
    assert_eq!(scores(0, &with), scores(1, &wide));
    // A candidate without the feet never sees them: the same scores as on the sequences without.
    assert_eq!(scores(1, &with), scores(1, &plain));
    assert!(select::all_have_feet(&refs(&with)) && !select::all_have_feet(&refs(&plain)));
    // In a selection the candidate with the feet is a model of its own, not a twin of the one without
    // (the same architecture): its scores are the scores of the 45-value frames.
    let chosen = select::select(&(), &grid, &names, &refs(&with)).unwrap();
    let alone = select::select(&(), &grid[1..], &names, &refs(&wide)).unwrap();
    assert_eq!(
        format!("{:?}", chosen.scores[0]),
        format!("{:?}", alone.scores[0])
    );
}

#[test]
fn grouped_folds_leave_several_subjects_out_at_once() {
    use hierarchy::select;
    assert_eq!(
        select::validation_folds(&[1, 2, 3, 4, 5, 6, 7], 3),
        vec![vec![1, 4, 7], vec![2, 5], vec![3, 6]]
    );
    assert_eq!(
        select::validation_folds(&[2, 9], 3),
        vec![vec![2], vec![9]],
        "one fold a person when there are no more persons than folds"
    );
    assert_eq!(select::validation_folds(&[4, 5], 0), vec![vec![4, 5]]);
    let (names, labelled) = labelled(|s, _| s < 3);
    let refs: Vec<&LabelledSequence> = labelled.iter().collect();
    let base = small(ArchitectureConfig::architecture_a());
    let grid = select::candidates(&base, &["preset".to_string()], true, 7).unwrap();
    let chosen = select::select_folds(&(), &grid, &names, &refs, 2).unwrap();
    // Two folds: subjects 0 and 2 left out together, then subject 1.
    let fold = |held: &[u32]| {
        let tr: Vec<&LabelledSequence> = refs
            .iter()
            .copied()
            .filter(|s| !held.contains(&s.subject))
            .collect();
        let te: Vec<&LabelledSequence> = refs
            .iter()
            .copied()
            .filter(|s| held.contains(&s.subject))
            .collect();
        select::evaluate_readouts(&grid[0].config, &names, &tr, &te, &grid[0].readouts).unwrap()
    };
    let folds = [fold(&[0, 2]), fold(&[1])];
    for r in 0..grid[0].readouts.len() {
        let mean = folds
            .iter()
            .map(|f| f[r].confusion.metrics().f_score)
            .sum::<f64>()
            / 2.0;
        assert!((chosen.scores[0][r].f_frame - mean).abs() < 1e-12);
    }
}

/// The default grid, on both architectures, copes with sequences barely longer than the short windows
/// (MSR Action3D has recordings of about a dozen frames): a candidate trains, and every test sequence is
/// counted once, or (a top layer looking 123 frames back) it cannot be trained on them, says so, and the
/// selection scores it 0 and chooses among the others.
#[test]
fn the_default_grid_runs_on_very_short_sequences() {
    use hierarchy::select;
    let (names, mut labelled) = labelled(|s, _| s < 3);
    for s in &mut labelled {
        let keep = s.poses.nrows().min(12);
        s.poses = s.poses.slice(ndarray::s![..keep, ..]).to_owned();
    }
    let train: Vec<&LabelledSequence> = labelled.iter().filter(|s| s.subject != 2).collect();
    let test: Vec<&LabelledSequence> = labelled.iter().filter(|s| s.subject == 2).collect();
    let specs: Vec<String> = select::DEFAULT_GRID.iter().map(|s| s.to_string()).collect();
    for base in [
        small(ArchitectureConfig::architecture_a()),
        small(ArchitectureConfig::architecture_b()),
    ] {
        let grid = select::candidates(&base, &specs, true, 7).unwrap();
        let mut trainable = Vec::new();
        for candidate in &grid {
            match select::evaluate_candidate_readouts(
                candidate,
                &names,
                &train,
                &test,
                &candidate.readouts,
            ) {
                Ok(e) => {
                    trainable.push(candidate.name.clone());
                    for r in &e {
                        let c = &r.sequence_confusion;
                        let counted: u64 = c.counts.iter().flatten().sum::<u64>()
                            + c.unassigned.iter().sum::<u64>();
                        assert_eq!(counted as usize, test.len(), "{}", candidate.name);
                    }
                }
                Err(e) => {
                    assert!(
                        candidate.config.layers.iter().any(|l| l.span() > 12),
                        "{}: {e}",
                        candidate.name
                    );
                    assert!(e.to_string().contains("too short for the windows"), "{e}");
                }
            }
        }
        assert!(!trainable.is_empty(), "{}", base.name);
        // Architecture A's 123-frame top cannot be trained on 12 frames (B's top has no window).
        let long = grid
            .iter()
            .any(|c| c.config.layers.iter().any(|l| l.span() > 100));
        assert_eq!(trainable.len() < grid.len(), long, "{}", base.name);
        let refs: Vec<&LabelledSequence> = labelled.iter().collect();
        let chosen = select::select(&(), &grid, &names, &refs).unwrap();
        assert!(
            trainable.contains(&grid[chosen.candidate].name),
            "{}: chose {}",
            base.name,
            grid[chosen.candidate].name
        );
        if trainable.len() < grid.len() {
            let lost = grid
                .iter()
                .position(|c| !trainable.contains(&c.name))
                .unwrap();
            assert!(chosen.scores[lost]
                .iter()
                .all(|v| v.f_frame == 0.0 && v.sequence_accuracy == 0.0));
        }
    }
}

#[test]
fn every_frame_of_a_test_sequence_is_labelled_whatever_the_warm_up() {
    use hierarchy::select;
    let (names, labelled) = labelled(|s, _| s < 3);
    let train: Vec<&LabelledSequence> = labelled.iter().filter(|s| s.subject != 2).collect();
    let config = small(ArchitectureConfig::architecture_a());
    let seqs: Vec<hierarchy::TrainingSequence> = train
        .iter()
        .map(|s| hierarchy::TrainingSequence::labelled(s.poses.view(), s.label))
        .collect();
    let (model, _) = hierarchy::Hierarchy::train(&config, &names, &seqs, &mut |_| {}).unwrap();
    let warm = model.warm_up();
    assert!(warm > 2, "warm-up {warm}");
    // Clips of 1, 2 and warm-up frames: alone the model labels none of their frames.
    let clips: Vec<LabelledSequence> = [1, 2, warm]
        .iter()
        .map(|&n| {
            let s = labelled.iter().find(|s| s.subject == 2).unwrap();
            LabelledSequence {
                poses: s.poses.slice(ndarray::s![..n, ..]).to_owned(),
                ..s.clone()
            }
        })
        .collect();
    for c in &clips {
        assert_eq!(model.predict_sequence(c.poses.view()).unwrap().label, None);
        let padded = select::padded_for_warm_up(&model, c.poses.view()).unwrap();
        assert_eq!(padded.nrows(), warm + c.poses.nrows());
        assert_eq!(padded.row(0), c.poses.row(0));
        assert_eq!(padded.row(warm), c.poses.row(0));
        let p = model.predict_sequence(padded.view()).unwrap();
        // Every frame of the clip's own is labelled, none of the copies.
        assert_eq!(
            p.frames.iter().filter(|f| f.label.is_some()).count(),
            c.poses.nrows()
        );
        assert!(p.frames[..warm].iter().all(|f| f.label.is_none()));
    }
    // A sequence past the warm-up is padded too: every frame of its own is labelled.
    let long = labelled.iter().find(|s| s.subject == 2).unwrap();
    assert!(long.poses.nrows() > warm);
    let padded = select::padded_for_warm_up(&model, long.poses.view()).unwrap();
    let p = model.predict_sequence(padded.view()).unwrap();
    assert_eq!(
        p.frames.iter().filter(|f| f.label.is_some()).count(),
        long.poses.nrows()
    );
    let unpadded = model.predict_sequence(long.poses.view()).unwrap();
    assert_eq!(
        unpadded.frames.iter().filter(|f| f.label.is_some()).count(),
        long.poses.nrows() - warm
    );
    assert!(
        select::padded_for_warm_up(&model, long.poses.view().slice(ndarray::s![..0, ..])).is_none()
    );
    // In an evaluation each clip counts with a label and its frames as decisions.
    let test: Vec<&LabelledSequence> = clips.iter().collect();
    let e = select::evaluate(&config, &names, &train, &test).unwrap();
    assert_eq!(e.sequence_confusion.unassigned.iter().sum::<u64>(), 0);
    let frames: u64 = e.confusion.counts.iter().flatten().sum();
    assert_eq!(frames as usize, 1 + 2 + warm);
}

#[test]
fn scaling_the_thresholds_by_one_leaves_the_architecture_as_it_is() {
    use hierarchy::config::variant::scale_thresholds;
    let mut a = ArchitectureConfig::architecture_a();
    // 0.35 does not survive exp(-(-ln a)) to the bit.
    if let Some(t) = hierarchy::config::variant::activity_threshold_mut(&mut a.layers[0].network) {
        *t = 0.35;
    }
    assert_eq!(scale_thresholds(&a, 1.0), a);
    assert_ne!(scale_thresholds(&a, 2.0), a);
}

#[test]
fn the_memo_hands_out_the_model_a_new_training_makes() {
    use hierarchy::memo::{set_capacity, stats, train_memoised};
    use hierarchy::{Hierarchy, SequenceVote, TrainingSequence};
    let (names, labelled) = labelled(|s, l| s == 0 && l < 3);
    let classes = names[..3].to_vec();
    let seqs: Vec<TrainingSequence> = labelled
        .iter()
        .map(|s| TrainingSequence::labelled(s.poses.view(), s.label))
        .collect();
    let arch = small(ArchitectureConfig::architecture_a());
    let (fresh, fresh_report) = Hierarchy::train(&arch, &classes, &seqs, &mut |_| {}).unwrap();
    // Other tests of this binary may train meanwhile (through the memo once it is on): a large
    // capacity keeps this test's entry, and the counts are compared as lower bounds.
    set_capacity(256);
    let (first, report, seconds) = train_memoised(&arch, &classes, &seqs).unwrap();
    assert_eq!(
        first, fresh,
        "the memo's first training is a plain training"
    );
    let nodes =
        |r: &hierarchy::TrainingReport| r.layers.iter().map(|l| l.nodes).collect::<Vec<_>>();
    assert_eq!(nodes(&report), nodes(&fresh_report));
    assert!(seconds > 0.0);
    // The same training with another readout and vote: served from the memo, with the asked readout.
    let mut other = arch.clone();
    other.readout_neighbours = 3;
    other.frame_window = 15;
    other.sequence_vote = SequenceVote::Histograms;
    let (hits, _) = stats();
    let (second, _, again) = train_memoised(&other, &classes, &seqs).unwrap();
    assert!(stats().0 > hits, "a repeated training is a hit");
    assert_eq!(
        again.to_bits(),
        seconds.to_bits(),
        "the first training's time"
    );
    assert_eq!(second.config(), &other);
    let (direct, _) = Hierarchy::train(&other, &classes, &seqs, &mut |_| {}).unwrap();
    assert_eq!(second, direct);
    // Another seed, or other data, is another training.
    let mut seeded = arch.clone();
    seeded.seed += 1;
    let (_, misses) = stats();
    let (third, _, _) = train_memoised(&seeded, &classes, &seqs).unwrap();
    assert!(stats().1 > misses, "another seed is trained");
    assert_ne!(third, fresh);
    let (_, misses) = stats();
    let (fourth, _, _) = train_memoised(&arch, &classes, &seqs[1..]).unwrap();
    assert!(stats().1 > misses, "other sequences are trained");
    assert_ne!(fourth, fresh);
}

#[test]
fn the_memo_hands_out_the_scores_a_new_evaluation_makes_and_keys_them_by_test_and_readouts() {
    use hierarchy::memo::{evaluation_hits, set_capacity};
    use hierarchy::select::{evaluate_readouts, Evaluation};
    let (names, labelled) = labelled(|s, l| s < 2 && l < 3);
    let classes = names[..3].to_vec();
    // Subject 1 trains: the model test above trains on subject 0's sequences with the same
    // architecture, and two trainings of one key at once would keep either one's time.
    let train: Vec<&LabelledSequence> = labelled.iter().filter(|s| s.subject == 1).collect();
    let test: Vec<&LabelledSequence> = labelled.iter().filter(|s| s.subject == 0).collect();
    let arch = small(ArchitectureConfig::architecture_a());
    let readouts = [(1, 1), (3, 5)];
    let same = |a: &[Evaluation], b: &[Evaluation]| {
        a.len() == b.len()
            && a.iter().zip(b).all(|(x, y)| {
                (
                    &x.confusion,
                    &x.window_confusion,
                    &x.sequence_confusion,
                    &x.sequence_confusion_majority,
                    &x.sequence_confusion_histograms,
                    x.train_frames,
                    &x.nodes,
                ) == (
                    &y.confusion,
                    &y.window_confusion,
                    &y.sequence_confusion,
                    &y.sequence_confusion_majority,
                    &y.sequence_confusion_histograms,
                    y.train_frames,
                    &y.nodes,
                )
            })
    };
    // Other tests of this binary use the memo meanwhile (it is process-wide, so it is not turned off
    // here): a large capacity keeps this test's entries, and the hit count is a lower bound.
    set_capacity(256);
    let first = evaluate_readouts(&arch, &classes, &train, &test, &readouts).unwrap();
    let hits = evaluation_hits();
    let again = evaluate_readouts(&arch, &classes, &train, &test, &readouts).unwrap();
    assert!(
        evaluation_hits() > hits,
        "a repeated evaluation is served whole"
    );
    assert!(same(&again, &first));
    assert_eq!(
        again[0].train_seconds.to_bits(),
        first[0].train_seconds.to_bits()
    );
    // Other test sequences are tested: their frames and sequences are counted, not the first set's.
    let frames =
        |seqs: &[&LabelledSequence]| seqs.iter().map(|s| s.poses.nrows() as u64).sum::<u64>();
    let fewer = evaluate_readouts(&arch, &classes, &train, &test[1..], &readouts).unwrap();
    assert_eq!(fewer[0].confusion.metrics().samples, frames(&test[1..]));
    assert_eq!(first[0].confusion.metrics().samples, frames(&test));
    assert_eq!(
        fewer[1].sequence_confusion.metrics().samples,
        test.len() as u64 - 1
    );
    // Other readouts are read: one readout asked alone gives what it gave among others.
    let one = evaluate_readouts(&arch, &classes, &train, &test, &readouts[1..]).unwrap();
    assert_eq!(one.len(), 1);
    assert!(same(&one, &first[1..]));
    assert!(
        !same(&one, &first[..1]),
        "the two readouts label differently here"
    );
}

#[test]
fn longest_first_runs_the_costliest_first_and_answers_in_job_order() {
    use hierarchy::select::longest_first;
    use std::sync::Mutex;
    let jobs: Vec<u32> = vec![3, 9, 1, 9, 5];
    let run = |threads: usize| {
        let started = Mutex::new(Vec::new());
        let out = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                longest_first(
                    &jobs,
                    |&j| f64::from(j),
                    |&j| {
                        started.lock().unwrap().push(j);
                        Ok(j * 10)
                    },
                )
            })
            .unwrap();
        (out, started.into_inner().unwrap())
    };
    let (one, order) = run(1);
    assert_eq!(one, vec![30, 90, 10, 90, 50], "results in job order");
    assert_eq!(
        order,
        vec![9, 9, 5, 3, 1],
        "one worker takes the costliest first"
    );
    let (two, mut started) = run(2);
    assert_eq!(two, one);
    started.sort();
    assert_eq!(started, vec![1, 3, 5, 9, 9], "every job runs once");
    // The first error in job order, whatever ran first.
    let r = longest_first(
        &jobs,
        |&j| f64::from(j),
        |&j| {
            if j == 3 || j == 5 {
                Err(hierarchy::HierarchyError::Data(
                    hierarchy::DataError::NoCandidates,
                ))
            } else {
                Ok(j)
            }
        },
    );
    assert!(matches!(
        r,
        Err(hierarchy::HierarchyError::Data(
            hierarchy::DataError::NoCandidates
        ))
    ));
    let empty: Vec<u32> = Vec::new();
    assert!(longest_first(&empty, |_| 0.0, |&j| Ok(j))
        .unwrap()
        .is_empty());
}

/// Several grids selected in one pool give each grid the selection it gets alone; successive halving
/// trains every candidate on the first fold, and only the better half there (rounded up) go on and can be
/// chosen.
#[test]
fn grids_selected_together_and_halved_keep_their_choices() {
    use hierarchy::select::{self, Schedule};
    let (names, labelled) = labelled(|s, _| s < 3);
    let refs: Vec<&LabelledSequence> = labelled.iter().collect();
    let base = small(ArchitectureConfig::architecture_a());
    let specs = ["preset".to_string(), "mirror".to_string()];
    let a = select::candidates(&base, &specs, true, 7).unwrap();
    let b = select::candidates(&base, &["torso".to_string()], true, 8).unwrap();
    let bits = |s: &select::Selection| -> Vec<u64> {
        s.scores
            .iter()
            .flatten()
            .flat_map(|v| [v.f_frame.to_bits(), v.sequence_accuracy.to_bits()])
            .collect()
    };
    let alone = [
        select::select(&(), &a, &names, &refs).unwrap(),
        select::select(&(), &b, &names, &refs).unwrap(),
    ];
    let grids = [("A", a.as_slice()), ("B", b.as_slice())];
    let together = select::select_many(&(), &grids, &names, &refs, 3, Schedule::Full).unwrap();
    for (x, y) in alone.iter().zip(&together) {
        assert_eq!((x.candidate, x.readout), (y.candidate, y.readout));
        assert_eq!(bits(x), bits(y));
        assert_eq!(y.folds, vec![3; y.scores.len()]);
    }
    // Halving: of A's two candidates the first fold's better one goes on; B's one runs every fold.
    let halved = select::select_many(&(), &grids, &names, &refs, 3, Schedule::Halving).unwrap();
    let first_fold = |c: usize| {
        let tr: Vec<&LabelledSequence> = refs.iter().copied().filter(|s| s.subject != 0).collect();
        let te: Vec<&LabelledSequence> = refs.iter().copied().filter(|s| s.subject == 0).collect();
        select::evaluate_candidate_readouts(&a[c], &names, &tr, &te, &a[c].readouts)
            .unwrap()
            .iter()
            .map(|e| e.confusion.metrics().f_score)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let f: Vec<f64> = (0..a.len()).map(first_fold).collect();
    let better = usize::from(f[1] > f[0]);
    let h = &halved[0];
    assert_eq!(h.folds[better], 3, "first fold F {f:?}");
    assert_eq!(h.folds[1 - better], 1, "first fold F {f:?}");
    assert!(h.stopped_early(1 - better) && !h.stopped_early(better));
    assert_eq!(
        h.candidate, better,
        "only a candidate that ran every fold is chosen"
    );
    // The one that went on has its full scores; the one that stopped, its first fold's.
    for (x, y) in alone[0].scores[better].iter().zip(&h.scores[better]) {
        assert_eq!(x.f_frame.to_bits(), y.f_frame.to_bits());
    }
    let stopped = h.scores[1 - better]
        .iter()
        .map(|v| v.f_frame)
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(stopped.to_bits(), f[1 - better].to_bits());
    assert_eq!(bits(&halved[1]), bits(&alone[1]));
    assert!(matches!(
        select::select_many(&(), &[("", &[][..])], &names, &refs, 3, Schedule::Halving),
        Err(HierarchyError::Data(DataError::NoCandidates))
    ));
}

/// A candidate that is the same model as an earlier one of its grid (here a top-layer stride over a top
/// without a window, and an exact copy under another name) is trained and scored once: the stages
/// count the distinct jobs, its scores are the earlier one's, and the choice is as without it.
#[test]
fn a_grid_scores_each_distinct_model_once() {
    use hierarchy::select::{self, Candidate, SelectionProgress};
    use std::sync::atomic::{AtomicUsize, Ordering};
    #[derive(Default)]
    struct Count {
        staged: AtomicUsize,
        advanced: AtomicUsize,
        twins: AtomicUsize,
    }
    impl SelectionProgress for Count {
        fn stage(&self, _what: &str, total: usize) {
            self.staged.fetch_add(total, Ordering::Relaxed);
        }
        fn say(&self, line: String) {
            if line.contains("scored once") {
                self.twins.fetch_add(1, Ordering::Relaxed);
            }
        }
        fn advance(&self) {
            self.advanced.fetch_add(1, Ordering::Relaxed);
        }
    }
    let (names, labelled) = labelled(|s, _| s < 3);
    let refs: Vec<&LabelledSequence> = labelled.iter().collect();
    let base = small(ArchitectureConfig::architecture_b());
    let specs: Vec<String> = ["preset", "ststride60", "d0.8"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut grid = select::candidates(&base, &specs, true, 7).unwrap();
    let copy = Candidate {
        name: "copy".into(),
        ..grid[2].clone()
    };
    grid.push(copy);
    assert_eq!(grid[1].config, grid[0].config, "B's top has no window");
    let count = Count::default();
    let folds = select::validation_folds(&select::subjects(&refs), usize::MAX).len();
    let chosen = select::select(&count, &grid, &names, &refs).unwrap();
    assert_eq!(count.twins.load(Ordering::Relaxed), 2);
    assert_eq!(count.staged.load(Ordering::Relaxed), 2 * folds);
    assert_eq!(count.advanced.load(Ordering::Relaxed), 2 * folds);
    let same = |a: &select::Validation, b: &select::Validation| {
        (a.f_frame, a.f_window, a.sequence_accuracy) == (b.f_frame, b.f_window, b.sequence_accuracy)
    };
    for (x, y) in [(0, 1), (2, 3)] {
        assert!(chosen.scores[x]
            .iter()
            .zip(&chosen.scores[y])
            .all(|(a, b)| same(a, b)));
    }
    let alone = select::select(&(), &[grid[0].clone(), grid[2].clone()], &names, &refs).unwrap();
    assert_eq!(
        grid[chosen.candidate].config,
        [&grid[0], &grid[2]][alone.candidate].config
    );
    assert_eq!(chosen.readout, alone.readout);
}
