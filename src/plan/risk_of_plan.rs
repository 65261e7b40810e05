//! The violation probability of a plan record ([`super::plan_file::Plan`], scene frame):
//! its frames and rotations taken into the grid frame of the world it was made in, for
//! [`super::risk::estimate`].

use super::metrics::Body;
use super::plan_file::{Plan, from_rows};
use super::risk::{FrameNoise, Motion, PerceptionModel, Risk, estimate};
use crate::math::{Mat3, Vec3};
use crate::world::WorldState;

/// P(violation) of `plan`'s motion (made in `world` of `scene`) under `model`, with the
/// body's hull and the frame's noise taken afresh: it can run anywhere after the plan
/// (the editor runs it off its UI thread).
pub fn of_plan(
    scene: &crate::scene::Scene,
    world: &WorldState,
    plan: &Plan,
    model: &PerceptionModel,
) -> Risk {
    let noise = FrameNoise::of(scene);
    of_plan_with(world, &Body::new(world), plan, &noise, model)
}

/// [`of_plan`] with the body's hull and the frame's noise given.
pub fn of_plan_with(
    world: &WorldState,
    body: &Body,
    plan: &Plan,
    noise: &FrameNoise,
    model: &PerceptionModel,
) -> Risk {
    let grid = &world.grid;
    let frames: Vec<Vec3> = plan
        .frames
        .iter()
        .map(|p| grid.to_grid(&Vec3::from(*p)))
        .collect();
    let g = grid.grid_from_scene;
    let rotations: Vec<Mat3> = plan
        .rotations
        .iter()
        .map(|r| g * from_rows(r) * g.transpose())
        .collect();
    let motion = Motion {
        frames: &frames,
        rotations: &rotations,
    };
    estimate(world, body, motion, noise, model)
}
