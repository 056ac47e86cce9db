//! Golden figures of a faithful implementation (algorithms.md section 7) and the habituation counts.

use ndarray::{Array2, ArrayView2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use som_core::*;

/// Iris, min-max normalised, label in the last column (the shared benchmark file, carried in the repo).
pub fn iris() -> (Array2<f64>, Vec<Option<u32>>) {
    let text = include_str!("data/iris-minmax.csv");
    let mut values = Vec::new();
    let mut labels = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let cols: Vec<f64> = line.split(',').map(|c| c.trim().parse().unwrap()).collect();
        values.extend_from_slice(&cols[..4]);
        labels.push(Some(cols[4] as u32));
    }
    (
        Array2::from_shape_vec((labels.len(), 4), values).unwrap(),
        labels,
    )
}

fn run(net: &mut Network, data: ArrayView2<'_, f64>, epochs: usize) -> TrainReport {
    train(
        net,
        &[SequenceRef::unlabelled(data)],
        &TrainOptions::epochs(epochs),
        &mut |_| {},
    )
    .unwrap()
}

#[test]
fn gwr_with_the_authors_options_matches_the_reference_figures() {
    let (data, _) = iris();
    let params = NetworkParams::Gwr(GwrParams::author(150));
    let mut net = params
        .build(data.view(), &mut ChaCha8Rng::seed_from_u64(0))
        .unwrap();
    let report = run(&mut net, data.view(), 30);
    let first = &report.epochs[0];
    let last = report.epochs.last().unwrap();
    println!(
        "peak {} end {} edges {} qe {} -> {}",
        net.peak_nodes(),
        net.node_count(),
        net.edge_count(),
        first.quantization_error,
        last.quantization_error
    );
    assert_eq!(net.peak_nodes(), 31);
    assert_eq!(net.node_count(), 30);
    assert_eq!(net.edge_count(), 40);
    assert!((first.quantization_error - 0.1161).abs() < 5e-4);
    assert!((last.quantization_error - 0.0804).abs() < 5e-4);
}

#[test]
fn gwr_with_the_defaults_matches_the_reference_figures() {
    let (data, _) = iris();
    let params = NetworkParams::Gwr(GwrParams::new(150).init(Init::First));
    let mut net = params
        .build(data.view(), &mut ChaCha8Rng::seed_from_u64(0))
        .unwrap();
    let report = run(&mut net, data.view(), 30);
    let first = &report.epochs[0];
    let last = report.epochs.last().unwrap();
    println!(
        "end {} edges {} qe {} -> {}",
        net.node_count(),
        net.edge_count(),
        first.quantization_error,
        last.quantization_error
    );
    assert_eq!(net.node_count(), 39);
    assert_eq!(net.edge_count(), 60);
    assert!((first.quantization_error - 0.1225).abs() < 5e-4);
    assert!((last.quantization_error - 0.0780).abs() < 5e-4);
}

#[test]
fn gng_with_fritzkes_defaults_matches_the_reference_figures() {
    let (data, _) = iris();
    let params = NetworkParams::Gng(GngParams::new(150).init(Init::First));
    let mut net = params
        .build(data.view(), &mut ChaCha8Rng::seed_from_u64(0))
        .unwrap();
    let report = run(&mut net, data.view(), 30);
    let first = &report.epochs[0];
    let last = report.epochs.last().unwrap();
    println!(
        "end {} edges {} qe {} -> {}",
        net.node_count(),
        net.edge_count(),
        first.quantization_error,
        last.quantization_error
    );
    assert_eq!(net.node_count(), 47);
    assert_eq!(net.edge_count(), 71);
    assert!((first.quantization_error - 0.262).abs() < 5e-3);
    assert!((last.quantization_error - 0.0608).abs() < 5e-4);
}

/// From h = 1, a BMU falls below 0.1 after 8 wins (tau_b = 0.3) and a neighbour after 27 (tau_n = 0.1).
#[test]
fn habituation_counts_are_8_and_27() {
    let data = ndarray::array![[0.0], [0.001]];
    let params = GwrParams::new(2).init(Init::First).activity_threshold(0.01);
    let mut gwr = Gwr::new(params, data.view(), &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    // Node 0 always wins (input 0.0), node 1 is its neighbour; no insertion (max_nodes 2).
    let mut bmu_below = None;
    let mut neighbour_below = None;
    for win in 1..=40 {
        gwr.partial_fit(&[0.0], None).unwrap();
        let h = gwr.habituation().unwrap();
        if bmu_below.is_none() && h[0] < 0.1 {
            bmu_below = Some(win);
        }
        if neighbour_below.is_none() && h[1] < 0.1 {
            neighbour_below = Some(win);
        }
        assert!(h.iter().all(|&v| v > 1.0 - 1.0 / 1.05 && v <= 1.0));
    }
    assert_eq!(bmu_below, Some(8));
    assert_eq!(neighbour_below, Some(27));
}
