//! Patches of a map, MAX pooling by the chapter's Eq. 10, and area resizing of frames.
//!
//! A layer sees its input map (an image, or the pooled map of the layer below) as square patches on a
//! grid (row-major, the layout of `features::silhouette::patches`). Each patch is divided by its side
//! before it reaches the network, so network distances are root-mean-square differences per value and a
//! layer's activity threshold means the same for any patch size. Pooling undoes that scale: the value
//! forwarded for a patch is the largest component of its BMU's weight in the map's own units,
//! `w~ = max_i w_{b,i}` (Eq. 10).

use ndarray::{Array2, Array3, ArrayView2, ArrayView3, Axis};
use som_core::{bmu_batch, GrowingNetwork};

/// The patch grid `(down, across)` of a `height` x `width` map: `((height - size) / stride + 1, ...)`.
/// The caller guarantees `1 <= size <= min(height, width)` and `stride >= 1` (the config checks it).
pub fn grid(height: usize, width: usize, size: usize, stride: usize) -> (usize, usize) {
    ((height - size) / stride + 1, (width - size) / stride + 1)
}

/// Appends the patch with top-left corner `(row, column)` of the row-major `height` x `width` map to `out`,
/// each value multiplied by `scale`.
pub fn push_patch(
    map: &[f64],
    width: usize,
    size: usize,
    (row, column): (usize, usize),
    scale: f64,
    out: &mut Vec<f64>,
) {
    for a in 0..size {
        let start = (row + a) * width + column;
        out.extend(map[start..start + size].iter().map(|v| v * scale));
    }
}

/// Every patch of every map in `maps` (each row-major `height` x `width`, one after another), as rows of a
/// matrix scaled by `1 / size`: shape `(maps * down * across, size * size)`.
pub fn all_patches(
    maps: &[f64],
    (height, width): (usize, usize),
    size: usize,
    stride: usize,
) -> Array2<f64> {
    let (down, across) = grid(height, width, size, stride);
    let count = maps.len().checked_div(height * width).unwrap_or(0);
    let scale = 1.0 / size as f64;
    let mut out = Vec::with_capacity(count * down * across * size * size);
    for m in 0..count {
        let map = &maps[m * height * width..(m + 1) * height * width];
        for i in 0..down {
            for j in 0..across {
                push_patch(map, width, size, (i * stride, j * stride), scale, &mut out);
            }
        }
    }
    // The length is rows * size^2 by construction.
    Array2::from_shape_vec((count * down * across, size * size), out)
        .unwrap_or_else(|_| Array2::zeros((0, size * size)))
}

/// The largest component of every node's weight, in map units (`scale` is the factor the patches were
/// multiplied by): `max_i w_{j,i} / scale`.
pub fn node_maxima<N: GrowingNetwork + ?Sized>(net: &N, scale: f64) -> Vec<f64> {
    (0..net.node_count())
        .map(|j| {
            net.weight(j)
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max)
                / scale
        })
        .collect()
}

/// MAX pooling by Eq. 10: for each row of `patches`, the BMU in `net` (frozen) and the largest component
/// of its weight, divided by `scale` (the factor the patches were multiplied by).
pub fn max_pool<N: GrowingNetwork + ?Sized>(
    net: &N,
    patches: ArrayView2<'_, f64>,
    scale: f64,
) -> Result<Vec<f64>, som_core::DataError> {
    let maxima = node_maxima(net, scale);
    Ok(bmu_batch(net, patches)?
        .into_iter()
        .map(|(node, _)| maxima[node])
        .collect())
}

/// Resizes `(frames, height, width)` images to `(frames, new_height, new_width)` by area averaging (each
/// output pixel is the mean of the input pixels its rectangle covers, partial pixels weighted by their
/// covered share). Downscaling a binary silhouette by 3 gives a grey-level one with smooth edges.
pub fn resize_area(
    frames: ArrayView3<'_, f64>,
    new_height: usize,
    new_width: usize,
) -> Array3<f64> {
    let (n, h, w) = frames.dim();
    let mut out = Array3::zeros((n, new_height, new_width));
    if h == 0 || w == 0 || new_height == 0 || new_width == 0 {
        return out;
    }
    let spans = |from: usize, to: usize| -> Vec<Vec<(usize, f64)>> {
        let ratio = from as f64 / to as f64;
        (0..to)
            .map(|o| {
                let (lo, hi) = (o as f64 * ratio, (o + 1) as f64 * ratio);
                let mut cover = Vec::new();
                let mut p = lo.floor() as usize;
                while (p as f64) < hi && p < from {
                    let share = (hi.min(p as f64 + 1.0) - lo.max(p as f64)).max(0.0);
                    if share > 0.0 {
                        cover.push((p, share / ratio));
                    }
                    p += 1;
                }
                cover
            })
            .collect()
    };
    let rows = spans(h, new_height);
    let cols = spans(w, new_width);
    for (t, frame) in frames.axis_iter(Axis(0)).enumerate() {
        for (r, rspan) in rows.iter().enumerate() {
            for (c, cspan) in cols.iter().enumerate() {
                let mut v = 0.0;
                for &(pr, wr) in rspan {
                    for &(pc, wc) in cspan {
                        v += wr * wc * frame[[pr, pc]];
                    }
                }
                out[[t, r, c]] = v;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resize_by_an_integer_factor_is_the_block_mean() {
        let frames = Array3::from_shape_fn((1, 6, 6), |(_, r, c)| ((r / 3) * 2 + c / 3) as f64);
        let small = resize_area(frames.view(), 2, 2);
        let want = [0.0, 1.0, 2.0, 3.0];
        for (got, want) in small.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{got} != {want}");
        }
        let frames = Array3::from_shape_fn((1, 3, 3), |(_, r, c)| (r * 3 + c) as f64);
        let same = resize_area(frames.view(), 3, 3);
        assert_eq!(same, frames);
    }

    #[test]
    fn patches_match_the_features_crate_layout() {
        let image = Array2::from_shape_fn((5, 7), |(r, c)| (10 * r + c) as f64);
        let ours = all_patches(image.as_slice().unwrap(), (5, 7), 3, 2);
        let theirs = features::silhouette::patches(image.view(), 3, 2).unwrap();
        assert_eq!(ours.dim(), theirs.dim());
        for (a, b) in ours.iter().zip(theirs.iter()) {
            assert!((a * 3.0 - b).abs() < 1e-12);
        }
    }
}
