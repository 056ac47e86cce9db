//! The scan of Eq. 12 (`argmin_j ||c_{j,1} - query||`) over a network's contexts kept in blocks of
//! [`LANES`] nodes, value-major inside a block (the layout of `som-core`'s BMU scan and of
//! [`crate::trajectory::dtw`]): lane `l` of every vector operation belongs to node `8b + l` and does
//! exactly the scalar arithmetic of the node-by-node loop (`sum_d (c_d - q_d)^2` in order of `d`), so the
//! chosen node is the same on every instruction set, only found several nodes at a time.

use std::sync::OnceLock;

use som_core::{GammaGwr, GrowingNetwork};

use crate::trajectory::{accumulate, LANES};

/// The contexts c_{j,1} of one network in blocks of [`LANES`] nodes.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ContextBlocks {
    dim: usize,
    nodes: usize,
    /// Value `d` of node `j` at `(j / LANES) * dim * LANES + d * LANES + j % LANES`; padding lanes are 0.
    values: Vec<f64>,
}

impl ContextBlocks {
    pub(crate) fn of(net: &GammaGwr) -> Self {
        let dim = GrowingNetwork::dim(net);
        let nodes = GrowingNetwork::node_count(net);
        let mut values = vec![0.0; nodes.div_ceil(LANES) * dim * LANES];
        for j in 0..nodes {
            let base = (j / LANES) * dim * LANES + j % LANES;
            for (d, &v) in net.context_vector(j, 1).iter().enumerate() {
                values[base + d * LANES] = v;
            }
        }
        ContextBlocks { dim, nodes, values }
    }

    /// The node whose context is nearest to `query`, skipping `exclude`; ties go to the lowest id, and
    /// the unrestricted nearest when every node is excluded (the rule of `super::nearest_context`).
    pub(crate) fn nearest(&self, query: &[f64], exclude: &[usize]) -> usize {
        pulp::Arch::new().dispatch(Nearest {
            blocks: self,
            query,
            exclude,
        })
    }
}

/// [`ContextBlocks::nearest`] run through pulp, so that its body is compiled with the detected target
/// features.
struct Nearest<'a> {
    blocks: &'a ContextBlocks,
    query: &'a [f64],
    exclude: &'a [usize],
}

impl pulp::WithSimd for Nearest<'_> {
    type Output = usize;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> usize {
        let ContextBlocks { dim, nodes, values } = self.blocks;
        let mut best: Option<(usize, f64)> = None;
        let mut best_any = (0, f64::INFINITY);
        if *dim == 0 {
            return 0;
        }
        for (b, block) in values.chunks_exact(dim * LANES).enumerate() {
            let mut acc = [0.0; LANES];
            for (&q, w) in self.query.iter().zip(block.chunks_exact(LANES)) {
                // accumulate computes (q - c)^2: the same square as (c - q)^2, bit for bit.
                accumulate(&mut acc, q, w);
            }
            for (l, &d) in acc.iter().enumerate() {
                let j = b * LANES + l;
                if j >= *nodes {
                    break;
                }
                if d < best_any.1 {
                    best_any = (j, d);
                }
                if self.exclude.contains(&j) {
                    continue;
                }
                match best {
                    Some((_, bd)) if bd <= d => {}
                    _ => best = Some((j, d)),
                }
            }
        }
        best.map_or(best_any.0, |(j, _)| j)
    }
}

/// The context blocks of G^I and of the baseline network, built on first use (the networks never change
/// after a model is built). Equal whatever it holds, so that it never makes two models unequal.
#[derive(Debug, Clone, Default)]
pub(crate) struct ContextIndex(OnceLock<[ContextBlocks; 2]>);

impl PartialEq for ContextIndex {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl ContextIndex {
    /// The blocks of (integration, baseline).
    pub(crate) fn get(&self, integration: &GammaGwr, baseline: &GammaGwr) -> &[ContextBlocks; 2] {
        self.0
            .get_or_init(|| [ContextBlocks::of(integration), ContextBlocks::of(baseline)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use som_core::train::{train, SequenceRef, TrainOptions};
    use som_core::{GammaGwrParams, NetworkParams};

    /// The node-by-node loop the blocks replace.
    fn nearest_one_by_one(net: &GammaGwr, query: &[f64], exclude: &[usize]) -> usize {
        let mut best = None;
        let mut best_any = (0, f64::INFINITY);
        for j in 0..GrowingNetwork::node_count(net) {
            let c = net.context_vector(j, 1);
            let d: f64 = c.iter().zip(query).map(|(a, b)| (a - b) * (a - b)).sum();
            if d < best_any.1 {
                best_any = (j, d);
            }
            if exclude.contains(&j) {
                continue;
            }
            match best {
                Some((_, bd)) if bd <= d => {}
                _ => best = Some((j, d)),
            }
        }
        best.map_or(best_any.0, |(j, _)| j)
    }

    #[test]
    fn the_blocked_scan_picks_the_node_of_the_one_by_one_loop() {
        // 13 values a row (not a multiple of the lanes), a network of a node count that leaves a partial
        // last block, queries near and far, with and without exclusions (all nodes excluded included).
        let data = ndarray::Array2::from_shape_fn((400, 13), |(r, c)| {
            (((r * 31 + c * 17) % 97) as f64 / 97.0 + (r as f64 * 0.05).sin()) * 0.5
        });
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut params = GammaGwrParams::new(43).context_depth(1);
        params.gwr.activity_threshold = 0.97;
        let mut net = match NetworkParams::GammaGwr(params)
            .build(data.view(), &mut rng)
            .unwrap()
        {
            som_core::Network::GammaGwr(g) => g,
            _ => unreachable!(),
        };
        train(
            &mut net,
            &[SequenceRef::unlabelled(data.view())],
            &TrainOptions::epochs(2),
            &mut |_| {},
        )
        .unwrap();
        let n = GrowingNetwork::node_count(&net);
        assert!(n > LANES && n % LANES != 0, "{n} nodes");
        let blocks = ContextBlocks::of(&net);
        let everything: Vec<usize> = (0..n).collect();
        for r in (0..400).step_by(7) {
            let q: Vec<f64> = data
                .row(r)
                .iter()
                .map(|v| v * (1.0 + r as f64 / 400.0))
                .collect();
            for exclude in [&[][..], &[0, 3][..], &everything[..]] {
                let excl: Vec<usize> = exclude.to_vec();
                assert_eq!(
                    blocks.nearest(&q, &excl),
                    nearest_one_by_one(&net, &q, &excl)
                );
            }
            let near = nearest_one_by_one(&net, &q, &[]);
            assert_eq!(
                blocks.nearest(&q, &[near]),
                nearest_one_by_one(&net, &q, &[near])
            );
        }
    }
}
