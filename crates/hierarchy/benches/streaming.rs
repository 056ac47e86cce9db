//! Frames per second of streaming inference through architecture A (the preset), trained on synthetic
//! motion from `features::synth` (4 subjects, 8 actions, 3 repetitions, CAD-60 layout, 15 fps).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use features::encode::{hip_relative, PoseScaling};
use features::synth::{generate, SynthConfig};
use features::Layout;
use hierarchy::{ArchitectureConfig, Hierarchy, TrainingSequence};
use ndarray::Array2;
use som_core::GrowingNetwork;

fn streaming(c: &mut Criterion) {
    let config = SynthConfig {
        layout: Layout::Cad60,
        frame_rate: 15.0,
        include_mistakes: false,
        ..SynthConfig::default()
    };
    let seqs = generate(&config).expect("synthetic data");
    let mut names: Vec<String> = Vec::new();
    let data: Vec<(Array2<f64>, u32)> = seqs
        .iter()
        .map(|s| {
            let label = match names.iter().position(|n| *n == s.action) {
                Some(i) => i,
                None => {
                    names.push(s.action.clone());
                    names.len() - 1
                }
            } as u32;
            (
                hip_relative(&s.skeleton, PoseScaling::None).expect("poses"),
                label,
            )
        })
        .collect();
    let train: Vec<TrainingSequence> = data
        .iter()
        .map(|(p, l)| TrainingSequence::labelled(p.view(), *l))
        .collect();
    let (model, _) = Hierarchy::train(
        &ArchitectureConfig::architecture_a(),
        &names,
        &train,
        &mut |_| {},
    )
    .expect("training");
    let nodes: Vec<String> = model
        .layers()
        .iter()
        .map(|l| {
            format!(
                "{} {}x{}",
                l.name(),
                l.network().node_count(),
                l.input_dim()
            )
        })
        .collect();
    eprintln!("architecture A nodes x input dims: {}", nodes.join(", "));
    let frames: Vec<&[f64]> = data
        .iter()
        .flat_map(|(p, _)| p.rows().into_iter().map(|r| r.to_slice().expect("row")))
        .collect();
    let mut group = c.benchmark_group("streaming");
    group.throughput(Throughput::Elements(1));
    let mut stream = model.stream();
    let mut i = 0;
    group.bench_function("architecture-a push one frame", |b| {
        b.iter(|| {
            let out = stream.push(frames[i % frames.len()]).expect("push");
            i += 1;
            out.label
        })
    });
    group.finish();
}

criterion_group!(benches, streaming);
criterion_main!(benches);
