//! Integration tests of the features crate: the synthetic generator through every encoding.

use features::body_model::{mask_body_model, skeleton_body_model};
use features::encode::{hip_relative, motion, to_common13, PoseScaling};
use features::layout::common;
use features::missing::{fill_missing, MissingJoints};
use features::silhouette::{patch_grid, patches, render_silhouettes, to_unit, SilhouetteConfig};
use features::synth::{generate, generate_sequence, Action, Mistake, SynthConfig};
use features::{FeatureError, Layout, SkeletonSequence};
use ndarray::{Array2, Array3, Axis};
use proptest::prelude::*;

fn small_config(layout: Layout, seed: u64) -> SynthConfig {
    SynthConfig {
        subjects: 2,
        repetitions: 1,
        actions: vec![Action::Walk, Action::Squat, Action::Wave],
        layout,
        seed,
        ..SynthConfig::default()
    }
}

#[test]
fn synth_is_deterministic_and_seed_dependent() {
    let a = generate(&small_config(Layout::Cad60, 5)).unwrap();
    let b = generate(&small_config(Layout::Cad60, 5)).unwrap();
    let c = generate(&small_config(Layout::Cad60, 6)).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.len(), c.len());
    assert_ne!(a[0].skeleton, c[0].skeleton);
    // 2 subjects x (walk + squat with 3 mistakes + wave) x 1 repetition.
    assert_eq!(a.len(), 2 * (1 + 4 + 1));
    assert_eq!(a.iter().filter(|s| !s.correct).count(), 2 * 3);
    // A sequence does not depend on which other sequences are generated.
    let alone =
        generate_sequence(&small_config(Layout::Cad60, 5), 1, Action::Wave, None, 0).unwrap();
    let from_all = a
        .iter()
        .find(|s| s.subject == 1 && s.action == "wave")
        .unwrap();
    assert_eq!(&alone, from_all);
}

#[test]
fn synth_works_in_every_layout_with_plausible_geometry() {
    for layout in Layout::ALL {
        let seqs = generate(&small_config(layout, 1)).unwrap();
        for seq in &seqs {
            assert_eq!(seq.skeleton.layout(), layout);
            assert!(
                seq.skeleton.frames() > 30,
                "{} frames",
                seq.skeleton.frames()
            );
            let common = to_common13(&seq.skeleton);
            for t in 0..common.frames() {
                let f = common.frame(t).unwrap();
                // Head above the knees, and nothing far below the floor.
                assert!(
                    f[[common::HEAD, 1]] > f[[common::LEFT_KNEE, 1]] + 0.1,
                    "{layout} {}",
                    seq.action
                );
                assert!(f.column(1).iter().all(|&y| y > -0.05));
            }
        }
    }
}

fn mean_knee_distance(seq: &SkeletonSequence) -> f64 {
    let c = to_common13(seq);
    let p = c.positions();
    let mut total = 0.0;
    for t in 0..c.frames() {
        let d: f64 = (0..3)
            .map(|k| (p[[t, common::LEFT_KNEE, k]] - p[[t, common::RIGHT_KNEE, k]]).powi(2))
            .sum::<f64>()
            .sqrt();
        total += d;
    }
    total / c.frames() as f64
}

