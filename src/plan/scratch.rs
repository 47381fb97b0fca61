//! Per-leaf working buffers kept between plans on the same thread. A plan needs a few arrays
//! the size of the scene (the A* search state, the memoised per-leaf rate and visibility: 24
//! bytes a leaf, 96 MB on a 4 M-leaf city). Allocating them per plan made every plan fault in
//! and zero that memory, and giving it back (`munmap`/`madvise`) took the process's memory-map
//! lock, which stalled page faults on the engine's threads for hundreds of microseconds
//! (measured with `dragonpath bench`). A planner's worker keeps its buffers instead; the memory
//! stays with the thread until it ends.

use std::cell::RefCell;

/// Buffers of one kind kept per thread: a plan uses two `f32` arrays and one search space.
const KEEP: usize = 2;

thread_local! {
    static F32: RefCell<Vec<Vec<f32>>> = const { RefCell::new(Vec::new()) };
    static NODES: RefCell<Vec<(Vec<super::astar::Node>, u32)>> = const { RefCell::new(Vec::new()) };
}

/// An `f32` array of `n` values, all `fill`, reusing a buffer this thread gave back.
pub(crate) fn take_f32(n: usize, fill: f32) -> Vec<f32> {
    let mut v = F32
        .try_with(|p| p.borrow_mut().pop())
        .ok()
        .flatten()
        .unwrap_or_default();
    v.clear();
    v.resize(n, fill);
    v
}

/// Gives an array back for the next plan on this thread.
pub(crate) fn give_f32(v: Vec<f32>) {
    let _ = F32.try_with(|p| {
        let mut p = p.borrow_mut();
        if p.len() < KEEP {
            p.push(v);
        }
    });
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
    fn a_reused_buffer_is_refilled_to_the_new_size() {
        let mut a = take_f32(10, 1.0);
        a[3] = 7.0;
        give_f32(a);
        let b = take_f32(20, f32::NAN);
        assert_eq!(b.len(), 20);
        assert!(b.iter().all(|x| x.is_nan()));
        give_f32(b);
        let c = take_f32(5, 0.0);
        assert_eq!(c, vec![0.0; 5]);
    }
}
