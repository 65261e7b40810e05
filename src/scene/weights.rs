//! Planner weights and field parameters: every λ, margin and falloff in one table,
//! [`WEIGHTS`] (paper Eq. metric/potential, appendix "Planning"). The file format
//! (serde), `--set NAME=VALUE`, validation, the editor's sliders and the documented
//! table ([`markdown_table`]) are all read from it.
//!
//! Changing any λ re-uses the world's distance transforms; changing `resolution`
//! rebuilds the world.

use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::invalid::InvalidValue;

/// All tunable planner parameters (described by [`WEIGHTS`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    pub lambda_goal: f32,
    pub lambda_safe: f32,
    pub lambda_eff: f32,
    pub lambda_up: f32,
    pub lambda_dyn: f32,
    pub lambda_anchor: f32,
    /// Cost per metre the body spends in space the camera does not see beyond its
    /// thickness prior (`world::unseen`).
    pub lambda_unseen: f32,
    pub m_obs: f32,
    pub sigma_obs: f32,
    pub m_haz: f32,
    pub sigma_haz: f32,
    pub goal_radius: f32,
    /// How close the path passes each via-point, metres.
    pub via_radius: f32,
    /// Largest tilt of an object that carries liquid, degrees (the upright constraint).
    pub max_tilt: f32,
    pub resolution: u32,
    /// The seed search's suboptimality bound ε (1 = optimal A*).
    pub seed_epsilon: f32,
    /// The largest violation probability the `robust` variant accepts.
    pub risk_max: f32,
}

/// How a parameter is stored and written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WeightKind {
    Real,
    /// A whole number (written without a fraction).
    Count,
}

/// One parameter: its name (in files and `--set`), symbol, unit, meaning, default, the
/// values the planner accepts and the editor's slider range.
#[derive(Clone, Copy, Debug)]
pub struct WeightSpec {
    pub name: &'static str,
    pub symbol: &'static str,
    pub unit: &'static str,
    pub doc: &'static str,
    pub default: f32,
    /// Accepted values: `min ..= max` (`min` excluded when `min_open`).
    pub min: f32,
    pub min_open: bool,
    pub max: f32,
    /// What a value below `min` is told.
    pub below: &'static str,
    pub slider: (f32, f32),
    pub kind: WeightKind,
    get: fn(&Weights) -> f32,
    put: fn(&mut Weights, f32),
}

impl WeightSpec {
    /// The parameter's value in `w`.
    pub fn get(&self, w: &Weights) -> f32 {
        (self.get)(w)
    }

    /// Whether `value` is accepted, and why not.
    pub fn check(&self, value: f32) -> Result<(), WeightError> {
        let invalid = |why| WeightError::Invalid {
            name: self.name.to_string(),
            value: value.to_string(),
            why,
        };
        if !value.is_finite() {
            return Err(invalid("must be finite"));
        }
        if value < self.min || (self.min_open && value <= self.min) {
            return Err(invalid(self.below));
        }
        if value > self.max {
            return Err(WeightError::TooLarge {
                name: self.name.to_string(),
                value,
                max: self.max,
            });
        }
        Ok(())
    }

    /// The label of the editor's slider: the symbol where there is one.
    /// Whether this is one of the energy's λ weights (goal, safety, efficiency, upright,
    /// dynamics, anchor), the ones a person moves most.
    pub fn is_lambda(&self) -> bool {
        self.symbol.starts_with("λ_")
    }

    pub fn label(&self) -> &'static str {
        if self.symbol.is_empty() {
            self.name
        } else {
            self.symbol
        }
    }
}

const NON_NEGATIVE: &str = "must be non-negative";

macro_rules! real {
    ($name:literal, $field:ident, $symbol:literal, $unit:literal, $default:literal,
     $min:literal $(open $open:tt)?, $max:literal, $below:expr, $slider:expr, $doc:literal) => {
        WeightSpec {
            name: $name,
            symbol: $symbol,
            unit: $unit,
            doc: $doc,
            default: $default,
            min: $min,
            min_open: false $(|| $open)?,
            max: $max,
            below: $below,
            slider: $slider,
            kind: WeightKind::Real,
            get: |w| w.$field,
            put: |w, v| w.$field = v,
        }
    };
}

