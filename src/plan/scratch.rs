//! Per-leaf working buffers kept between plans on the same thread. A plan needs a few arrays
//! the size of the scene (the A* search state, the memoised per-leaf rate and visibility: 24
//! bytes a leaf, 96 MB on a 4 M-leaf city). Allocating them per plan made every plan fault in
//! and zero that memory, and giving it back (`munmap`/`madvise`) took the process's memory-map
//! lock, which stalled page faults on the engine's threads for hundreds of microseconds
//! (measured with `dragonpath bench`). A planner's worker keeps its buffers instead; the memory
//! stays with the thread until it ends.

use std::cell::RefCell;

/// Buffers of one kind kept per thread: a plan uses two memos and one search space.
const KEEP: usize = 2;

thread_local! {
    static MEMOS: RefCell<Vec<(Vec<f32>, Vec<u32>)>> = const { RefCell::new(Vec::new()) };
    static NODES: RefCell<Vec<(Vec<super::astar::Node>, u32)>> = const { RefCell::new(Vec::new()) };
}

/// A per-leaf memo of `f32` values, NaN until set, that remembers which entries it set (up
/// to an eighth of them): the next plan on this thread gets it back cleared at the cost of
/// those entries, not of the scene (filling two arrays of a 4 M-leaf city took 1.4 ms a plan,
/// measured).
#[derive(Clone, Debug, Default)]
pub(crate) struct Memo {
    values: Vec<f32>,
    set: Vec<u32>,
}

impl Memo {
    /// `n` entries, all unknown, reusing a memo this thread gave back.
    pub(crate) fn new(n: usize) -> Memo {
        let (values, set) = MEMOS
            .try_with(|p| p.borrow_mut().pop())
            .ok()
            .flatten()
            .unwrap_or_default();
        let mut m = Memo { values, set };
        // Clearing entry by entry pays while few were set; a fill is faster past an eighth.
        if m.values.len() == n && m.set.len() <= n / 8 {
            for &i in &m.set {
                m.values[i as usize] = f32::NAN;
            }
        } else {
            m.values.clear();
            m.values.resize(n, f32::NAN);
        }
        m.set.clear();
        m
    }

    /// The first entry (for prefetch hints).
    #[inline]
    pub(crate) fn as_ptr(&self) -> *const f32 {
        self.values.as_ptr()
    }

    /// Entry `i`: NaN if not set.
    #[inline]
    pub(crate) fn get(&self, i: usize) -> f32 {
        self.values[i]
    }

    /// Sets entry `i` to `v` (a NaN `v` leaves it unknown).
    #[inline]
    pub(crate) fn set(&mut self, i: usize, v: f32) {
        // Past an eighth the next plan fills the whole memo: no need to know which.
        if self.values[i].is_nan() && !v.is_nan() && self.set.len() <= self.values.len() / 8 {
            self.set.push(i as u32);
        }
        self.values[i] = v;
    }
}

impl Drop for Memo {
    fn drop(&mut self) {
        if self.values.is_empty() {
            return;
        }
        let m = (
            std::mem::take(&mut self.values),
            std::mem::take(&mut self.set),
        );
        let _ = MEMOS.try_with(|p| {
            let mut p = p.borrow_mut();
            if p.len() < KEEP {
                p.push(m);
            }
        });
    }
}

/// A search-state array of at least `n` nodes and the search number it was last used with
/// (nodes stamped with older numbers read as unvisited), reusing one this thread gave back.
pub(crate) fn take_nodes(n: usize) -> (Vec<super::astar::Node>, u32) {
    let (mut v, now) = NODES
        .try_with(|p| p.borrow_mut().pop())
        .ok()
        .flatten()
        .unwrap_or_default();
    if v.len() < n {
        v.resize(n, Default::default());
    }
    (v, now)
}

/// Gives a search-state array back with its last search number.
pub(crate) fn give_nodes(v: Vec<super::astar::Node>, now: u32) {
    let _ = NODES.try_with(|p| {
        let mut p = p.borrow_mut();
        if p.len() < KEEP {
            p.push((v, now));
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reused_memo_comes_back_all_unknown_at_any_size() {
        let mut a = Memo::new(64);
        a.set(3, 7.0);
        a.set(3, 8.0);
        a.set(5, f32::NAN);
        assert_eq!(a.get(3), 8.0);
        drop(a);
        // Same size: cleared entry by entry.
        let mut b = Memo::new(64);
        assert!((0..64).all(|i| b.get(i).is_nan()));
        // More than an eighth set: cleared by a fill.
        for i in 0..20 {
            b.set(i, i as f32);
        }
        drop(b);
        let c = Memo::new(64);
        assert!((0..64).all(|i| c.get(i).is_nan()));
        drop(c);
        // Another size.
        let d = Memo::new(100);
        assert!((0..100).all(|i| d.get(i).is_nan()));
        let e = Memo::new(5);
        assert!((0..5).all(|i| e.get(i).is_nan()));
    }
}
