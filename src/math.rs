//! The scalar, point and vector types, chosen once for the whole core.
//!
//! Everything geometric is `f32` in metres. Points are in the *scene frame* (the
//! first image's OpenCV camera frame: x right, y down, z forward) unless a name
//! says otherwise (`*_in_grid` for the gravity-aligned voxel-grid frame).

/// A 3D vector or point, metres.
pub type Vec3 = nalgebra::Vector3<f32>;
/// A 3×3 matrix (rotations between frames).
pub type Mat3 = nalgebra::Matrix3<f32>;
/// A 4×4 homogeneous transform.
pub type Mat4 = nalgebra::Matrix4<f32>;

/// Converts a `[f32; 3]` into a [`Vec3`].
#[inline]
pub fn vec3(p: [f32; 3]) -> Vec3 {
    Vec3::new(p[0], p[1], p[2])
}

/// Whether all three coordinates are finite.
#[inline]
pub fn is_finite3(p: &[f32; 3]) -> bool {
    p[0].is_finite() && p[1].is_finite() && p[2].is_finite()
}

/// The median of `v` (the upper middle for an even count), reordering `v`; NaN when empty.
pub fn median_in_place(v: &mut [f32]) -> f32 {
    quantile_in_place(v, 0.5)
}

/// The value at quantile `q` ∈ [0, 1] of `v`, nearest rank (index round((n − 1)·q)), in
/// linear time, reordering `v`; NaN when empty. What the benchmarks' p50/p95, the colour
/// scales' 98th percentile and the medians of the filters all use.
pub fn quantile_in_place(v: &mut [f32], q: f64) -> f32 {
    select_quantile(v, q, f32::total_cmp).unwrap_or(f32::NAN)
}

/// [`quantile_in_place`] for `f64` samples (timings), leaving `v` as it is.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    select_quantile(&mut v.to_vec(), q, f64::total_cmp).unwrap_or(f64::NAN)
}

// Generic over the comparison (not a `fn` pointer): inlined, a selection over 20 000
// samples takes a third of the time.
fn select_quantile<T: Copy>(
    v: &mut [T],
    q: f64,
    cmp: impl FnMut(&T, &T) -> std::cmp::Ordering,
) -> Option<T> {
    let last = v.len().checked_sub(1)?;
    let k = ((last as f64 * q.clamp(0.0, 1.0)).round() as usize).min(last);
    Some(*v.select_nth_unstable_by(k, cmp).1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_nearest_rank() {
        let mut v = [5.0f32, 1.0, 4.0, 2.0, 3.0];
        assert_eq!(median_in_place(&mut v), 3.0);
        let mut even = [4.0f32, 1.0, 3.0, 2.0];
        assert_eq!(median_in_place(&mut even), 3.0, "the upper middle");
        let t: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(quantile(&t, 0.95), 95.0);
        assert_eq!(quantile(&t, 0.0), 1.0);
        assert_eq!(quantile(&t, 1.0), 100.0);
        assert!(quantile(&[], 0.5).is_nan());
        assert!(median_in_place(&mut []).is_nan());
    }
}
