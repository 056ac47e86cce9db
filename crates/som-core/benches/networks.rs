//! Benches of performance.md: W1 (GWR on Iris), W2 (Gamma-GWR K=2 on the 39-d stream), W3 (GWR capped at
//! 2,000 nodes), and a training step at 100, 1,000 and 10,000 nodes beside the BMU scan it contains.
//!
//! The stream is `../shared/bench/stream-39d-20k.csv` when present (beside the project); otherwise a seeded
//! stream of the same shape (smooth multi-sinusoid plus noise in [0, 1]) stands in, and the bench says so.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use som_core::*;

fn read_csv(path: &std::path::Path, label_last: bool) -> Option<Array2<f64>> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut rows = 0;
    let mut values = Vec::new();
    let mut width = 0;
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let mut cols: Vec<f64> = line
            .split(',')
            .filter_map(|c| c.trim().parse().ok())
            .collect();
        if label_last {
            cols.pop();
        }
        width = cols.len();
        values.extend(cols);
        rows += 1;
    }
    Array2::from_shape_vec((rows, width), values).ok()
}

fn shared_bench(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/bench")
        .join(name)
}

fn stream() -> Array2<f64> {
    if let Some(s) = read_csv(&shared_bench("stream-39d-20k.csv"), false) {
        return s;
    }
    eprintln!("stream-39d-20k.csv not found beside the project: using a seeded stand-in of the same shape");
    let mut rng = ChaCha8Rng::seed_from_u64(39);
    Array2::from_shape_fn((20_000, 39), |(t, d)| {
        let t = t as f64;
        let d = d as f64;
        let v = 0.5
            + 0.2 * (t * 0.01 * (1.0 + d * 0.05)).sin()
            + 0.1 * (t * 0.037 + d).cos()
            + 0.05 * (rng.random::<f64>() - 0.5);
        v.clamp(0.0, 1.0)
    })
}

fn iris() -> Array2<f64> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/iris-minmax.csv");
    read_csv(&path, true).expect("the embedded Iris copy")
}

fn author_gwr(max_nodes: usize) -> GwrParams {
    GwrParams::author(max_nodes)
}

fn workloads(c: &mut Criterion) {
    let iris = iris();
    let stream = stream();
    let mut group = c.benchmark_group("workloads");
    group.sample_size(10);
    group.bench_function("W1 GWR Iris 30 epochs", |b| {
        b.iter(|| {
            let mut net = NetworkParams::Gwr(author_gwr(150))
                .build(iris.view(), &mut ChaCha8Rng::seed_from_u64(0))
                .unwrap();
            train(
                &mut net,
                &[SequenceRef::unlabelled(iris.view())],
                &TrainOptions {
                    epochs: 30,
                    evaluate: false,
                    ..Default::default()
                },
                &mut |_| {},
            )
            .unwrap();
            black_box(net.node_count())
        })
    });
    let w2 = NetworkParams::GammaGwr(
        GammaGwrParams::from_gwr(author_gwr(20_000).activity_threshold(0.76), 2).beta(0.7),
    );
    group.bench_function("W2 Gamma-GWR K=2 stream 1 epoch", |b| {
        b.iter(|| {
            let mut net = w2
                .build(stream.view(), &mut ChaCha8Rng::seed_from_u64(0))
                .unwrap();
            train(
                &mut net,
                &[SequenceRef::unlabelled(stream.view())],
                &TrainOptions {
                    epochs: 1,
                    evaluate: false,
                    ..Default::default()
                },
                &mut |_| {},
            )
            .unwrap();
            black_box(net.peak_nodes())
        })
    });
    let w3 = NetworkParams::Gwr(author_gwr(2_000).activity_threshold(0.80));
    group.bench_function("W3 GWR 2000 nodes stream 1 epoch", |b| {
        b.iter(|| {
            let mut net = w3
                .build(stream.view(), &mut ChaCha8Rng::seed_from_u64(0))
                .unwrap();
            train(
                &mut net,
                &[SequenceRef::unlabelled(stream.view())],
                &TrainOptions {
                    epochs: 1,
                    evaluate: false,
                    ..Default::default()
                },
                &mut |_| {},
            )
            .unwrap();
            black_box(net.peak_nodes())
        })
    });
    group.finish();
}

/// A network of exactly `n` nodes over `dim`-dimensional uniform data, grown by inserting on every novel
/// input, then frozen at the cap (so the benched steps adapt and never insert).
fn grown(n: usize, dim: usize, depth: usize) -> (Network, Vec<Vec<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
    let seed_rows = Array2::from_shape_fn((2, dim), |_| rng.random::<f64>());
    let gwr = GwrParams::new(n)
        .activity_threshold(1.0)
        .firing_threshold(1.0)
        .max_edge_age(u32::MAX - 1)
        .init(Init::First);
    let params = if depth == 0 {
        NetworkParams::Gwr(gwr)
    } else {
        NetworkParams::GammaGwr(GammaGwrParams::from_gwr(gwr, depth))
    };
    let mut net = params.build(seed_rows.view(), &mut rng).unwrap();
    let mut x = vec![0.0; dim];
    while net.node_count() < n {
        x.iter_mut().for_each(|v| *v = rng.random());
        net.partial_fit(&x, None).unwrap();
    }
    let queries = (0..256)
        .map(|_| (0..dim).map(|_| rng.random()).collect())
        .collect();
    (net, queries)
}

fn steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    for &(n, depth) in &[(100, 0), (1_000, 0), (2_000, 0), (10_000, 0), (1_000, 2)] {
        let (net, queries) = grown(n, 39, depth);
        let label = format!("N={n} d=39 K={depth}");
        group.bench_with_input(BenchmarkId::new("training step", &label), &n, |b, _| {
            // The network is at its cap and never prunes, so every step adapts without inserting.
            let mut net = net.clone();
            let mut i = 0;
            b.iter(|| {
                let q = &queries[i % queries.len()];
                i += 1;
                black_box(net.partial_fit(q, None).unwrap())
            })
        });
        group.bench_with_input(BenchmarkId::new("bmu scan", &label), &n, |b, _| {
            let mut state = net.new_state();
            let mut i = 0;
            b.iter(|| {
                let q = &queries[i % queries.len()];
                i += 1;
                black_box(net.infer(&mut state, q).unwrap())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, workloads, steps);
criterion_main!(benches);
