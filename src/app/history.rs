//! Undo and redo of material and scheme edits (Ctrl+Z, Ctrl+Shift+Z): a list of the
//! materials and ambient as they were after each finished edit. A drag of a slider or color
//! picker is one edit: the state is committed only once no pointer button is held.

use penumbra_core::scene::Material;

/// What an undo step restores.
pub type Looks = (Vec<Material>, f32);

/// The edit history of one scene.
#[derive(Default, Debug)]
pub struct History {
    committed: Option<Looks>,
    undo: Vec<Looks>,
    redo: Vec<Looks>,
}

/// Most steps kept.
const MAX_STEPS: usize = 200;

impl History {
    /// Forgets everything (a new scene).
    pub fn clear(&mut self) {
        *self = History::default();
    }

    /// Whether the committed state differs from `current` (no state yet counts as the same).
    fn differs(&self, (materials, ambient): (&[Material], f32)) -> bool {
        self.committed
            .as_ref()
            .is_some_and(|c| c.0 != materials || c.1 != ambient)
    }

    /// Looks at the current state each frame (copied only when it is committed); `settled`:
    /// no edit is in progress (no pointer button held, no text being typed).
    pub fn observe(&mut self, current: (&[Material], f32), settled: bool) {
        if self.committed.is_none() || (settled && self.differs(current)) {
            self.commit(current);
        }
    }

    fn commit(&mut self, (materials, ambient): (&[Material], f32)) {
        if let Some(c) = self.committed.replace((materials.to_vec(), ambient)) {
            self.undo.push(c);
            if self.undo.len() > MAX_STEPS {
                self.undo.remove(0);
            }
        }
        self.redo.clear();
    }

    /// The state to go back to, if any (an edit in progress counts as finished).
    pub fn undo(&mut self, current: (&[Material], f32)) -> Option<Looks> {
        if self.differs(current) {
            self.commit(current);
        }
        let prev = self.undo.pop()?;
        if let Some(c) = self.committed.replace(prev.clone()) {
            self.redo.push(c);
        }
        Some(prev)
    }

    /// The state an undo left, if any.
    pub fn redo(&mut self, current: (&[Material], f32)) -> Option<Looks> {
        if self.differs(current) {
            return None; // a new edit since the undo: nothing to redo
        }
        let next = self.redo.pop()?;
        if let Some(c) = self.committed.replace(next.clone()) {
            self.undo.push(c);
        }
        Some(next)
    }

    /// Whether there is something to undo, resp. redo.
    pub fn can(&self) -> (bool, bool) {
        (!self.undo.is_empty(), !self.redo.is_empty())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn view(l: &Looks) -> (&[Material], f32) {
        (&l.0, l.1)
    }

    fn looks(a: f32) -> Looks {
        (
            vec![Material {
                name: "m".into(),
                albedo: Vec3::splat(a),
                ks: 0.0,
            }],
            0.1,
        )
    }

    #[test]
    fn a_drag_is_one_step_and_undo_redo_walk_the_steps() {
        let mut h = History::default();
        h.observe(view(&looks(0.1)), true);
        // A drag through many values, committed when released.
        for k in 0..10 {
            h.observe(view(&looks(0.2 + k as f32 * 0.01)), false);
        }
        h.observe(view(&looks(0.3)), true);
        h.observe(view(&looks(0.5)), true);
        assert_eq!(h.undo(view(&looks(0.5))), Some(looks(0.3)));
        assert_eq!(h.undo(view(&looks(0.3))), Some(looks(0.1)));
        assert_eq!(h.undo(view(&looks(0.1))), None);
        assert_eq!(h.redo(view(&looks(0.1))), Some(looks(0.3)));
        assert_eq!(h.redo(view(&looks(0.3))), Some(looks(0.5)));
        assert_eq!(h.redo(view(&looks(0.5))), None);
        // A new edit after an undo drops the redo list.
        assert_eq!(h.undo(view(&looks(0.5))), Some(looks(0.3)));
        h.observe(view(&looks(0.9)), true);
        assert_eq!(h.redo(view(&looks(0.9))), None);
        assert_eq!(h.undo(view(&looks(0.9))), Some(looks(0.3)));
        // An edit still in progress is undone as a whole.
        let mut h = History::default();
        h.observe(view(&looks(0.1)), true);
        h.observe(view(&looks(0.7)), false);
        assert_eq!(h.undo(view(&looks(0.7))), Some(looks(0.1)));
        assert_eq!(h.redo(view(&looks(0.1))), Some(looks(0.7)));
    }
}