/// Every parameter, in display order: the single description of [`Weights`].
pub const WEIGHTS: [WeightSpec; 17] = [
    real!(
        "goal",
        lambda_goal,
        "λ_goal",
        "1/m²",
        4.0,
        0.0,
        1.0e4,
        NON_NEGATIVE,
        (0.0, 20.0),
        "goal basin depth in V"
    ),
    real!(
        "safe",
        lambda_safe,
        "λ_safe",
        "–",
        3.0,
        0.0,
        1.0e3,
        NON_NEGATIVE,
        (0.0, 20.0),
        "safety stretch of G and hill in V"
    ),
    real!(
        "eff",
        lambda_eff,
        "λ_eff",
        "1/m²",
        40.0,
        0.0,
        1.0e5,
        NON_NEGATIVE,
        (0.0, 200.0),
        "penalty on lift above the start"
    ),
    real!(
        "up",
        lambda_up,
        "λ_up",
        "1/m²",
        200.0,
        0.0,
        1.0e5,
        NON_NEGATIVE,
        (0.0, 1000.0),
        "extra metric stretch along up when lifted"
    ),
    real!(
        "dyn",
        lambda_dyn,
        "λ_dyn",
        "–",
        40.0,
        0.0,
        1.0e4,
        NON_NEGATIVE,
        (0.0, 200.0),
        "smoothness (E_dyn) in refinement"
    ),
    real!(
        "anchor",
        lambda_anchor,
        "λ_anchor",
        "1/m²",
        0.5,
        0.0,
        1.0e4,
        NON_NEGATIVE,
        (0.0, 20.0),
        "pull towards the seed (or source track)"
    ),
    real!(
        "unseen",
        lambda_unseen,
        "λ_unseen",
        "–",
        1.0,
        0.0,
        1.0e3,
        NON_NEGATIVE,
        (0.0, 10.0),
        "cost in V of space the camera does not see (beyond the thickness prior)"
    ),
    real!(
        "m_obs",
        m_obs,
        "m_obs",
        "m",
        0.01,
        -1.0,
        1.0,
        "must be at least -1 m",
        (-0.02, 0.1),
        "obstacle safety margin"
    ),
    real!("sigma_obs", sigma_obs, "σ_obs", "m", 0.03, 0.0 open true, 10.0,
        "a falloff must be positive", (0.002, 0.1), "obstacle falloff"),
    real!(
        "m_haz",
        m_haz,
        "m_haz",
        "m",
        0.08,
        -1.0,
        1.0,
        "must be at least -1 m",
        (0.0, 0.3),
        "hazard safety margin"
    ),
    real!("sigma_haz", sigma_haz, "σ_haz", "m", 0.03, 0.0 open true, 10.0,
        "a falloff must be positive", (0.005, 0.15), "hazard falloff"),
    real!(
        "goal_radius",
        goal_radius,
        "r_goal",
        "m",
        0.02,
        0.0,
        10.0,
        NON_NEGATIVE,
        (0.005, 0.1),
        "radius of the goal set G(g)"
    ),
    real!("via_radius", via_radius, "r_via", "m", 0.01, 0.0 open true, 1.0,
        "a radius must be positive", (0.002, 0.05),
        "how close the path passes each via-point"),
    real!(
        "max_tilt",
        max_tilt,
        "θ_tilt",
        "°",
        10.0,
        0.0,
        180.0,
        NON_NEGATIVE,
        (0.0, 90.0),
        "largest tilt of an object that carries liquid (upright constraint)"
    ),
    WeightSpec {
        name: "resolution",
        symbol: "",
        unit: "voxels",
        doc: "voxels along the longest workspace side",
        default: 96.0,
        min: 8.0,
        min_open: false,
        max: 512.0,
        below: "resolution must be within 8..=512",
        slider: (32.0, 192.0),
        kind: WeightKind::Count,
        get: |w| w.resolution as f32,
        put: |w, v| w.resolution = v.round() as u32,
    },
    real!(
        "seed_epsilon",
        seed_epsilon,
        "ε",
        "–",
        2.0,
        1.0,
        10.0,
        "the seed bound ε must be at least 1 (1 = optimal)",
        (1.0, 3.0),
        "seed search bound: cost ≤ ε × optimal (1 = optimal)"
    ),
    real!(
        "risk_max",
        risk_max,
        "ε_risk",
        "–",
        0.1,
        0.0,
        1.0,
        NON_NEGATIVE,
        (0.0, 0.5),
        "the largest P(violation) the robust variant accepts"
    ),
];

