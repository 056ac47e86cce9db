//! Rasterisation of capsules (thick segments), discs and polygons, in the image coordinates of
//! [`crate::projection`]: a pixel is tested at its centre `(col + 0.5, row + 0.5)`.

/// Calls `paint(row, col, coverage)` for every pixel of a `width` x `height` image within `radius + 0.5` of the
/// segment `a`-`b` (points are `(col, row)`); `coverage` in `(0, 1]` is 1 inside `radius - 0.5` and falls
/// linearly to 0 at `radius + 0.5` (a one-pixel anti-aliased edge). `a == b` draws a disc.
pub(crate) fn capsule(
    width: u32,
    height: u32,
    a: (f64, f64),
    b: (f64, f64),
    radius: f64,
    mut paint: impl FnMut(usize, usize, f64),
) {
    if !(a.0.is_finite()
        && a.1.is_finite()
        && b.0.is_finite()
        && b.1.is_finite()
        && radius.is_finite())
    {
        return;
    }
    let reach = radius.max(0.0) + 0.5;
    let Some((c0, c1, r0, r1)) = pixel_range(
        width,
        height,
        a.0.min(b.0) - reach,
        a.0.max(b.0) + reach,
        a.1.min(b.1) - reach,
        a.1.max(b.1) + reach,
    ) else {
        return;
    };
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    for row in r0..r1 {
        for col in c0..c1 {
            let (px, py) = (col as f64 + 0.5, row as f64 + 0.5);
            let t = if len2 > 0.0 {
                (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (qx, qy) = (a.0 + t * dx - px, a.1 + t * dy - py);
            let dist = (qx * qx + qy * qy).sqrt();
            let coverage = (radius + 0.5 - dist).clamp(0.0, 1.0);
            if coverage > 0.0 {
                paint(row, col, coverage);
            }
        }
    }
}

/// Calls `paint(row, col)` for every pixel whose centre is inside the polygon `points` (`(col, row)`), by the
/// even-odd rule.
pub(crate) fn polygon(
    width: u32,
    height: u32,
    points: &[(f64, f64)],
    mut paint: impl FnMut(usize, usize),
) {
    if points.len() < 3 || points.iter().any(|p| !(p.0.is_finite() && p.1.is_finite())) {
        return;
    }
    let min_x = points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let max_x = points.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let min_y = points.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let max_y = points.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let Some((c0, c1, r0, r1)) = pixel_range(width, height, min_x, max_x, min_y, max_y) else {
        return;
    };
    for row in r0..r1 {
        let py = row as f64 + 0.5;
        for col in c0..c1 {
            let px = col as f64 + 0.5;
            let mut inside = false;
            let mut j = points.len() - 1;
            for i in 0..points.len() {
                let (xi, yi) = points[i];
                let (xj, yj) = points[j];
                if (yi > py) != (yj > py) && px < (xj - xi) * (py - yi) / (yj - yi) + xi {
                    inside = !inside;
                }
                j = i;
            }
            if inside {
                paint(row, col);
            }
        }
    }
}

/// Pixel index ranges `(col_start, col_end, row_start, row_end)` covering a continuous box, clipped to the
/// image; `None` when nothing is inside.
fn pixel_range(
    width: u32,
    height: u32,
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
) -> Option<(usize, usize, usize, usize)> {
    let clip = |v: f64, max: u32| v.clamp(0.0, f64::from(max)) as usize;
    let (c0, c1) = (clip(x0.floor(), width), clip(x1.ceil() + 1.0, width));
    let (r0, r1) = (clip(y0.floor(), height), clip(y1.ceil() + 1.0, height));
    (c0 < c1 && r0 < r1).then_some((c0, c1, r0, r1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_area_is_about_pi_r_squared() {
        let mut area = 0.0;
        capsule(100, 100, (50.0, 50.0), (50.0, 50.0), 10.0, |_, _, c| {
            area += c
        });
        assert!((area - std::f64::consts::PI * 100.0).abs() < 5.0, "{area}");
    }

    #[test]
    fn square_polygon_fills_its_pixels_and_clips() {
        let mut n = 0;
        polygon(
            10,
            10,
            &[(2.0, 2.0), (6.0, 2.0), (6.0, 5.0), (2.0, 5.0)],
            |_, _| n += 1,
        );
        assert_eq!(n, 12);
        let mut m = 0;
        polygon(
            10,
            10,
            &[(-5.0, -5.0), (20.0, -5.0), (20.0, 20.0), (-5.0, 20.0)],
            |_, _| m += 1,
        );
        assert_eq!(m, 100);
        capsule(10, 10, (f64::NAN, 0.0), (1.0, 1.0), 2.0, |_, _, _| {
            panic!("NaN must draw nothing")
        });
    }
}
