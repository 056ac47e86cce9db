//! Small indexing helpers. The workspace forbids `unsafe_code`, and ndarray's `s!` macro expands to an
//! `allow(unsafe_code)` that a `forbid` rejects, so slicing goes through these instead.

use ndarray::{Array3, ArrayBase, ArrayView1, ArrayViewMut1, Axis, Data, Ix1, Ix2, Slice};

/// Joint `joint` of frame `frame`: a view of its 3 coordinates.
pub(crate) fn point(a: &Array3<f64>, frame: usize, joint: usize) -> ArrayView1<'_, f64> {
    a.index_axis(Axis(0), frame).index_axis_move(Axis(0), joint)
}

/// Mutable view of the 3 coordinates of joint `joint` in frame `frame`.
pub(crate) fn point_mut(a: &mut Array3<f64>, frame: usize, joint: usize) -> ArrayViewMut1<'_, f64> {
    a.index_axis_mut(Axis(0), frame)
        .index_axis_move(Axis(0), joint)
}

/// Rows `range` of a matrix.
pub(crate) fn rows<S: Data<Elem = f64>>(
    a: &ArrayBase<S, Ix2>,
    range: std::ops::Range<usize>,
) -> ndarray::ArrayView2<'_, f64> {
    a.slice_axis(Axis(0), Slice::from(range))
}

/// Elements `range` of a vector.
pub(crate) fn span<S: Data<Elem = f64>>(
    a: &ArrayBase<S, Ix1>,
    range: std::ops::Range<usize>,
) -> ArrayView1<'_, f64> {
    a.slice_axis(Axis(0), Slice::from(range))
}
