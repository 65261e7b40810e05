//! Undo/redo over whole snapshots: every edit pushes the state before it. The
//! annotation is small (ids, goals, strokes of pixel indices) and the editor's label map
//! is shared behind an `Arc`, so snapshots are simpler and safer than inverse operations.

use crate::scene::Annotation;

/// A bounded undo/redo history of snapshots (annotations by default).
#[derive(Clone, Debug)]
pub struct History<T = Annotation> {
    undo: Vec<(String, T)>,
    redo: Vec<(String, T)>,
    limit: usize,
}

impl<T> Default for History<T> {
    fn default() -> Self {
        Self::new(200)
    }
}

impl<T> History<T> {
    /// A history keeping at most `limit` undo steps.
    pub fn new(limit: usize) -> Self {
        Self {
            undo: Vec::new(),
            redo: Vec::new(),
            limit: limit.max(1),
        }
    }

    /// Records an edit named `what` that changes `current` into `next`; returns `next`.
    /// Does nothing when they are equal.
    pub fn apply(&mut self, what: &str, current: &mut T, next: T) -> bool
    where
        T: PartialEq,
    {
        if *current == next {
            return false;
        }
        let before = std::mem::replace(current, next);
        self.undo.push((what.to_string(), before));
        if self.undo.len() > self.limit {
            self.undo.remove(0);
        }
        self.redo.clear();
        true
    }

    /// Undoes the last edit; returns its name.
    pub fn undo(&mut self, current: &mut T) -> Option<String> {
        let (what, before) = self.undo.pop()?;
        let after = std::mem::replace(current, before);
        self.redo.push((what.clone(), after));
        Some(what)
    }

    /// Redoes the last undone edit; returns its name.
    pub fn redo(&mut self, current: &mut T) -> Option<String> {
        let (what, after) = self.redo.pop()?;
        let before = std::mem::replace(current, after);
        self.undo.push((what.clone(), before));
        Some(what)
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// Forgets everything (after loading another scene).
    pub fn clear(&mut self) {
        self.undo.clear();
        self.redo.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undo_redo_round_trip() {
        let mut h: History = History::new(10);
        let mut a = Annotation::default();
        let mut b = a.clone();
        b.object = Some(2);
        assert!(h.apply("select", &mut a, b.clone()));
        let mut c = a.clone();
        c.instruction = "move".into();
        h.apply("text", &mut a, c.clone());
        assert_eq!(a, c);
        assert_eq!(h.undo(&mut a).as_deref(), Some("text"));
        assert_eq!(a, b);
        assert_eq!(h.undo(&mut a).as_deref(), Some("select"));
        assert_eq!(a, Annotation::default());
        assert!(h.undo(&mut a).is_none());
        assert_eq!(h.redo(&mut a).as_deref(), Some("select"));
        assert_eq!(a, b);
        // A new edit drops the redo branch.
        let mut d = a.clone();
        d.object = Some(5);
        h.apply("select", &mut a, d);
        assert!(!h.can_redo());
        // No-op edits are not recorded.
        let same = a.clone();
        assert!(!h.apply("nothing", &mut a, same));
    }

    #[test]
    fn limit_is_kept() {
        let mut h: History = History::new(3);
        let mut a = Annotation::default();
        for i in 0..10 {
            let mut n = a.clone();
            n.object = Some(i);
            h.apply("e", &mut a, n);
        }
        let mut undone = 0;
        while h.undo(&mut a).is_some() {
            undone += 1;
        }
        assert_eq!(undone, 3);
    }
}