/// The parameter called `name`.
pub fn spec(name: &str) -> Option<&'static WeightSpec> {
    WEIGHTS.iter().find(|s| s.name == name)
}

/// The documented table of the parameters (name, symbol, default, unit, accepted
/// values, meaning), as `optiworld weights` prints it and the docs hold it.
pub fn markdown_table() -> String {
    let mut out = String::from(
        "| name | symbol | default | unit | accepted | meaning |\n|---|---|---|---|---|---|\n",
    );
    for s in &WEIGHTS {
        let open = if s.min_open { "(" } else { "[" };
        out += &format!(
            "| `{}` | {} | {} | {} | {open}{}, {}] | {} |\n",
            s.name,
            if s.symbol.is_empty() { "–" } else { s.symbol },
            s.default,
            s.unit,
            s.min,
            s.max,
            s.doc
        );
    }
    out
}

impl Default for Weights {
    fn default() -> Self {
        let mut w = Weights {
            lambda_goal: 0.0,
            lambda_safe: 0.0,
            lambda_eff: 0.0,
            lambda_up: 0.0,
            lambda_dyn: 0.0,
            lambda_anchor: 0.0,
            lambda_unseen: 0.0,
            m_obs: 0.0,
            sigma_obs: 0.0,
            m_haz: 0.0,
            sigma_haz: 0.0,
            goal_radius: 0.0,
            via_radius: 0.0,
            max_tilt: 0.0,
            resolution: 0,
            seed_epsilon: 0.0,
            risk_max: 0.0,
        };
        for s in &WEIGHTS {
            (s.put)(&mut w, s.default);
        }
        w
    }
}

/// Why `--set NAME=VALUE` (or a file's weight) was refused.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum WeightError {
    /// The name is not one of [`WEIGHTS`].
    #[error("unknown weight {0:?}; known: {names}", names = WEIGHTS.map(|s| s.name).join(", "))]
    Unknown(String),
    /// The value is not a number, or below its range.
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
    /// Reads a parameter by name.
    pub fn get(&self, name: &str) -> Option<f32> {
        spec(name).map(|s| s.get(self))
    }

    /// Sets a parameter by name, checking it against its range.
    pub fn set(&mut self, name: &str, value: f32) -> Result<(), WeightError> {
        let s = spec(name).ok_or_else(|| WeightError::Unknown(name.to_string()))?;
        s.check(value)?;
        (s.put)(self, value);
        Ok(())
    }

    /// Checks every parameter against its range: what a file may hold. Says which
    /// value is wrong and why.
    pub fn validate(&self) -> Result<(), WeightError> {
        WEIGHTS.iter().try_for_each(|s| s.check(s.get(self)))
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
        // A count is a whole number, as in the annotation file (which refuses 96.5).
        if spec(name).is_some_and(|s| matches!(s.kind, WeightKind::Count))
            && parsed.is_finite()
            && parsed.fract() != 0.0
        {
            return Err(WeightError::Invalid {
                name: name.to_string(),
                value: value.trim().to_string(),
                why: "must be a whole number",
            });
        }
        self.set(name, parsed)
    }
}

/// Written as a map in [`WEIGHTS`] order, counts as integers.
impl Serialize for Weights {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(WEIGHTS.len()))?;
        for s in &WEIGHTS {
            match s.kind {
                WeightKind::Real => map.serialize_entry(s.name, &s.get(self))?,
                WeightKind::Count => map.serialize_entry(s.name, &(s.get(self) as u32))?,
            }
        }
        map.end()
    }
}

