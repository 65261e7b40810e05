//! Planner weights and field parameters: every λ, margin and falloff, with their
//! defaults, in one place (paper Eq. metric/potential, appendix "Planning").
//!
//! | name | symbol | default | unit | role |
//! |---|---|---|---|---|
//! | `goal` | λ_goal | 4.0 | 1/m² | goal basin depth in V |
//! | `safe` | λ_safe | 3.0 | – | safety stretch of G and hill in V |
//! | `eff` | λ_eff | 40.0 | 1/m² | penalty on lift above the start |
//! | `up` | λ_up | 200.0 | 1/m² | extra metric stretch along up when lifted |
//! | `dyn` | λ_dyn | 40.0 | – | smoothness (E_dyn) in refinement |
//! | `anchor` | λ_anchor | 0.5 | 1/m² | pull towards the seed (or source track) |
//! | `m_obs` | m_obs | 0.01 | m | obstacle safety margin |
//! | `sigma_obs` | σ_obs | 0.03 | m | obstacle falloff |
//! | `m_haz` | m_haz | 0.08 | m | hazard safety margin |
//! | `sigma_haz` | σ_haz | 0.03 | m | hazard falloff |
//! | `goal_radius` | r_goal | 0.02 | m | radius of the goal set G(g) |
//! | `resolution` | – | 96 | voxels | voxels along the longest workspace side |
//! | `seed_epsilon` | ε | 2.0 | – | seed search bound: cost ≤ ε × optimal (1 = optimal) |
//!
//! Changing any λ re-uses the world's distance transforms; changing `resolution`
//! rebuilds the world.

use serde::{Deserialize, Serialize};

/// All tunable planner parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Weights {
    /// λ_goal (the file and `--set` call it `goal`; likewise for the other λs).
    #[serde(rename = "goal")]
    pub lambda_goal: f32,
    #[serde(rename = "safe")]
    pub lambda_safe: f32,
    #[serde(rename = "eff")]
    pub lambda_eff: f32,
    #[serde(rename = "up")]
    pub lambda_up: f32,
    #[serde(rename = "dyn")]
    pub lambda_dyn: f32,
    #[serde(rename = "anchor")]
    pub lambda_anchor: f32,
    pub m_obs: f32,
    pub sigma_obs: f32,
    pub m_haz: f32,
    pub sigma_haz: f32,
    pub goal_radius: f32,
    pub resolution: u32,
    /// The seed search's suboptimality bound ε (module docs; 1 = optimal A*).
    pub seed_epsilon: f32,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            lambda_goal: 4.0,
            lambda_safe: 3.0,
            lambda_eff: 40.0,
            lambda_up: 200.0,
            lambda_dyn: 40.0,
            lambda_anchor: 0.5,
            m_obs: 0.01,
            sigma_obs: 0.03,
            m_haz: 0.08,
            sigma_haz: 0.03,
            goal_radius: 0.02,
            resolution: 96,
            seed_epsilon: 2.0,
        }
    }
}

/// Why `--set NAME=VALUE` was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WeightError {
    /// The name is not one of [`Weights::NAMES`].
    #[error("unknown weight {0:?}; known: {names}", names = Weights::NAMES.join(", "))]
    Unknown(String),
    /// The value is not a number, negative, or out of its range.
    #[error("invalid value {value:?} for {name}: {why}")]
    Invalid {
        name: String,
        value: String,
        why: &'static str,
    },
    /// The value is above the largest the planner accepts for it.
    #[error("invalid value {value} for {name}: above its largest allowed value, {max}")]
    TooLarge { name: String, value: f32, max: f32 },
}

impl Weights {
    /// The settable names, in display order.
    pub const NAMES: [&'static str; 13] = [
        "goal",
        "safe",
        "eff",
        "up",
        "dyn",
        "anchor",
        "m_obs",
        "sigma_obs",
        "m_haz",
        "sigma_haz",
        "goal_radius",
        "resolution",
        "seed_epsilon",
    ];

    /// Reads a parameter by name.
    pub fn get(&self, name: &str) -> Option<f32> {
        Some(match name {
            "goal" => self.lambda_goal,
            "safe" => self.lambda_safe,
            "eff" => self.lambda_eff,
            "up" => self.lambda_up,
            "dyn" => self.lambda_dyn,
            "anchor" => self.lambda_anchor,
            "m_obs" => self.m_obs,
            "sigma_obs" => self.sigma_obs,
            "m_haz" => self.m_haz,
            "sigma_haz" => self.sigma_haz,
            "goal_radius" => self.goal_radius,
            "resolution" => self.resolution as f32,
            "seed_epsilon" => self.seed_epsilon,
            _ => return None,
        })
    }

    /// Sets a parameter by name, validating its range.
    pub fn set(&mut self, name: &str, value: f32) -> Result<(), WeightError> {
        let invalid = |why| WeightError::Invalid {
            name: name.to_string(),
            value: value.to_string(),
            why,
        };
        if !value.is_finite() {
            return Err(invalid("must be finite"));
        }
        if value < 0.0 && !matches!(name, "m_obs" | "m_haz") {
            return Err(invalid("must be non-negative"));
        }
        if matches!(name, "sigma_obs" | "sigma_haz") && value <= 0.0 {
            return Err(invalid("a falloff must be positive"));
        }
        let slot = match name {
            "goal" => &mut self.lambda_goal,
            "safe" => &mut self.lambda_safe,
            "eff" => &mut self.lambda_eff,
            "up" => &mut self.lambda_up,
            "dyn" => &mut self.lambda_dyn,
            "anchor" => &mut self.lambda_anchor,
            "m_obs" => &mut self.m_obs,
            "sigma_obs" => &mut self.sigma_obs,
            "m_haz" => &mut self.m_haz,
            "sigma_haz" => &mut self.sigma_haz,
            "goal_radius" => &mut self.goal_radius,
            "seed_epsilon" => {
                if value < 1.0 {
                    return Err(invalid("the seed bound ε must be at least 1 (1 = optimal)"));
                }
                &mut self.seed_epsilon
            }
            "resolution" => {
                if !(8.0..=512.0).contains(&value) {
                    return Err(invalid("resolution must be within 8..=512"));
                }
                self.resolution = value.round() as u32;
                return Ok(());
            }
            _ => return Err(WeightError::Unknown(name.to_string())),
        };
        *slot = value;
        Ok(())
    }

