//! Thinning the points of a curve: evenly spaced indices, buckets keeping
//! their extremes, and vertices too close in pixels.

/// Indices 0..n thinned to at most `max` evenly spaced ones (always keeping
/// the last); `max == 0` keeps all.
pub(super) fn stride(n: usize, max: usize) -> Vec<usize> {
    if max == 0 || n <= max {
        return (0..n).collect();
    }
    let step = n.div_ceil(max);
    let mut idx: Vec<usize> = (0..n).step_by(step).collect();
    if idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    idx
}

/// Thins a time series to about `max` points, keeping each bucket's minimum
/// and maximum so peaks survive; non-finite points are dropped.
pub fn decimate(t: &[f64], y: &[f64], max: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    let pts = (0..n).filter(|&i| t[i].is_finite() && y[i].is_finite());
    if max == 0 || n <= max {
        return pts.map(|i| (t[i], y[i])).collect();
    }
    let idx: Vec<usize> = pts.collect();
    let buckets = (max / 2).max(1);
    let size = idx.len().div_ceil(buckets).max(1);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for chunk in idx.chunks(size) {
        let (mut lo, mut hi) = (chunk[0], chunk[0]);
        for &i in chunk {
            if y[i] < y[lo] {
                lo = i;
            }
            if y[i] > y[hi] {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((t[a], y[a]));
        if b != a {
            out.push((t[b], y[b]));
        }
    }
    if let Some(&last) = idx.last() {
        if out.last() != Some(&(t[last], y[last])) {
            out.push((t[last], y[last]));
        }
    }
    out
}

/// Drops points closer than `min_px` pixels (Manhattan distance, with
/// `scale` pixels per unit on each axis) to the last point kept, always
/// keeping the first and last. Thick lines rasterise cleanly only when
/// their vertices are a little apart.
pub(super) fn simplify(points: &[(f64, f64)], scale: (f64, f64), min_px: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    for (i, &p) in points.iter().enumerate() {
        match out.last() {
            Some(&q)
                if i + 1 < points.len()
                    && ((p.0 - q.0) * scale.0).abs() + ((p.1 - q.1) * scale.1).abs() < min_px => {}
            _ => out.push(p),
        }
    }
    out
}
