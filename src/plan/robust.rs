//! The `robust` variant: chance-constrained planning. The full method's plan is taken
//! when its violation probability over the perception model's sampled worlds
//! ([`super::risk`]) is at most ε_risk (`risk_max`); otherwise the plan is made again with
//! the obstacle and hazard margins (m_obs, m_haz) wider and unseen space dearer
//! (λ_unseen), step by step, until one reaches its goal within ε_risk. The plan kept is
//! the first that does, or else the one that reaches its goal (where any does) with the
//! least violation probability; its notes say which margins it took and why.

use super::plan_file::PlanStatus;
use super::planner::{InWorld, PlanRequest, PlannedInWorld, Planner};
use super::variant::Variant;
use crate::scene::Scene;
use crate::world::WorldError;

/// The margin widenings tried (metres, added to m_obs and m_haz) and the factors on
/// λ_unseen that go with them.
const STEPS: [(f32, f32); 4] = [(0.0, 1.0), (0.01, 3.0), (0.02, 10.0), (0.04, 30.0)];

impl Planner {
    /// Plans `req` as the `robust` variant (see the module text).
    pub(super) fn plan_robust(
        &mut self,
        scene: &Scene,
        req: &PlanRequest,
    ) -> Result<InWorld, WorldError> {
        plan(self, scene, req)
    }
}

fn plan(planner: &mut Planner, scene: &Scene, req: &PlanRequest) -> Result<InWorld, WorldError> {
    let model = req.risk.unwrap_or_default();
    let eps = req.annotation.weights.risk_max;
    // (plan, its step, its P(violation)); and the P(violation) as asked.
    let mut best: Option<(PlannedInWorld, usize, f32)> = None;
    let mut as_asked = None;
    for (step, &(wider, dearer)) in STEPS.iter().enumerate() {
        let mut asked = req.clone();
        asked.variant = Variant::Full;
        asked.risk = None;
        let w = &mut asked.annotation.weights;
        w.m_obs = (w.m_obs + wider).min(1.0);
        w.m_haz = (w.m_haz + wider).min(1.0);
        w.lambda_unseen = (w.lambda_unseen * dearer).min(1.0e3);
        let mut planned = match planner.plan_as_asked(scene, &asked)? {
            InWorld::Planned(planned) => planned,
            // No plan as asked: none with wider margins either.
            InWorld::NoPlan(why) if step == 0 => return Ok(InWorld::NoPlan(why)),
            InWorld::NoPlan(_) => continue,
        };
        let risk = planner.risk_of(scene, &planned, &model);
        let p = risk.p_violation;
        as_asked.get_or_insert(p);
        planned.plan.risk = Some(risk);
        let reached = planned.plan.status == PlanStatus::Reached;
        let better = match &best {
            None => true,
            Some((b, _, bp)) => {
                let b_reached = b.plan.status == PlanStatus::Reached;
                (reached && !b_reached) || (reached == b_reached && p < *bp)
            }
        };
        if better {
            best = Some((planned, step, p));
        }
        if reached && p <= eps {
            break;
        }
    }
    let Some((mut planned, step, p)) = best else {
        unreachable!("the first step either plans or returns");
    };
    let as_asked = as_asked.unwrap_or(p);
    let (wider, dearer) = STEPS[step];
    let how = if step == 0 {
        "with the margins as set".to_string()
    } else {
        format!(
            "with the obstacle and hazard margins {:.0} cm wider and λ_unseen ×{dearer:.0} \
             (P(violation) {as_asked:.2} as set)",
            wider * 100.0
        )
    };
    let verdict = if p <= eps {
        format!("robust: P(violation) {p:.2} ≤ ε_risk {eps:.2} {how}")
    } else {
        format!(
            "robust: no margin tried brought P(violation) to ε_risk {eps:.2} or below; the \
             plan that violates least, {p:.2}, {how}"
        )
    };
    planned.plan.notes.push(verdict);
    planned.plan.variant = Variant::Robust;
    Ok(InWorld::Planned(planned))
}
