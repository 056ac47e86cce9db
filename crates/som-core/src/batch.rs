//! Batched BMU search for GWR and GNG: `||x||^2 + ||w||^2 - 2 X W^T` through faer, with an exact re-check.
//!
//! The expansion is fast but rounds differently from the direct scan; every node whose approximate
//! distance lies within a tolerance of the row's minimum is re-scored exactly, so the result equals the
//! brute-force argmin (ties to the lowest id) while the matrix product does the bulk of the work.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use ndarray::ArrayView2;

use crate::error::{check_matrix, DataError};
use crate::kernel;
use crate::network::GrowingNetwork;

/// The BMU of every row of `data` (N x d weights, frozen). For a Gamma-GWR the rows are one sequence and
/// the context is carried, so this falls back to the sequential scan.
pub fn bmu_batch<N: GrowingNetwork + ?Sized>(
    net: &N,
    data: ArrayView2<'_, f64>,
) -> Result<Vec<(usize, f64)>, DataError> {
    let dim = net.dim();
    check_matrix(data, dim)?;
    if net.context_depth() > 0 {
        return Ok(net
            .bmu_sequence(data)?
            .into_iter()
            .map(|b| (b.node, b.quantization_error))
            .collect());
    }
    let n = net.node_count();
    let rows = data.nrows();
    if rows == 0 {
        return Ok(Vec::new());
    }
    let x: Vec<f64> = data.iter().copied().collect();
    let w: Vec<f64> = net.weights().iter().copied().collect();
    let xm = MatRef::from_row_major_slice(&x, rows, dim);
    let wm = MatRef::from_row_major_slice(&w, n, dim);
    let mut prod = Mat::<f64>::zeros(rows, n);
    matmul(&mut prod, Accum::Replace, xm, wm.transpose(), 1.0, Par::Seq);
    let wn: Vec<f64> = w
        .chunks_exact(dim)
        .map(|r| r.iter().map(|v| v * v).sum())
        .collect();
    let wmax = wn.iter().cloned().fold(0.0, f64::max);
    let mut out = Vec::with_capacity(rows);
    let mut approx = vec![0.0; n];
    for r in 0..rows {
        let xr = &x[r * dim..(r + 1) * dim];
        let xn: f64 = xr.iter().map(|v| v * v).sum();
        let mut min = f64::INFINITY;
        for j in 0..n {
            let d = xn + wn[j] - 2.0 * prod[(r, j)];
            approx[j] = d;
            min = min.min(d);
        }
        let tol = 1e-9 * (xn + wmax) + 1e-12;
        let mut best = (usize::MAX, f64::INFINITY);
        for (j, &a) in approx.iter().enumerate() {
            if a <= min + tol {
                let exact = kernel::squared_distance(xr, &w[j * dim..(j + 1) * dim]);
                if exact < best.1 {
                    best = (j, exact);
                }
            }
        }
        out.push((best.0, best.1.sqrt()));
    }
    Ok(out)
}
