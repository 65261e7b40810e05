//! The 3D camera: orbit (right drag), pan (middle drag or shift+right), zoom (scroll),
//! a "photo view" that returns to the first frame's own camera (the scene origin, seen
//! through the image's own pinhole: [`PinholeProjection`]), reset, and focus on the
//! object. Mouse input is taken only when egui does not want it.

use bevy::camera::{CameraProjection, SubCameraView};
use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::math::Vec3A;
use bevy::prelude::*;

use crate::scene::Intrinsics;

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

/// The first image's pinhole camera as a Bevy projection: a frustum through the image's
/// edges as the intrinsics place them around the principal point (off-axis when the
/// principal point is off the image centre, as in most RGB-D calibrations), so the photo
/// view lines the point map up with the image pixel for pixel at the image's aspect. The
/// whole image is always in view: it fills the view's height when the view is wider than
/// the image (more is seen left and right), its width when the view is narrower (more
/// above and below).
/// Reverse-z with an infinite far plane, like Bevy's perspective.
#[derive(Clone, Copy, Debug)]
pub struct PinholeProjection {
    /// Tangents of the image's edges in view space (y up).
    pub left: f32,
    pub right: f32,
    pub bottom: f32,
    pub top: f32,
    pub near: f32,
    pub far: f32,
    /// Width / height of the view.
    pub aspect: f32,
    /// Width / height of the image.
    pub image_aspect: f32,
}

impl PinholeProjection {
    /// The projection of intrinsics `k` (pixel centres at half-integers: the image spans
    /// u ∈ [0, W], v ∈ [0, H]).
    pub fn new(k: &Intrinsics) -> Self {
        Self {
            left: -k.cx / k.fx,
            right: (k.width as f32 - k.cx) / k.fx,
            bottom: -(k.height as f32 - k.cy) / k.fy,
            top: k.cy / k.fy,
            near: 0.01,
            far: 100.0,
            aspect: k.width as f32 / k.height.max(1) as f32,
            image_aspect: k.width as f32 / k.height.max(1) as f32,
        }
    }

    /// Tangent bounds (left, right, bottom, top) of the whole view: the image's own when
    /// the view has the image's aspect (non-square pixels stretched as an image viewer
    /// shows them), wider or narrower about the image centre otherwise.
    fn bounds(&self) -> (f32, f32, f32, f32) {
        if self.aspect >= self.image_aspect {
            let mid = 0.5 * (self.left + self.right);
            let half = 0.5 * (self.right - self.left) * self.aspect / self.image_aspect;
            (mid - half, mid + half, self.bottom, self.top)
        } else {
            // A view narrower than the image: the whole width, letterboxed above and below.
            let mid = 0.5 * (self.bottom + self.top);
            let half = 0.5 * (self.top - self.bottom) * self.image_aspect / self.aspect;
            (self.left, self.right, mid - half, mid + half)
        }
    }

    fn matrix(&self, (l, r, b, t): (f32, f32, f32, f32)) -> Mat4 {
        Mat4::from_cols(
            Vec4::new(2.0 / (r - l), 0.0, 0.0, 0.0),
            Vec4::new(0.0, 2.0 / (t - b), 0.0, 0.0),
            Vec4::new((r + l) / (r - l), (t + b) / (t - b), 0.0, -1.0),
            Vec4::new(0.0, 0.0, self.near, 0.0),
        )
    }
}

impl CameraProjection for PinholeProjection {
    fn get_clip_from_view(&self) -> Mat4 {
        self.matrix(self.bounds())
    }

    fn get_clip_from_view_for_sub(&self, sub: &SubCameraView) -> Mat4 {
        let (l, r, b, t) = self.bounds();
        let (fw, fh) = (sub.full_size.x as f32, sub.full_size.y as f32);
        let (sw, sh) = (sub.size.x as f32, sub.size.y as f32);
        // Sub-view offsets count y from the top.
        let (ox, oy) = (sub.offset.x, fh - (sub.offset.y + sh));
        self.matrix((
            l + (r - l) * ox / fw,
            l + (r - l) * (ox + sw) / fw,
            b + (t - b) * oy / fh,
            b + (t - b) * (oy + sh) / fh,
        ))
    }

    fn update(&mut self, width: f32, height: f32) {
        if width > 0.0 && height > 0.0 {
            self.aspect = width / height;
        }
    }

    fn far(&self) -> f32 {
        self.far
    }

