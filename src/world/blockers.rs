//! What blocks the body at a position: obstacle points by label, or unseen space, as
//! the planner's refusals and repair notes name them.

use serde::Serialize;

use super::world_state::WorldState;
use crate::math::Vec3;
use crate::scene::Scene;

/// What overlaps the body at some position: obstacle points of one label, or space the
/// camera does not see.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Blocker {
    /// Label name (or "extra point cloud"); empty for unseen space.
    pub label: String,
    /// Points of the label, or unseen voxels.
    pub points: usize,
    /// Their mean, scene frame, metres.
    pub center: [f32; 3],
    /// Unseen space ([`super::unseen`]) rather than points.
    pub unseen: bool,
}

impl Blocker {
    /// "12 points of 'table' around (0.12, 0.30, 0.95) m" for a list of blockers.
    pub fn describe(blockers: &[Blocker]) -> String {
        if blockers.is_empty() {
            return "no single point overlaps the body there (the C-space grid is conservative \
                    by a voxel: try a finer resolution)"
                .into();
        }
        blockers
            .iter()
            .map(|b| {
                if b.unseen {
                    return format!(
                        "space the camera does not see around ({:.2}, {:.2}, {:.2}) m (behind \
                         the surfaces it sees)",
                        b.center[0], b.center[1], b.center[2]
                    );
                }
                format!(
                    "{} point{} of '{}' around ({:.2}, {:.2}, {:.2}) m",
                    b.points,
                    if b.points == 1 { "" } else { "s" },
                    b.label,
                    b.center[0],
                    b.center[1],
                    b.center[2]
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl WorldState {
    /// The obstacle points that overlap the body (its box, bottom raised by the contact
    /// tolerance) with its centroid at `p_grid`, grouped by label, most points first,
    /// then the unseen space it overlaps, if any.
    pub fn blockers_at(&self, scene: &Scene, p_grid: &Vec3) -> Vec<Blocker> {
        let tol = self.config.contact_tolerance_m.max(0.0);
        let lo = p_grid
            + Vec3::new(
                self.body_min_in_grid.x,
                self.body_min_in_grid.y,
                (self.body_min_in_grid.z + tol).min(0.0),
            );
        let hi = p_grid + self.body_max_in_grid;
        let mut groups: Vec<(i64, usize, Vec3)> = Vec::new();
        for (q, label) in self.obstacle_points.in_box(&lo, &hi) {
            if (0..3).any(|a| q[a] < lo[a] || q[a] > hi[a]) {
                continue;
            }
            let key = *label as i64;
            match groups.iter_mut().find(|g| g.0 == key) {
                Some(g) => {
                    g.1 += 1;
                    g.2 += q;
                }
                None => groups.push((key, 1, *q)),
            }
        }
        groups.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        groups
            .into_iter()
            .map(|(key, count, sum)| {
                let label = if key < 0 {
                    "extra point cloud".to_string()
                } else if key == 0 {
                    "unlabelled".to_string()
                } else {
                    scene
                        .label(key as u16)
                        .map_or_else(|| format!("label {key}"), |l| l.name.clone())
                };
                let c = self.grid.to_scene(&(sum / count as f32));
                Blocker {
                    label,
                    points: count,
                    center: [c.x, c.y, c.z],
                    unseen: false,
                }
            })
            .chain(self.unseen_in_box(&lo, &hi))
            .collect()
    }

    /// The unseen voxels whose centres lie in the grid-frame box `lo`..`hi`.
    fn unseen_in_box(&self, lo: &Vec3, hi: &Vec3) -> Option<Blocker> {
        let (mut count, mut sum) = (0usize, Vec3::zeros());
        for i in self
            .grid
            .voxels_in_box(lo, hi)
            .filter(|&i| self.behind.occupied(i, 1.0))
        {
            count += 1;
            sum += self.grid.center_in_grid(self.grid.coords(i));
        }
        (count > 0).then(|| {
            let c = self.grid.to_scene(&(sum / count as f32));
            Blocker {
                label: String::new(),
                points: count,
                center: [c.x, c.y, c.z],
                unseen: true,
            }
        })
    }
}
