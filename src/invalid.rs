//! A value the product does not accept, from a file, a setting or a script: which value,
//! and what it must be (the message says how to fix it).

/// A value out of what it may be: `what` names it ("weights.safe", "step 3", "frames"),
/// `must` says what it must be or why it is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{what}: {must}")]
pub struct InvalidValue {
    pub what: String,
    pub must: String,
}

impl InvalidValue {
    pub fn new(what: impl Into<String>, must: impl Into<String>) -> Self {
        Self {
            what: what.into(),
            must: must.into(),
        }
    }

    /// The same refusal for a value inside `outer` ("weights" + "safe" → "weights.safe";
    /// a leading index or name is kept as it is).
    pub fn inside(self, outer: &str) -> Self {
        Self {
            what: format!("{outer}: {}", self.what),
            must: self.must,
        }
    }
}
