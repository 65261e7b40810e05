//! The gravity-up direction: given; or from the planes of the point map
//! ([`super::planes`]: the horizontal levels agree on it, no label is read); or, where
//! the geometry shows no such planes, from the largest support label by a least-squares
//! plane fit (normal = smallest principal axis of its points); else the camera's −y.

use serde::{Deserialize, Serialize};

use crate::math::Vec3;

/// Where the scene's up vector came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UpSource {
    /// Written in the manifest.
    Given,
    /// The detected planes of the point map (parallel support levels).
    Planes,
    /// Fitted on a support label's points (no planes found in the geometry).
    SupportPlane,
    /// No support points: the camera's −y.
    CameraFallback,
}

/// Minimum number of support points for a plane fit.
pub const MIN_SUPPORT_POINTS: usize = 50;

/// Fits a plane to `points` and returns its unit normal oriented towards camera-up (−y).
pub fn fit_up(points: &[Vec3]) -> Option<Vec3> {
    if points.len() < MIN_SUPPORT_POINTS {
        return None;
    }
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold(nalgebra::Vector3::<f64>::zeros(), |a, p| {
            a + p.cast::<f64>()
        })
        / n;
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for p in points {
        let d = p.cast::<f64>() - mean;
        cov += d * d.transpose();
    }
    let eig = nalgebra::SymmetricEigen::new(cov / n);
    let (i, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let mut normal: Vec3 = eig.eigenvectors.column(i).into_owned().cast::<f32>();
    if !normal.iter().all(|v| v.is_finite()) || normal.norm() < 0.5 {
        return None;
    }
    normal.normalize_mut();
    if normal.y > 0.0 {
        normal = -normal;
    }
    Some(normal)
}

/// The fallback up: the camera's −y.
pub fn camera_up() -> Vec3 {
    Vec3::new(0.0, -1.0, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilted_plane_normal() {
        let up = Vec3::new(0.0, -0.8, -0.6);
        let a = Vec3::new(1.0, 0.0, 0.0);
        let b = up.cross(&a).normalize();
        let pts: Vec<Vec3> = (0..400)
            .map(|i| {
                let (u, v) = ((i % 20) as f32 * 0.05, (i / 20) as f32 * 0.05);
                Vec3::new(0.0, 0.5, 2.0) + a * u + b * v
            })
            .collect();
        let n = fit_up(&pts).expect("fit");
        assert!((n - up).norm() < 1e-4, "{n:?}");
        assert!(fit_up(&pts[..10]).is_none());
    }
}