    /// Upper bound of each parameter (a value above it is a typo or an attack, and can
    /// overflow the fields), in [`Weights::NAMES`] order.
    pub const MAX: [f32; 13] = [
        1.0e4, 1.0e3, 1.0e5, 1.0e5, 1.0e4, 1.0e4, 1.0, 10.0, 1.0, 10.0, 10.0, 512.0, 10.0,
    ];

    /// Checks every parameter as [`Weights::set`] would, plus an upper bound: what a
    /// file may hold. Says which value is wrong and why.
    pub fn validate(&self) -> Result<(), WeightError> {
        for (name, max) in Self::NAMES.iter().zip(Self::MAX) {
            let v = self.get(name).unwrap_or(f32::NAN);
            let mut probe = Weights::default();
            probe.set(name, v)?;
            let too_big = if *name == "m_obs" || *name == "m_haz" {
                v.abs() > max
            } else {
                v > max
            };
            if too_big {
                return Err(WeightError::TooLarge {
                    name: name.to_string(),
                    value: v,
                    max,
                });
            }
        }
        Ok(())
    }

    /// Parses and applies `NAME=VALUE`.
    pub fn set_from_str(&mut self, assignment: &str) -> Result<(), WeightError> {
        let (name, value) = assignment
            .split_once('=')
            .ok_or_else(|| WeightError::Unknown(assignment.to_string()))?;
        let name = name.trim();
        let parsed: f32 = value.trim().parse().map_err(|_| WeightError::Invalid {
            name: name.to_string(),
            value: value.to_string(),
            why: "not a number",
        })?;
        self.set(name, parsed)
    }
}

/// A sweep of one weight: N evenly spaced values from A to B (`NAME=A:B:N`), what the
/// editor's sweep, `counterfactual --sweep` and `dataset cases --sweep` plan.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightSweep {
    pub name: String,
    pub values: Vec<f32>,
}

impl WeightSweep {
    /// Parses `NAME=A:B:N` (N values from A to B).
    pub fn parse(s: &str) -> Result<WeightSweep, String> {
        let (name, range) = s
            .split_once('=')
            .ok_or_else(|| format!("sweep {s:?}: expected NAME=A:B:N"))?;
        let p: Vec<&str> = range.split(':').collect();
        let bad = || format!("sweep {s:?}: expected NAME=A:B:N with numbers");
        if p.len() != 3 {
            return Err(bad());
        }
        let a: f32 = p[0].trim().parse().map_err(|_| bad())?;
        let b: f32 = p[1].trim().parse().map_err(|_| bad())?;
        let n: usize = p[2].trim().parse().map_err(|_| bad())?;
        if !(a.is_finite() && b.is_finite()) || n == 0 || n > 10_000 {
            return Err(format!("sweep {s:?}: A, B finite and 1 ≤ N ≤ 10000"));
        }
        Ok(WeightSweep::new(name.trim(), a, b, n))
    }

    /// `steps` values from `start` to `stop` (just `start` for one step).
    pub fn new(name: &str, start: f32, stop: f32, steps: usize) -> WeightSweep {
        let n = steps.max(1);
        let values = (0..n)
            .map(|k| {
                if n == 1 {
                    start
                } else {
                    start + (stop - start) * k as f32 / (n - 1) as f32
                }
            })
            .collect();
        WeightSweep {
            name: name.to_string(),
            values,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sweep_spaces_its_values_evenly_and_rejects_bad_ranges() {
        let s = WeightSweep::parse("safe=0:4:5").expect("sweep");
        assert_eq!(s.name, "safe");
        assert_eq!(s.values, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(WeightSweep::new("up", 2.0, 9.0, 1).values, vec![2.0]);
        assert_eq!(
            WeightSweep::new("up", 1.0, 0.0, 3).values,
            vec![1.0, 0.5, 0.0]
        );
        for bad in [
            "safe",
            "safe=0:1",
            "safe=0:x:3",
            "safe=0:1:0",
            "safe=nan:1:2",
        ] {
            assert!(WeightSweep::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_value_above_its_bound_names_the_bound() {
        let mut w = Weights::default();
        w.set("goal", 2.0e4).expect("a positive number is settable");
        let e = w.validate().expect_err("above the bound");
        assert_eq!(
            e.to_string(),
            "invalid value 20000 for goal: above its largest allowed value, 10000"
        );
    }

    #[test]
    fn set_get_by_name() {
        let mut w = Weights::default();
        for name in Weights::NAMES {
            let v = w.get(name).expect("known");
            w.set(name, v).expect("settable");
        }
        w.set_from_str("safe=0").expect("ok");
        assert_eq!(w.lambda_safe, 0.0);
        assert!(matches!(
            w.set_from_str("nope=1"),
            Err(WeightError::Unknown(_))
        ));
        assert!(w.set_from_str("goal=-1").is_err());
        assert!(w.set_from_str("goal=abc").is_err());
    }
}
