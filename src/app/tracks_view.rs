//! Source vs edited motion of a video-editing session (`view --tracks`): the source's
//! representative track, the edited one, and a few foreground tracks of each, side by
//! side in the 3D view, with the metrics table in the plan panel.

use std::sync::Arc;

use bevy::prelude::*;

use super::convert::to_bevy;
use crate::math::Vec3;
use crate::scene::Scene;
use crate::tracks::EditResult;
use crate::tracks::edit::TrackMetrics;

/// Colour of the source track.
pub const SOURCE_COLOR: [f32; 3] = [0.35, 0.55, 1.0];
/// Colour of the edited track.
pub const EDITED_COLOR: [f32; 3] = [0.2, 1.0, 0.4];

/// A video-editing result to show (a scene preloaded from the tracks).
#[derive(Resource, Clone)]
pub struct TracksOverlay {
    pub scene: Arc<Scene>,
    pub source: Vec<Vec3>,
    pub edited: Vec<Vec3>,
    /// A few foreground tracks (source, edited), for context.
    pub samples: Vec<(Vec<Vec3>, Vec<Vec3>)>,
    pub source_metrics: TrackMetrics,
    pub edited_metrics: TrackMetrics,
    pub show: bool,
}

impl TracksOverlay {
    /// Takes what the editor needs from an edit (`coords` are the source's (T, N, 3)).
    pub fn new(result: &EditResult, source_coords: &[f32], frames: usize, points: usize) -> Self {
        let at = |c: &[f32], t: usize, n: usize| {
            let o = (t * points + n) * 3;
            Vec3::new(c[o], c[o + 1], c[o + 2])
        };
        let fg: Vec<usize> = (0..points).filter(|&n| result.foreground[n]).collect();
        let step = (fg.len() / 6).max(1);
        let samples = fg
            .iter()
            .step_by(step)
            .take(6)
            .map(|&n| {
                (
                    (0..frames).map(|t| at(source_coords, t, n)).collect(),
                    (0..frames).map(|t| at(&result.coords, t, n)).collect(),
                )
            })
            .collect();
        Self {
            scene: Arc::new(result.scene.clone()),
            source: result.source.clone(),
            edited: result.edited.clone(),
            samples,
            source_metrics: result.source_metrics,
            edited_metrics: result.edited_metrics,
            show: true,
        }
    }
}

/// Draws source (blue) and edited (green) tracks.
pub fn draw_tracks(
    mut gizmos: Gizmos<super::overlay::PathGizmos>,
    mut thin: Gizmos,
    overlay: Option<Res<TracksOverlay>>,
) {
    let Some(o) = overlay else { return };
    if !o.show {
        return;
    }
    let c = |v: [f32; 3]| Color::srgb(v[0], v[1], v[2]);
    gizmos.linestrip(o.source.iter().map(to_bevy), c(SOURCE_COLOR));
    gizmos.linestrip(o.edited.iter().map(to_bevy), c(EDITED_COLOR));
    for (s, e) in &o.samples {
        thin.linestrip(s.iter().map(to_bevy), c(SOURCE_COLOR).with_alpha(0.5));
        thin.linestrip(e.iter().map(to_bevy), c(EDITED_COLOR).with_alpha(0.5));
    }
}