    fn get_frustum_corners(&self, z_near: f32, z_far: f32) -> [Vec3A; 8] {
        let (l, r, b, t) = self.bounds();
        let (n, f) = (z_near.abs(), z_far.abs());
        // The order Bevy's cascades expect: bottom right, top right, top left, bottom left.
        [
            Vec3A::new(r * n, b * n, z_near),
            Vec3A::new(r * n, t * n, z_near),
            Vec3A::new(l * n, t * n, z_near),
            Vec3A::new(l * n, b * n, z_near),
            Vec3A::new(r * f, b * f, z_far),
            Vec3A::new(r * f, t * f, z_far),
            Vec3A::new(l * f, t * f, z_far),
            Vec3A::new(l * f, b * f, z_far),
        ]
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
    crate::math::median_in_place(&mut z).max(0.1)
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
        if cam.fitted == session.opened {
            continue;
        }
        let fov_y = scene.intrinsics.fov_y();
        *cam = OrbitCamera {
            fitted: session.opened,
            ..OrbitCamera::photo(median_depth(scene), fov_y)
        };
        *proj = Projection::custom(PinholeProjection::new(&scene.intrinsics));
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
        let shift = super::modifiers::shift_held(&keys);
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
        // Ctrl+scroll (either Ctrl) resizes the brush instead.
        if scroll.delta.y != 0.0 && !super::modifiers::ctrl_held(&keys) {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// In the photo view a scene point lands on the pixel the intrinsics project it to,
    /// principal point off the centre included.
    #[test]
    fn photo_view_projects_like_the_intrinsics() {
        let k = Intrinsics {
            fx: 500.0,
            fy: 510.0,
            cx: 290.0,
            cy: 205.0,
            width: 640,
            height: 480,
        };
        let projection = PinholeProjection::new(&k);
        let clip_from_world = projection.get_clip_from_view()
            * OrbitCamera::photo(1.5, k.fov_y())
                .transform()
                .to_matrix()
                .inverse();
        for p in [
            crate::math::Vec3::new(0.1, -0.2, 1.3),
            crate::math::Vec3::new(-0.4, 0.3, 2.0),
            crate::math::Vec3::new(0.0, 0.0, 0.7),
        ] {
            let (u, v) = k.project(&p).expect("in front");
            let clip = clip_from_world * super::to_bevy(&p).extend(1.0);
            let ndc = clip.truncate() / clip.w;
            let (pu, pv) = (
                (ndc.x + 1.0) * 0.5 * k.width as f32,
                (1.0 - ndc.y) * 0.5 * k.height as f32,
            );
            assert!(
                (pu - u).abs() < 1e-2 && (pv - v).abs() < 1e-2,
                "{p:?}: ({pu}, {pv}) vs ({u}, {v})"
            );
            assert!(ndc.z > 0.0 && ndc.z < 1.0);
        }
    }

    /// Whatever the view's shape, the photo view shows the whole image: its corners land
    /// inside the view, touching two opposite edges.
    #[test]
    fn photo_view_letterboxes_the_whole_image() {
        let k = Intrinsics {
            fx: 500.0,
            fy: 500.0,
            cx: 320.0,
            cy: 240.0,
            width: 640,
            height: 480,
        };
        for (w, h) in [
            (300.0, 600.0),
            (1600.0, 400.0),
            (640.0, 480.0),
            (500.0, 500.0),
        ] {
            let mut projection = PinholeProjection::new(&k);
            projection.update(w, h);
            let m = projection.get_clip_from_view();
            let z = 2.0;
            let corner = |u: f32, v: f32| {
                let p = Vec4::new((u - k.cx) / k.fx * z, -(v - k.cy) / k.fy * z, -z, 1.0);
                let c = m * p;
                (c.x / c.w, c.y / c.w)
            };
            let (x0, y0) = corner(0.0, 0.0);
            let (x1, y1) = corner(640.0, 480.0);
            for v in [x0, y0, x1, y1] {
                assert!(v.abs() <= 1.0 + 1e-4, "view {w}x{h}: corner at {v}");
            }
            let fills_width = (x0 + 1.0).abs() < 1e-3 && (x1 - 1.0).abs() < 1e-3;
            let fills_height = (y0 - 1.0).abs() < 1e-3 && (y1 + 1.0).abs() < 1e-3;
            assert!(
                fills_width || fills_height,
                "view {w}x{h}: ({x0},{y0}) ({x1},{y1})"
            );
        }
    }
}
