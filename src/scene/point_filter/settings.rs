//! The settings of the point-map filters, with their ranges.

use serde::{Deserialize, Serialize};

use crate::invalid::InvalidValue;

/// Parameters of the point-map filters; defaults are on. Changing one rebuilds the world.
///
/// | name | default | unit | what |
/// |---|---|---|---|
/// | `outliers` | true | – | drop points without local depth support |
/// | `window_px` | 1 | px | half-size of the support window (3×3) |
/// | `min_support` | 1 | points | neighbours needed within `depth_tol` |
/// | `depth_tol` | 0.02 | relative | depth agreement of neighbours / the near surface |
/// | `occlusion_edges` | true | – | drop flying pixels at occlusion edges |
/// | `edge_tol` | 0.02 | relative | disparity jump that makes an edge |
/// | `edge_thickness_px` | 2 | px | half-width of the edge band |
/// | `object_erode_px` | 3 | px | erosion of the object mask for its body |
/// | `object_band_px` | 3 | px | ring around the object mask ignored entirely |
/// | `object_depth_mads` | 4 | MADs | object depth outlier bound (0 disables) |
/// | `hazard_grow_px` | 2 | px | hazard masks grown onto same-depth neighbours |
/// | `smooth_px` | 2 | px | half-size of the edge-preserving depth smoothing (0 = off) |
/// | `repair_radius_m` | 0.05 | m | how far start and goal may move off stray points |
/// | `body_from_geometry` | true | – | the object's body rests on its support, sheds the support its mask holds, completes an under-segmented mask (`world::body`) |
/// | `unseen_occupied` | true | – | space behind the surfaces the camera sees is occupied (`world::unseen`) |
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PointFilters {
    pub outliers: bool,
    pub window_px: u32,
    pub min_support: u32,
    pub depth_tol: f32,
    pub occlusion_edges: bool,
    pub edge_tol: f32,
    pub edge_thickness_px: u32,
    pub object_erode_px: u32,
    pub object_band_px: u32,
    pub object_depth_mads: f32,
    pub hazard_grow_px: u32,
    pub smooth_px: u32,
    pub repair_radius_m: f32,
    pub body_from_geometry: bool,
    pub unseen_occupied: bool,
}

impl Default for PointFilters {
    fn default() -> Self {
        Self {
            outliers: true,
            window_px: 1,
            min_support: 1,
            depth_tol: 0.02,
            occlusion_edges: true,
            edge_tol: 0.02,
            edge_thickness_px: 2,
            object_erode_px: 3,
            object_band_px: 3,
            object_depth_mads: 4.0,
            hazard_grow_px: 2,
            smooth_px: 2,
            repair_radius_m: 0.05,
            body_from_geometry: true,
            unseen_occupied: true,
        }
    }
}

impl PointFilters {
    /// Every filter off: the point map is used as it is.
    pub fn off() -> Self {
        Self {
            outliers: false,
            occlusion_edges: false,
            object_erode_px: 0,
            object_band_px: 0,
            object_depth_mads: 0.0,
            hazard_grow_px: 0,
            smooth_px: 0,
            repair_radius_m: 0.0,
            body_from_geometry: false,
            unseen_occupied: false,
            ..Self::default()
        }
    }

    /// Checks every value is finite and in its range; says which is not.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        let px = [
            ("window_px", self.window_px),
            ("edge_thickness_px", self.edge_thickness_px),
            ("object_erode_px", self.object_erode_px),
            ("object_band_px", self.object_band_px),
            ("hazard_grow_px", self.hazard_grow_px),
            ("smooth_px", self.smooth_px),
        ];
        for (name, v) in px {
            if v > 16 {
                return Err(InvalidValue::new(
                    format!("filters.{name} = {v}"),
                    "must be within 0..=16 pixels",
                ));
            }
        }
        if self.min_support > 48 {
            return Err(InvalidValue::new(
                format!("filters.min_support = {}", self.min_support),
                "must be within 0..=48",
            ));
        }
        for (name, v) in [("depth_tol", self.depth_tol), ("edge_tol", self.edge_tol)] {
            if !v.is_finite() || !(0.0..=1.0).contains(&v) {
                return Err(InvalidValue::new(
                    format!("filters.{name} = {v}"),
                    "must be within [0, 1]",
                ));
            }
        }
        if !self.object_depth_mads.is_finite() || !(0.0..=100.0).contains(&self.object_depth_mads) {
            return Err(InvalidValue::new(
                format!("filters.object_depth_mads = {}", self.object_depth_mads),
                "must be within [0, 100]",
            ));
        }
        if !self.repair_radius_m.is_finite() || !(0.0..=1.0).contains(&self.repair_radius_m) {
            return Err(InvalidValue::new(
                format!("filters.repair_radius_m = {}", self.repair_radius_m),
                "must be within [0, 1] m",
            ));
        }
        Ok(())
    }
}
