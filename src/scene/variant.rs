//! The planner variants of the paper's ablation (Table 4).

use serde::{Deserialize, Serialize};

use super::weights::Weights;

/// Which planner runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// The full method.
    #[default]
    Full,
    /// w/o manifold: G = I; safety and efficiency stay as separate potential terms.
    Euclidean,
    /// w/o safety: λ_safe = 0.
    NoSafety,
    /// w/o efficiency: λ_eff = λ_up = 0.
    NoEfficiency,
    /// w/o smoothness: λ_dyn = 0.
    NoSmoothness,
    /// w/o VLM: no semantic hazards (geometry and segmentation only).
    NoSemantics,
    /// The full method, chance-constrained: where the plan's violation probability over
    /// the perception model's sampled worlds (`plan::risk`) is above `risk_max`, it plans
    /// again with wider safety margins and keeps the plan that violates least.
    Robust,
}

impl Variant {
    /// Every variant, in table order.
    pub const ALL: [Variant; 7] = [
        Variant::Full,
        Variant::Euclidean,
        Variant::NoSafety,
        Variant::NoEfficiency,
        Variant::NoSmoothness,
        Variant::NoSemantics,
        Variant::Robust,
    ];

    /// The kebab-case name used on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Variant::Full => "full",
            Variant::Euclidean => "euclidean",
            Variant::NoSafety => "no-safety",
            Variant::NoEfficiency => "no-efficiency",
            Variant::NoSmoothness => "no-smoothness",
            Variant::NoSemantics => "no-semantics",
            Variant::Robust => "robust",
        }
    }

    /// Parses [`Variant::as_str`] names.
    pub fn parse(s: &str) -> Option<Variant> {
        Variant::ALL.into_iter().find(|v| v.as_str() == s)
    }

    /// The weights this variant actually uses.
    pub fn apply(self, w: &Weights) -> Weights {
        let mut w = *w;
        match self {
            Variant::NoSafety => w.lambda_safe = 0.0,
            Variant::NoEfficiency => {
                w.lambda_eff = 0.0;
                w.lambda_up = 0.0;
            }
            Variant::NoSmoothness => w.lambda_dyn = 0.0,
            Variant::Full | Variant::Euclidean | Variant::NoSemantics | Variant::Robust => {}
        }
        w
    }

    /// Whether G carries the fields (false for `euclidean`).
    pub fn uses_manifold(self) -> bool {
        self != Variant::Euclidean
    }

    /// Whether semantic hazards are used (false for `no-semantics`).
    pub fn uses_semantics(self) -> bool {
        self != Variant::NoSemantics
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
