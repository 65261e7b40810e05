//! Bodies from the evidence: a thin object lying flat (a knife, a book, a phone on a
//! cutting board) keeps its thickness and its centre — the centre of the body's box,
//! completed from what the camera sees of it — within 1 cm of the truth at every image
//! size.

use optiworld::math::Vec3;
use optiworld::synth::raycast::{self, Shape};
use optiworld::synth::write_rendered;
use optiworld::{PlanOutcome, PlanRequest, Planner, Scene};

#[test]
fn thin_objects_keep_their_thickness_and_their_centre() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    // Half sizes; `None` keeps the layout's knife (20 × 2.8 × 1.2 cm, turned 9°).
    let things = [
        ("knife", None),
        ("book", Some(Vec3::new(0.10, 0.075, 0.015))),
        ("phone", Some(Vec3::new(0.075, 0.035, 0.004))),
    ];
    for (name, half) in things {
        for size in [(480, 320), (640, 480), (1280, 720)] {
            let mut s = optiworld::synth::hard::layout("knife", size).expect("layout");
            let object = s.object;
            let mut truth = None;
            for p in s.primitives.iter_mut().filter(|p| p.label == object) {
                if let Shape::Cuboid {
                    center, half: h, ..
                } = &mut p.shape
                {
                    if let Some(new) = half {
                        // Lying on the board as the knife does.
                        center.z += new.z - h.z;
                        *h = new;
                    }
                    truth = Some((*center, 2.0 * h.z));
                }
            }
            let (centre, thickness) = truth.expect("the object is a cuboid");
            let d = dir.path().join(format!("{name}_{}", size.0));
            let rendered = raycast::render(&s.primitives, &s.camera);
            write_rendered(&s, &rendered, &d).expect("write");
            let scene = Scene::load(&d).expect("load");
            let mut planner = Planner::new();
            let req = PlanRequest::new(scene.annotation.clone());
            let outcome = planner.plan(&scene, &req).expect("plan");
            assert!(
                matches!(outcome, PlanOutcome::Planned(_)),
                "{name} {size:?}: no plan"
            );
            let w = planner.world().expect("world");
            let (lo, hi) = (w.body_min_in_grid, w.body_max_in_grid);
            let box_centre = w.grid.to_scene(&(w.start_in_grid + (lo + hi) * 0.5));
            let error = (box_centre - s.camera.to_camera(&centre)).norm();
            assert!(
                error <= 0.01,
                "{name} {size:?}: the body's centre is {:.1} mm from the {name}'s",
                error * 1e3
            );
            let height = hi.z - lo.z;
            assert!(
                (height - thickness).abs() <= 0.002,
                "{name} {size:?}: {:.1} mm thick, the {name} {:.1} mm",
                height * 1e3,
                thickness * 1e3
            );
        }
    }
}