fn lowest_hip(seq: &SkeletonSequence) -> f64 {
    let c = to_common13(seq);
    let p = c.positions();
    (0..c.frames())
        .map(|t| p[[t, common::LEFT_HIP, 1]])
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn squat_mistakes_differ_from_the_correct_squat_as_named() {
    let config = small_config(Layout::KinectV2, 3);
    for subject in 0..3 {
        let correct = generate_sequence(&config, subject, Action::Squat, None, 0).unwrap();
        let knees_in =
            generate_sequence(&config, subject, Action::Squat, Some(Mistake::KneesIn), 0).unwrap();
        let shallow = generate_sequence(
            &config,
            subject,
            Action::Squat,
            Some(Mistake::TooShallow),
            0,
        )
        .unwrap();
        assert!(
            mean_knee_distance(&knees_in.skeleton) < 0.8 * mean_knee_distance(&correct.skeleton)
        );
        assert!(lowest_hip(&shallow.skeleton) > lowest_hip(&correct.skeleton) + 0.15);
        assert!(!knees_in.correct && knees_in.mistake.as_deref() == Some("knees-in"));
    }
    assert!(matches!(
        generate_sequence(&config, 0, Action::Walk, Some(Mistake::KneesIn), 0),
        Err(FeatureError::UnknownSynthName { .. })
    ));
}

#[test]
fn hip_relative_of_synthetic_data_and_still_pose_motion() {
    let seq =
        generate_sequence(&small_config(Layout::UiPrmd, 0), 0, Action::Walk, None, 0).unwrap();
    let poses = hip_relative(&seq.skeleton, PoseScaling::None).unwrap();
    assert_eq!(poses.ncols(), 39);
    for row in poses.rows() {
        for k in 0..3 {
            let centre = (row[3 * common::LEFT_HIP + k] + row[3 * common::RIGHT_HIP + k]) / 2.0;
            assert!(centre.abs() < 1e-9);
        }
    }
    // Walking moves; a still copy of one frame does not.
    let m = motion(poses.view());
    assert!(m.iter().any(|v| v.abs() > 1e-3));
    let frame = seq.skeleton.positions().index_axis(Axis(0), 0).to_owned();
    let still = Array3::from_shape_fn((10, frame.nrows(), 3), |(_, j, k)| frame[[j, k]]);
    let still = SkeletonSequence::new(Layout::UiPrmd, still, None).unwrap();
    let m = motion(
        hip_relative(&still, PoseScaling::TorsoLength)
            .unwrap()
            .view(),
    );
    assert_eq!(m.nrows(), 9);
    assert!(m.iter().all(|&v| v == 0.0));
}

#[test]
fn dropout_is_filled_by_the_missing_joint_policy() {
    let config = SynthConfig {
        dropout: 0.1,
        ..small_config(Layout::Cad60, 2)
    };
    let seq = generate_sequence(&config, 0, Action::Squat, None, 0).unwrap();
    let conf = seq.skeleton.confidence().unwrap();
    let lost = conf.iter().filter(|&&c| c == 0.0).count();
    assert!(lost > 0);
    let clean = generate_sequence(
        &SynthConfig {
            dropout: 0.0,
            noise_std: 0.0,
            ..config.clone()
        },
        0,
        Action::Squat,
        None,
        0,
    )
    .unwrap();
    let filled = fill_missing(&to_common13(&seq.skeleton), &MissingJoints::default()).unwrap();
    // Lost joints sit at (0, 0, 0) before filling; after it, near the clean positions.
    let clean = to_common13(&clean.skeleton);
    let worst = (filled.positions() - clean.positions())
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(worst < 0.2, "worst error after filling {worst} m");
}

#[test]
fn silhouettes_are_non_empty_inside_the_image_and_give_centroids() {
    let config = SilhouetteConfig::default();
    for action in [Action::Walk, Action::SitDown, Action::Clap] {
        let seq =
            generate_sequence(&small_config(Layout::KinectV1, 4), 0, action, None, 0).unwrap();
        let sil = render_silhouettes(&seq.skeleton, &config).unwrap();
        assert_eq!(sil.dim(), (seq.skeleton.frames(), 144, 180));
        for t in 0..sil.len_of(Axis(0)) {
            let image = sil.index_axis(Axis(0), t);
            let on = image.iter().filter(|&&v| v == 255).count();
            assert!(on > 300, "{} frame {t}: {on} pixels", action.name());
            assert!(image.iter().all(|&v| v == 0 || v == 255));
            // Margin of 4 pixels: the border rows and columns stay empty.
            assert!(image.row(0).iter().all(|&v| v == 0) && image.row(143).iter().all(|&v| v == 0));
            assert!(
                image.column(0).iter().all(|&v| v == 0)
                    && image.column(179).iter().all(|&v| v == 0)
            );
            let model = mask_body_model(image).unwrap();
            assert!(
                model[1] < model[3] && model[3] < model[5],
                "upper above middle above lower"
            );
        }
        let unit = to_unit(&sil.index_axis(Axis(0), 0).to_owned());
        let p = patches(unit.view(), 12, 6).unwrap();
        let (down, across) = patch_grid(144, 180, 12, 6).unwrap();
        assert_eq!(p.dim(), (down * across, 144));
        assert_eq!((down, across), (23, 29));
    }
}

#[test]
fn skeleton_body_model_tracks_the_squat() {
    let seq =
        generate_sequence(&small_config(Layout::Cad60, 0), 0, Action::Squat, None, 0).unwrap();
    let model = skeleton_body_model(&seq.skeleton).unwrap();
    let mid = seq.skeleton.frames() / 2;
    // At the bottom of the squat the middle centroid is lower and the lower body slope is larger.
    assert!(model[[mid, 4]] < model[[0, 4]] - 0.2);
    assert!(model[[mid, 10]] > model[[0, 10]] + 0.5);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn skeleton_new_never_panics(frames in 0usize..4, joints in 0usize..30, coords in 0usize..5, poison in any::<bool>()) {
        let mut positions = Array3::<f64>::zeros((frames, joints, coords));
        if poison && !positions.is_empty() {
            positions[[0, 0, 0]] = f64::NAN;
        }
        for layout in Layout::ALL {
            let result = SkeletonSequence::new(layout, positions.clone(), None);
            let valid = coords == 3 && joints == layout.joint_count() && !(poison && frames > 0);
            prop_assert_eq!(result.is_ok(), valid);
        }
    }

    #[test]
    fn patches_never_panic_and_count_rows(h in 0usize..20, w in 0usize..20, size in 0usize..25, stride in 0usize..6) {
        let image = Array2::<f64>::zeros((h, w));
        match patches(image.view(), size, stride) {
            Ok(p) => {
                prop_assert!(size >= 1 && stride >= 1 && size <= h && size <= w);
                prop_assert_eq!(p.nrows(), ((h - size) / stride + 1) * ((w - size) / stride + 1));
                prop_assert_eq!(p.ncols(), size * size);
            }
            Err(_) => prop_assert!(size == 0 || stride == 0 || size > h || size > w),
        }
    }

    #[test]
    fn mask_model_never_panics(h in 0usize..12, w in 0usize..12, bits in proptest::collection::vec(any::<bool>(), 144)) {
        let mask = Array2::from_shape_fn((h, w), |(r, c)| bits[r * 12 + c]);
        if let Ok(model) = mask_body_model(mask.view()) {
            prop_assert!(model.iter().all(|v| v.is_finite()));
            prop_assert!(model[6] >= 0.0 && model[6] <= std::f64::consts::PI);
        }
    }

    #[test]
    fn motion_and_hip_relative_never_panic(frames in 0usize..5, scale in -1e3f64..1e3) {
        let positions = Array3::from_shape_fn((frames, 15, 3), |(t, j, k)| scale * (t + j * 3 + k) as f64);
        let seq = SkeletonSequence::new(Layout::Cad60, positions, None).unwrap();
        if let Ok(poses) = hip_relative(&seq, PoseScaling::TorsoLength) {
            prop_assert_eq!(motion(poses.view()).nrows(), frames.saturating_sub(1));
        }
    }
}