/// Read from a map of names to numbers; a missing name keeps its default, an unknown
/// one is left alone (files of newer versions open), a count must be a whole number.
/// Ranges are checked by [`Weights::validate`], where the annotation is checked.
impl<'de> Deserialize<'de> for Weights {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct WeightsVisitor;
        impl<'de> Visitor<'de> for WeightsVisitor {
            type Value = Weights;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a map of weight names to numbers")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Weights, A::Error> {
                let mut w = Weights::default();
                while let Some(name) = map.next_key::<String>()? {
                    let Some(s) = spec(&name) else {
                        map.next_value::<serde::de::IgnoredAny>()?;
                        continue;
                    };
                    let v = match s.kind {
                        WeightKind::Real => map.next_value::<f32>()?,
                        WeightKind::Count => map.next_value::<u32>()? as f32,
                    };
                    (s.put)(&mut w, v);
                }
                Ok(w)
            }
        }
        deserializer.deserialize_map(WeightsVisitor)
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
    pub fn parse(s: &str) -> Result<WeightSweep, InvalidValue> {
        let bad = |must: &str| InvalidValue::new(format!("sweep {s:?}"), must);
        let (name, range) = s
            .split_once('=')
            .ok_or_else(|| bad("expected NAME=A:B:N"))?;
        let p: Vec<&str> = range.split(':').collect();
        let numbers = || bad("expected NAME=A:B:N with numbers");
        if p.len() != 3 {
            return Err(numbers());
        }
        let a: f32 = p[0].trim().parse().map_err(|_| numbers())?;
        let b: f32 = p[1].trim().parse().map_err(|_| numbers())?;
        let n: usize = p[2].trim().parse().map_err(|_| numbers())?;
        if !(a.is_finite() && b.is_finite()) || n == 0 || n > 10_000 {
            return Err(bad("A, B finite and 1 ≤ N ≤ 10000"));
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
        let e = w.set("goal", 2.0e4).expect_err("above the bound");
        assert_eq!(w.set("goal", 2.0e4), Err(e.clone()));
        w.lambda_goal = 2.0e4;
        let e = w.validate().expect_err("above the bound");
        assert_eq!(
            e.to_string(),
            "invalid value 20000 for goal: above its largest allowed value, 10000"
        );
    }

    #[test]
    fn set_get_by_name() {
        let mut w = Weights::default();
        for s in &WEIGHTS {
            let v = w.get(s.name).expect("known");
            assert_eq!(v, s.default, "{}", s.name);
            w.set(s.name, v).expect("settable");
            assert!(
                s.check(s.slider.0).is_ok() && s.check(s.slider.1).is_ok(),
                "{}",
                s.name
            );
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

    #[test]
    fn the_file_format_keeps_its_names_order_and_integer_resolution() {
        let text = serde_json::to_string(&Weights::default()).expect("json");
        assert_eq!(
            text,
            "{\"goal\":4.0,\"safe\":3.0,\"eff\":40.0,\"up\":200.0,\"dyn\":40.0,\"anchor\":0.5,\
             \"unseen\":1.0,\"m_obs\":0.01,\"sigma_obs\":0.03,\"m_haz\":0.08,\"sigma_haz\":0.03,\
             \"goal_radius\":0.02,\"via_radius\":0.01,\"max_tilt\":10.0,\"resolution\":96,\
             \"seed_epsilon\":2.0,\"risk_max\":0.1}"
        );
        let w: Weights = serde_json::from_str(r#"{"safe": 1.5, "resolution": 64, "later": [1]}"#)
            .expect("partial map");
        assert_eq!((w.lambda_safe, w.resolution, w.lambda_goal), (1.5, 64, 4.0));
        assert!(serde_json::from_str::<Weights>(r#"{"resolution": 64.5}"#).is_err());
        assert!(
            markdown_table()
                .contains("| `sigma_obs` | σ_obs | 0.03 | m | (0, 10] | obstacle falloff |")
        );
    }
}
