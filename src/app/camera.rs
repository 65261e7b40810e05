//! The 3D camera: orbit (right drag), pan (middle drag or shift+right), zoom (scroll),
//! a "photo view" that returns to the first frame's own camera (the scene origin with the
//! image's vertical field of view), reset, and focus on the object. Mouse input is taken
//! only when egui does not want it.

use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::prelude::*;

use super::convert::{arr_to_bevy, to_bevy};
use super::state::{PlanState, Session};

/// The editor camera's orbit state. The camera sits at `focus + R(yaw, pitch)·(0,0,distance)`.
#[derive(Component, Clone, Copy, Debug)]
pub struct OrbitCamera {
    pub focus: Vec3,
    pub yaw: f32,
    pub pitch: f32,
    pub distance: f32,
    /// Vertical field of view (radians), the scene image's.
    pub fov_y: f32,
    /// Scene generation this camera was fitted to.
    pub fitted: u64,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            focus: Vec3::new(0.0, 0.0, -1.0),
            yaw: 0.0,
            pitch: 0.0,
            distance: 1.0,
            fov_y: 0.8,
            fitted: u64::MAX,
        }
    }
}

impl OrbitCamera {
    /// The pose as a transform.
    pub fn transform(&self) -> Transform {
        let rot = Quat::from_euler(EulerRot::YXZ, self.yaw, self.pitch, 0.0);
        let eye = self.focus + rot * Vec3::new(0.0, 0.0, self.distance);
        Transform::from_translation(eye).with_rotation(rot)
    }

    /// The first frame's camera: at the origin, looking along the optical axis, with the
    /// orbit focus on the scene's median depth.
    pub fn photo(depth: f32, fov_y: f32) -> Self {
        Self {
            focus: Vec3::new(0.0, 0.0, -depth),
            yaw: 0.0,
            pitch: 0.0,
            distance: depth,
            fov_y,
            fitted: 0,
        }
    }

    /// An orbit view around `focus` at yaw/pitch in degrees.
    pub fn orbit_deg(&self, yaw_deg: f32, pitch_deg: f32, distance: Option<f32>) -> Self {
        Self {
            yaw: yaw_deg.to_radians(),
            pitch: pitch_deg.to_radians(),
            distance: distance.unwrap_or(self.distance),
            ..*self
        }
    }
}

/// Median depth of the scene (for the photo view's focus).
pub fn median_depth(scene: &crate::scene::Scene) -> f32 {
    let mut z: Vec<f32> = scene
        .valid_indices()
        .map(|i| scene.points[i][2])
        .step_by(17)
        .collect();
    if z.is_empty() {
        return 1.0;
    }
    let k = z.len() / 2;
    let (_, m, _) = z.select_nth_unstable_by(k, f32::total_cmp);
    m.max(0.1)
}

/// Which view to go to.
#[derive(Message, Clone, Copy, Debug)]
pub enum CameraCommand {
    Photo,
    Reset,
    FocusObject,
    Orbit {
        yaw_deg: f32,
        pitch_deg: f32,
        distance: Option<f32>,
    },
    /// A top-down view over the plan.
    TopDown,
}

/// Fits the camera to a newly opened scene (photo view).
pub fn fit_camera_to_scene(
    session: Res<Session>,
    mut cams: Query<(&mut OrbitCamera, &mut Projection)>,
) {
    let Some(scene) = &session.scene else { return };
    for (mut cam, mut proj) in &mut cams {
        if cam.fitted == session.generation {
            continue;
        }
        let fov_y = scene.intrinsics.fov_y();
        *cam = OrbitCamera {
            fitted: session.generation,
            ..OrbitCamera::photo(median_depth(scene), fov_y)
        };
        *proj = Projection::Perspective(PerspectiveProjection {
            fov: fov_y,
            near: 0.01,
            far: 100.0,
            ..default()
        });
    }
}

/// Applies camera commands.
pub fn apply_camera_commands(
    mut reader: MessageReader<CameraCommand>,
    session: Res<Session>,
    plan: Res<PlanState>,
    mut cams: Query<&mut OrbitCamera>,
) {
    let Some(scene) = &session.scene else { return };
    for cmd in reader.read() {
        for mut cam in &mut cams {
            let fitted = cam.fitted;
            match *cmd {
                CameraCommand::Photo | CameraCommand::Reset => {
                    *cam = OrbitCamera {
                        fitted,
                        ..OrbitCamera::photo(median_depth(scene), scene.intrinsics.fov_y())
                    };
                }
                CameraCommand::FocusObject => {
                    if let Some(p) = &plan.plan {
                        let focus = arr_to_bevy(p.start);
                        cam.distance = (cam.transform().translation - focus)
                            .length()
                            .clamp(0.2, 5.0);
                        cam.focus = focus;
                    }
                }
                CameraCommand::Orbit {
                    yaw_deg,
                    pitch_deg,
                    distance,
                } => {
                    *cam = cam.orbit_deg(yaw_deg, pitch_deg, distance);
                }
                CameraCommand::TopDown => {
                    let up = to_bevy(&scene.up);
                    if let Some(p) = &plan.plan {
                        let a = arr_to_bevy(p.start);
                        let b = arr_to_bevy(p.goal);
                        cam.focus = (a + b) * 0.5;
                        cam.distance = ((a - b).length() * 1.6).max(0.5);
                    }
                    // Pitch so the view axis is along −up.
                    let forward = -up;
                    cam.pitch = forward.y.clamp(-0.999, 0.999).asin();
                    cam.yaw = (-forward.x).atan2(-forward.z);
                }
            }
        }
    }
}

/// Mouse orbit/pan/zoom (only when the pointer is over the 3D view).
pub fn orbit_input(
    buttons: Res<ButtonInput<MouseButton>>,
    keys: Res<ButtonInput<KeyCode>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    mut cams: Query<&mut OrbitCamera>,
) {
    for mut cam in &mut cams {
        let d = motion.delta;
        let shift = keys.pressed(KeyCode::ShiftLeft) || keys.pressed(KeyCode::ShiftRight);
        if buttons.pressed(MouseButton::Middle) || (buttons.pressed(MouseButton::Right) && shift) {
            let t = cam.transform();
            let scale = cam.distance * 0.0015;
            let right = t.rotation * Vec3::X;
            let upv = t.rotation * Vec3::Y;
            cam.focus += (-right * d.x + upv * d.y) * scale;
        } else if buttons.pressed(MouseButton::Right) {
            cam.yaw -= d.x * 0.005;
            cam.pitch = (cam.pitch - d.y * 0.005).clamp(-1.55, 1.55);
        }
        if scroll.delta.y != 0.0 && !keys.pressed(KeyCode::ControlLeft) {
            cam.distance = (cam.distance * (1.0 - scroll.delta.y * 0.1)).clamp(0.05, 50.0);
        }
    }
}

/// Writes the orbit state into the camera transform.
pub fn sync_camera_transform(mut cams: Query<(&OrbitCamera, &mut Transform)>) {
    for (cam, mut t) in &mut cams {
        let want = cam.transform();
        if *t != want {
            *t = want;
        }
    }
}
