//! The splice of a live update: the leaves of the aligned nodes a change touches are rebuilt
//! and put in place of the old ones (a Morton-ordered octree stores any aligned node's leaves
//! as one contiguous run), adjacency is redone only where it can have changed, and the flags
//! and the prior are recomputed where they depend on the change. The result equals a full
//! bake of the same geometry leaf for leaf (tested in `super::tests`).

use crate::bake::leaves::{LeafLimits, emit_leaves, leaf_neighbours, surface_of};
use crate::bake::{merge_cells, prior};
use crate::scene::morton;
use crate::scene::octree::{LeafId, Octree, flags};
use crate::scene::{LabelId, Scene};
use glam::Vec3;
use std::ops::Range;

/// An inclusive box of finest cells: (min, max) cell coordinates.
pub(super) type CellBox = ([u32; 3], [u32; 3]);

/// Sorted Morton codes, 4 bytes each while they fit (roots up to 1,024 cells per side), else 8.
#[derive(Clone, Debug)]
enum Codes {
    Narrow(Vec<u32>),
    Wide(Vec<u64>),
}

impl Codes {
    fn len(&self) -> usize {
        match self {
            Codes::Narrow(v) => v.len(),
            Codes::Wide(v) => v.len(),
        }
    }
    /// Index of the first code ≥ `code`.
    fn lower_bound(&self, code: u64) -> usize {
        match self {
            Codes::Narrow(v) => v.partition_point(|&c| u64::from(c) < code),
            Codes::Wide(v) => v.partition_point(|&c| c < code),
        }
    }
    fn get(&self, i: usize) -> u64 {
        match self {
            Codes::Narrow(v) => u64::from(v[i]),
            Codes::Wide(v) => v[i],
        }
    }
}

/// Solid cells of one chunk: sorted Morton codes of finest cells with their merged labels
/// (one label for the chunk when all agree, as for most spatial-mapping surfaces), and their
/// bounding box in cells (inclusive).
#[derive(Clone, Debug)]
pub(super) struct ChunkCells {
    codes: Codes,
    /// One label per cell, or a single one for all.
    labels: Vec<LabelId>,
    pub bounds: Option<CellBox>,
}

impl ChunkCells {
    pub fn new(codes: Vec<u64>, mut labels: Vec<LabelId>) -> ChunkCells {
        let mut bounds: Option<CellBox> = None;
        for &c in &codes {
            let m = morton::decode(c);
            bounds = Some(match bounds {
                None => (m, m),
                Some((lo, hi)) => (
                    [lo[0].min(m[0]), lo[1].min(m[1]), lo[2].min(m[2])],
                    [hi[0].max(m[0]), hi[1].max(m[1]), hi[2].max(m[2])],
                ),
            });
        }
        if labels.windows(2).all(|w| w[0] == w[1]) {
            labels.truncate(1);
        }
        let codes = if codes.last().is_none_or(|&c| c <= u64::from(u32::MAX)) {
            Codes::Narrow(codes.into_iter().map(|c| c as u32).collect())
        } else {
            Codes::Wide(codes)
        };
        ChunkCells {
            codes,
            labels,
            bounds,
        }
    }

    /// Bytes held for the cells.
    pub fn bytes(&self) -> usize {
        let per = match self.codes {
            Codes::Narrow(_) => 4,
            Codes::Wide(_) => 8,
        };
        self.codes.len() * per + self.labels.len()
    }

    /// All cells with their labels, in code order.
    fn all(&self) -> impl Iterator<Item = (u64, LabelId)> + '_ {
        (0..self.codes.len()).map(move |i| (self.codes.get(i), self.label(i)))
    }

    fn label(&self, i: usize) -> LabelId {
        if self.labels.len() == 1 {
            self.labels[0]
        } else {
            self.labels[i]
        }
    }

    /// The cells inside the node `code .. code + span`, with their labels.
    fn in_node(&self, code: u64, span: u64) -> impl Iterator<Item = (u64, LabelId)> + '_ {
        let a = self.codes.lower_bound(code);
        let b = self.codes.lower_bound(code + span);
        (a..b).map(move |i| (self.codes.get(i), self.label(i)))
    }
}

/// The cells whose contribution a chunk's update changes: in one of `old` and `new` but not
/// the other, or in both with another label (sorted codes), and their bounding box.
pub(super) fn changed_cells(
    old: Option<&ChunkCells>,
    new: Option<&ChunkCells>,
) -> (Vec<u64>, Option<CellBox>) {
    let mut a = old.into_iter().flat_map(|c| c.all()).peekable();
    let mut b = new.into_iter().flat_map(|c| c.all()).peekable();
    let mut out = Vec::new();
    loop {
        match (a.peek().copied(), b.peek().copied()) {
            (None, None) => break,
            (Some(x), None) => {
                out.push(x.0);
                a.next();
            }
            (None, Some(y)) => {
                out.push(y.0);
                b.next();
            }
            (Some(x), Some(y)) => {
                if x.0 < y.0 {
                    out.push(x.0);
                    a.next();
                } else if y.0 < x.0 {
                    out.push(y.0);
                    b.next();
                } else {
                    if x.1 != y.1 {
                        out.push(x.0);
                    }
                    a.next();
                    b.next();
                }
            }
        }
    }
    let mut bounds = None;
    for &c in &out {
        let m = morton::decode(c);
        bounds = union(bounds, Some((m, m)));
    }
    (out, bounds)
}

/// Union of two inclusive cell boxes.
pub(super) fn union(a: Option<CellBox>, b: Option<CellBox>) -> Option<CellBox> {
    match (a, b) {
        (None, x) | (x, None) => x,
        (Some((al, ah)), Some((bl, bh))) => Some((
            [al[0].min(bl[0]), al[1].min(bl[1]), al[2].min(bl[2])],
            [ah[0].max(bh[0]), ah[1].max(bh[1]), ah[2].max(bh[2])],
        )),
    }
}

/// An aligned node: minimum Morton code and level.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Node {
    code: u64,
    level: u32,
}

impl Node {
    fn span(self) -> u64 {
        morton::span(self.level)
    }
    fn contains(self, code: u64) -> bool {
        code >= self.code && code < self.code + self.span()
    }
}

/// What a splice changed, for the callers' statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpliceStats {
    /// Aligned nodes rebuilt.
    pub nodes: usize,
    /// Leaves removed.
    pub removed: usize,
    /// Leaves inserted.
    pub inserted: usize,
    /// Leaves whose compatibility was recomputed.
    pub prior_leaves: usize,
    /// Wall time (milliseconds) of the splice's phases: choosing and rebuilding the nodes'
    /// leaves with the new leaf arrays, adjacency, flags (surface, clearance, open-to-sky), the
    /// prior.
    pub ms: SpliceTimes,
}

/// Wall time (milliseconds) of each phase of a splice.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpliceTimes {
    /// Choosing the nodes, emitting their leaves and building the new leaf arrays.
    pub leaves: f64,
    /// Neighbour lists: recomputed near the change, shifted copies elsewhere.
    pub adjacency: f64,
    /// Surface, clearance and open-to-sky flags.
    pub flags: f64,
    /// The prior's compatibility values (with the copy of the old ones).
    pub prior: f64,
}

/// Everything a splice needs to know of the world.
pub(super) struct Context<'a> {
    pub limits: &'a LeafLimits,
    pub prio: &'a [u8],
    /// Clearance radius in cells.
    pub clear_cells: f32,
    pub actions: &'a [String],
}

/// Level of the smallest node a splice rebuilds (4 finest cells per side): smaller nodes mean
/// fewer leaves rebuilt, more nodes to splice.
const UNIT_LEVEL: u32 = 2;

/// The nodes to rebuild for a change of the solid cells `changed` (sorted codes); `solid_in`
/// says whether a node holds a solid cell after the change. A node's leaves depend only on
/// the cells inside it once it is known to split, and a node splits iff it holds a solid cell
/// or is bigger than `max_leaf_level` below the ceiling (`emit_leaves`). So for each changed
/// cell, its node of `UNIT_LEVEL` is rebuilt, widened to the old leaf holding it if that is
/// bigger (a free leaf that may now split), and up through each ancestor that the change
/// turns into a leaf (its last solid cell went).
fn splice_nodes(
    o: &Octree,
    limits: &LeafLimits,
    changed: &[u64],
    solid_in: impl Fn(Node) -> bool,
) -> Vec<Node> {
    let l0 = UNIT_LEVEL.min(limits.max_leaf_level).min(o.depth);
    let unit_span = morton::span(l0);
    let mut nodes: Vec<Node> = Vec::new();
    let mut last = None;
    for &c in changed {
        let unit = c & !(unit_span - 1);
        if last == Some(unit) || nodes.last().is_some_and(|p| p.contains(unit)) {
            continue;
        }
        last = Some(unit);
        let mut n = Node {
            code: unit,
            level: l0,
        };
        let l = o.locate_code(n.code);
        if o.leaf_level(l) > n.level {
            n = Node {
                code: o.leaf_code(l),
                level: o.leaf_level(l),
            };
        }
        while n.level < o.depth && !solid_in(n) {
            let parent = Node {
                code: n.code & !(morton::span(n.level + 1) - 1),
                level: n.level + 1,
            };
            let may_be_leaf = parent.level <= limits.max_leaf_level
                || morton::decode(parent.code)[1] >= limits.ceiling_cell;
            if may_be_leaf && !solid_in(parent) {
                n = parent;
            } else {
                break;
            }
        }
        nodes.push(n);
    }
    // Sorted by code, bigger first on a tie; drop nodes inside an earlier one.
    nodes.sort_by(|a, b| a.code.cmp(&b.code).then(b.level.cmp(&a.level)));
    let mut out: Vec<Node> = Vec::with_capacity(nodes.len());
    for n in nodes {
        if out.last().is_none_or(|p| !p.contains(n.code)) {
            out.push(n);
        }
    }
    out
}

/// The old leaves of each node, as id ranges (nodes hold whole leaves by construction).
fn old_ranges(o: &Octree, nodes: &[Node]) -> Vec<Range<usize>> {
    nodes
        .iter()
        .map(|n| o.leaves_in_node(n.code, n.level))
        .collect()
}

/// The runs of old leaves between rebuilt nodes, each with the shift of its ids.
struct Gaps {
    old: Vec<Range<usize>>,
    shift: Vec<isize>,
    /// The end of each gap's new id range.
    new_ends: Vec<usize>,
}

impl Gaps {
    fn new(olds: &[Range<usize>], news: &[Range<usize>], n_old: usize) -> Gaps {
        let (mut old, mut shift) = (Vec::new(), Vec::new());
        let (mut at_old, mut at_new) = (0usize, 0usize);
        for (r, nr) in olds.iter().zip(news) {
            old.push(at_old..r.start);
            shift.push(at_new as isize - at_old as isize);
            at_new = nr.end;
            at_old = r.end;
        }
        old.push(at_old..n_old);
        shift.push(at_new as isize - at_old as isize);
        let new_ends = old
            .iter()
            .zip(&shift)
            .map(|(r, &s)| r.end.wrapping_add_signed(s))
            .collect();
        Gaps {
            old,
            shift,
            new_ends,
        }
    }

    /// The new id of old leaf `i`; `None` if it was rebuilt.
    fn new_of(&self, i: usize) -> Option<usize> {
        let g = self.old.partition_point(|r| r.end <= i);
        (g < self.old.len() && self.old[g].contains(&i))
            .then(|| i.wrapping_add_signed(self.shift[g]))
    }

    /// The old id of new leaf `j`; `None` if it is a rebuilt one.
    fn old_of(&self, j: usize) -> Option<usize> {
        // Gaps and their new id ranges are both in increasing order.
        let g = self.new_ends.partition_point(|&end| end <= j);
        if g == self.old.len() {
            return None;
        }
        let i = j.wrapping_add_signed(-self.shift[g]);
        self.old[g].contains(&i).then_some(i)
    }
}

/// The solid cells of a box, bucketed, for the clearance of many leaves near a change at once
/// (an octree search per leaf costs a descent each).
struct SolidCells {
    lo: [u32; 3],
    /// Bucket edge, cells: at least the clearance radius plus one, so the cells a leaf's
    /// clearance sphere reaches lie in the 27 buckets around its centre.
    edge: u32,
    dims: [u64; 3],
    /// The cells, ordered by bucket number.
    cells: Vec<[u32; 3]>,
    index: BucketIndex,
}

/// Where each bucket's cells are in [`SolidCells::cells`].
enum BucketIndex {
    /// Bucket `b`'s cells are `cells[start[b]..start[b + 1]]` (a box of few buckets).
    Dense(Vec<u32>),
    /// The non-empty buckets' numbers, ascending, and where each one's cells start (a change
    /// spread over a large box: memory follows the cells, not the box's volume).
    Sparse(Vec<u64>, Vec<u32>),
}

/// Most buckets a dense index has (4 MB).
const DENSE_BUCKETS: u64 = 1 << 20;

impl SolidCells {
    /// The solid cells of `t` inside `lo..=hi` (inclusive cells), in buckets of `edge` cells.
    fn near(t: &Octree, lo: [u32; 3], hi: [u32; 3], edge: u32) -> SolidCells {
        Self::near_indexed(t, lo, hi, edge, DENSE_BUCKETS)
    }

    /// [`SolidCells::near`] with a dense index up to `dense_max` buckets.
    fn near_indexed(
        t: &Octree,
        lo: [u32; 3],
        hi: [u32; 3],
        edge: u32,
        dense_max: u64,
    ) -> SolidCells {
        let side = t.cells_per_side() - 1;
        let hi = hi.map(|v| v.min(side));
        let edge = edge.max(1);
        let dims = [0, 1, 2].map(|a| u64::from(hi[a].saturating_sub(lo[a]) / edge) + 1);
        let mut cells: Vec<[u32; 3]> = Vec::new();
        t.for_each_leaf_in_cells(lo, hi, &mut |j| {
            if t.is_solid(j) {
                cells.push(t.leaf_cells(j).0);
            }
        });
        let bucket = |c: [u32; 3]| {
            let b = [0, 1, 2].map(|a| u64::from((c[a] - lo[a]) / edge));
            (b[2] * dims[1] + b[1]) * dims[0] + b[0]
        };
        let buckets = dims[0] * dims[1] * dims[2];
        let index = if buckets <= dense_max {
            // A counting sort into the buckets.
            let mut start = vec![0u32; buckets as usize + 1];
            for &c in &cells {
                start[bucket(c) as usize + 1] += 1;
            }
            for b in 1..start.len() {
                start[b] += start[b - 1];
            }
            let mut fill = start.clone();
            let mut sorted = vec![[0u32; 3]; cells.len()];
            for &c in &cells {
                let b = bucket(c) as usize;
                sorted[fill[b] as usize] = c;
                fill[b] += 1;
            }
            cells = sorted;
            BucketIndex::Dense(start)
        } else {
            cells.sort_by_key(|&c| bucket(c));
            let (mut keys, mut start) = (Vec::new(), Vec::new());
            for (k, &c) in cells.iter().enumerate() {
                let b = bucket(c);
                if keys.last() != Some(&b) {
                    keys.push(b);
                    start.push(k as u32);
                }
            }
            start.push(cells.len() as u32);
            BucketIndex::Sparse(keys, start)
        };
        SolidCells {
            lo,
            edge,
            dims,
            cells,
            index,
        }
    }

    /// The cells of bucket `b`.
    fn bucket(&self, b: u64) -> &[[u32; 3]] {
        let range = match &self.index {
            BucketIndex::Dense(start) => start[b as usize]..start[b as usize + 1],
            BucketIndex::Sparse(keys, start) => match keys.binary_search(&b) {
                Ok(k) => start[k]..start[k + 1],
                Err(_) => 0..0,
            },
        };
        &self.cells[range.start as usize..range.end as usize]
    }

    /// Whether leaf `i`, whose clearance sphere lies inside the box, has no solid cell closer
    /// than `r` cells to its centre: the bake's test (`mark_clear`) on the same numbers.
    fn clear_of(&self, t: &Octree, i: LeafId, r: f32) -> bool {
        if t.is_solid(i) {
            return false;
        }
        let (m, s) = t.leaf_cells(i);
        if s as f32 * 0.5 >= r {
            return true;
        }
        let c = Vec3::new(m[0] as f32, m[1] as f32, m[2] as f32) + Vec3::splat(s as f32 * 0.5);
        let r2 = r * r;
        let b = [0, 1, 2].map(|a| u64::from((c[a] as u32).saturating_sub(self.lo[a]) / self.edge));
        for z in b[2].saturating_sub(1)..(b[2] + 2).min(self.dims[2]) {
            for y in b[1].saturating_sub(1)..(b[1] + 2).min(self.dims[1]) {
                for x in b[0].saturating_sub(1)..(b[0] + 2).min(self.dims[0]) {
                    for q in self.bucket((z * self.dims[1] + y) * self.dims[0] + x) {
                        let lo = Vec3::new(q[0] as f32, q[1] as f32, q[2] as f32);
                        if crate::scene::point_box_dist2(c, lo, lo + Vec3::ONE) < r2 {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }
}

/// A hasher for leaf ids (a multiply, as FxHash does): the open-to-sky search hashes every
/// leaf it reaches, and SipHash's resistance to chosen keys buys nothing for ids.
#[derive(Default, Clone, Copy)]
struct IdHasher(u64);

impl std::hash::Hasher for IdHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(5) ^ u64::from(b)).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
        }
    }
    fn write_u32(&mut self, v: u32) {
        self.0 = (self.0.rotate_left(5) ^ u64::from(v)).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

type IdHash = std::hash::BuildHasherDefault<IdHasher>;

/// Open-to-sky after a splice, the same sets as `mark_open`'s flood from the top, found from
/// the change outward. Outside leaves keep their old adjacency among themselves, so an old open
/// leaf never borders an old closed one except through the rebuilt nodes. Hence:
/// - each rebuilt free leaf, and each old open leaf next to a rebuilt one, searches upward (best
///   first by height) through rebuilt and old open leaves for the root's top face or a leaf
///   already decided open; every leaf the search reached gets its outcome (a search that
///   exhausts its reach without the sky found a region sealed by the change, e.g. a courtyard
///   whose last wall arrived);
/// - old closed regions (under the terrain, inside buildings) are never searched: they open only
///   by joining an open region through rebuilt leaves, and openness spreads from every open
///   leaf into closed and decided-closed neighbours (a bridge of closed leaves between two
///   rebuilt nodes is opened the same way).
///
/// The cost follows the rebuilt nodes and the regions they seal or open, not the scene.
/// Returns the leaves whose flag was decided (a superset of those that changed).
fn update_open(t: &mut Octree, news: &[Range<usize>], touched: &[usize]) -> Vec<usize> {
    use std::collections::BinaryHeap;
    type HashMap<K, V> = std::collections::HashMap<K, V, IdHash>;
    type HashSet<K> = std::collections::HashSet<K, IdHash>;
    let n = t.cells_per_side();
    let passable = |t: &Octree, j: LeafId| !t.is_solid(j) && t.leaf_cells(j).0[1] != 0;
    let top = |t: &Octree, j: LeafId| {
        let (m, s) = t.leaf_cells(j);
        m[1] + s == n
    };
    let height = |t: &Octree, j: LeafId| {
        let (m, s) = t.leaf_cells(j);
        m[1] + s
    };
    let rebuilt = |j: LeafId| {
        let j = j as usize;
        let k = news.partition_point(|r| r.end <= j);
        k < news.len() && news[k].contains(&j)
    };
    // Flags are written at the end: until then an outside leaf's OPEN bit is its old one.
    let old_open = |t: &Octree, j: LeafId| t.flags[j as usize] & flags::OPEN != 0;
    let searchable = |t: &Octree, j: LeafId| passable(t, j) && (rebuilt(j) || old_open(t, j));
    let mut decided: HashMap<LeafId, bool> = HashMap::default();
    let candidates: Vec<LeafId> = news
        .iter()
        .flat_map(|r| r.start as LeafId..r.end as LeafId)
        .chain(
            touched
                .iter()
                .map(|&j| j as LeafId)
                .filter(|&j| old_open(t, j)),
        )
        .filter(|&j| !t.is_solid(j))
        .collect();
    let mut heap: BinaryHeap<(u32, LeafId)> = BinaryHeap::new();
    for &c in &candidates {
        if decided.contains_key(&c) {
            continue;
        }
        if top(t, c) {
            decided.insert(c, true);
            continue;
        }
        if !passable(t, c) {
            // On the root's bottom face: the flood from the top never enters it.
            decided.insert(c, false);
            continue;
        }
        heap.clear();
        heap.push((height(t, c), c));
        let mut reached: HashSet<LeafId> = HashSet::default();
        reached.insert(c);
        let mut open = false;
        'search: while let Some((_, u)) = heap.pop() {
            for &v in t.neighbours(u) {
                if !passable(t, v) {
                    continue;
                }
                if let Some(&d) = decided.get(&v) {
                    // Decided closed means a search exhausted the region holding v, so it
                    // cannot hold c: only "open" is met here.
                    open = d;
                    break 'search;
                }
                if top(t, v) {
                    open = true;
                    break 'search;
                }
                if searchable(t, v) && reached.insert(v) {
                    heap.push((height(t, v), v));
                }
            }
        }
        for v in reached {
            decided.insert(v, open);
        }
    }
    // Openness spreads into closed regions the change connected to an open one.
    let mut stack: Vec<LeafId> = decided
        .iter()
        .filter(|&(_, &d)| d)
        .map(|(&j, _)| j)
        .collect();
    while let Some(u) = stack.pop() {
        for &v in t.neighbours(u) {
            if !passable(t, v) {
                continue;
            }
            let flip = match decided.get(&v) {
                Some(&d) => !d,
                None => !old_open(t, v),
            };
            if flip {
                decided.insert(v, true);
                stack.push(v);
            }
        }
    }
    let mut out = Vec::with_capacity(decided.len());
    for (j, d) in decided {
        let f = &mut t.flags[j as usize];
        *f = (*f & !flags::OPEN) | if d { flags::OPEN } else { 0 };
        out.push(j as usize);
    }
    out
}

/// Rebuilds `old` (with its compatibility) for a change of solid cells inside
/// `dirty` (inclusive cell box); `chunks` are all chunks' cells after the change. Returns the
/// new octree and compatibility.
pub(super) fn splice<'c>(
    old: &Scene,
    ctx: &Context<'_>,
    changed: &[u64],
    dirty: ([u32; 3], [u32; 3]),
    chunks: impl Iterator<Item = &'c ChunkCells>,
) -> (Octree, Vec<u8>, SpliceStats) {
    let clock = std::time::Instant::now();
    let lap = |since: &mut f64| {
        let now = clock.elapsed().as_secs_f64() * 1e3;
        let d = now - *since;
        *since = now;
        d
    };
    let mut since = 0.0;
    let mut times = SpliceTimes::default();
    let o = old.octree();
    // The chunks that can hold cells of a rebuilt node: those near the change (a node grows
    // at most to the old leaf or the ancestor holding a changed cell, both inside the root).
    let overlaps = |c: &ChunkCells, n: Node| {
        let m = morton::decode(n.code);
        let s = 1u32 << n.level;
        c.bounds
            .is_some_and(|(lo, hi)| (0..3).all(|a| lo[a] < m[a] + s && hi[a] >= m[a]))
    };
    let all: Vec<&ChunkCells> = chunks.collect();
    // Nodes inside the change's box aligned out to leaves of `max_leaf_level` (most of them)
    // need only the chunks overlapping it.
    let big = 1u32 << ctx.limits.max_leaf_level.min(o.depth);
    let near_box = (
        dirty.0.map(|v| v & !(big - 1)),
        dirty.1.map(|v| (v | (big - 1)).min(o.cells_per_side() - 1)),
    );
    let near: Vec<&ChunkCells> = all
        .iter()
        .copied()
        .filter(|c| {
            c.bounds.is_some_and(|(lo, hi)| {
                (0..3).all(|a| lo[a] <= near_box.1[a] && hi[a] >= near_box.0[a])
            })
        })
        .collect();
    let candidates = |n: Node| {
        let m = morton::decode(n.code);
        let s = 1u32 << n.level;
        let inside = (0..3).all(|a| m[a] >= near_box.0[a] && m[a] + s - 1 <= near_box.1[a]);
        if inside { &near } else { &all }
    };
    let solid_in = |n: Node| {
        candidates(n)
            .iter()
            .any(|c| overlaps(c, n) && c.in_node(n.code, n.span()).next().is_some())
    };
    let nodes = splice_nodes(o, ctx.limits, changed, solid_in);
    let olds = old_ranges(o, &nodes);

    // New leaves of each node from the chunks' cells inside it.
    let mut new_keys: Vec<Vec<u64>> = Vec::with_capacity(nodes.len());
    let mut new_flags: Vec<Vec<u8>> = Vec::with_capacity(nodes.len());
    let mut new_labels: Vec<Vec<LabelId>> = Vec::with_capacity(nodes.len());
    for n in &nodes {
        let mut cells: Vec<(u64, LabelId)> = Vec::new();
        for c in candidates(*n).iter().filter(|c| overlaps(c, *n)) {
            cells.extend(c.in_node(n.code, n.span()));
        }
        // Merged across chunks as the bake merges across triangles.
        let (solid, label) = merge_cells(cells, ctx.prio);
        let (mut k, mut f, mut lb) = (Vec::new(), Vec::new(), Vec::new());
        emit_leaves(
            n.code, n.level, ctx.limits, &solid, &label, 0, &mut k, &mut f, &mut lb,
        );
        new_keys.push(k);
        new_flags.push(f);
        new_labels.push(lb);
    }

    // The new leaf arrays: old runs between the nodes, new runs in them.
    let n_old = o.leaf_count();
    let n_new = n_old - olds.iter().map(|r| r.len()).sum::<usize>()
        + new_keys.iter().map(Vec::len).sum::<usize>();
    let mut keys = Vec::with_capacity(n_new);
    let mut fl = Vec::with_capacity(n_new);
    let mut lb = Vec::with_capacity(n_new);
    let mut news: Vec<Range<usize>> = Vec::with_capacity(nodes.len());
    let mut at = 0;
    for (k, r) in olds.iter().enumerate() {
        keys.extend_from_slice(&o.keys[at..r.start]);
        fl.extend_from_slice(&o.flags[at..r.start]);
        lb.extend_from_slice(&o.labels[at..r.start]);
        let s = keys.len();
        keys.extend_from_slice(&new_keys[k]);
        fl.extend_from_slice(&new_flags[k]);
        lb.extend_from_slice(&new_labels[k]);
        news.push(s..keys.len());
        at = r.end;
    }
    keys.extend_from_slice(&o.keys[at..]);
    fl.extend_from_slice(&o.flags[at..]);
    lb.extend_from_slice(&o.labels[at..]);
    // Old ids between the rebuilt runs keep their order: each gap is shifted by one offset.
    let gaps = Gaps::new(&olds, &news, n_old);

    times.leaves = lap(&mut since);
    // Outside leaves next to a rebuilt node: their neighbour lists change.
    let mut touched: Vec<usize> = Vec::new();
    for r in &olds {
        for i in r.clone() {
            for &j in o.neighbours(i as LeafId) {
                if let Some(nj) = gaps.new_of(j as usize) {
                    touched.push(nj);
                }
            }
        }
    }
    touched.sort_unstable();
    touched.dedup();

    let mut t = Octree {
        origin: o.origin,
        cell: o.cell,
        depth: o.depth,
        keys,
        flags: fl,
        labels: lb,
        adj_offsets: Vec::new(),
        adj: Vec::new(),
    };
    // Adjacency: recomputed for rebuilt and touched leaves, shifted for all others (the
    // shift keeps Morton order, so the lists come out as a full build orders them).
    // Every old id's new one (untouched leaves border no rebuilt leaf, so they never read
    // the placeholder of a rebuilt one): a table lookup per entry, no search.
    let mut new_id: Vec<LeafId> = Vec::with_capacity(n_old);
    for (g, r) in gaps.old.iter().enumerate() {
        new_id.resize(r.start, LeafId::MAX);
        let shift = gaps.shift[g];
        new_id.extend(r.clone().map(|i| i.wrapping_add_signed(shift) as LeafId));
    }
    debug_assert_eq!(new_id.len(), n_old);
    let mut offsets = Vec::with_capacity(n_new + 1);
    // Room for the lists to grow (a reallocation would copy the whole array again).
    let mut adj = Vec::with_capacity(
        o.adj.len() + o.adj.len() / 32 + 8 * (n_new.saturating_sub(n_old) + touched.len()) + 1024,
    );
    offsets.push(0u32);
    let mut ti = 0;
    for g in 0..gaps.old.len() {
        let (lo, hi, shift) = (gaps.old[g].start, gaps.old[g].end, gaps.shift[g]);
        let mut i = lo;
        while i < hi {
            // The run of untouched leaves up to the next touched one is copied in bulk.
            while ti < touched.len() && touched[ti] < i.wrapping_add_signed(shift) {
                ti += 1;
            }
            let stop = match touched.get(ti) {
                Some(&j) if j.wrapping_add_signed(-shift) < hi => j.wrapping_add_signed(-shift),
                _ => hi,
            };
            if stop > i {
                let (b0, b1) = (o.adj_offsets[i] as usize, o.adj_offsets[stop] as usize);
                let base = adj.len();
                offsets.extend(
                    o.adj_offsets[i + 1..=stop]
                        .iter()
                        .map(|&v| (v as usize - b0 + base) as u32),
                );
                // Most neighbours lie in the same gap: shifted without a table load.
                let len = hi - lo;
                adj.extend(o.adj[b0..b1].iter().map(|&x| {
                    let x = x as usize;
                    if x.wrapping_sub(lo) < len {
                        x.wrapping_add_signed(shift) as LeafId
                    } else {
                        new_id[x]
                    }
                }));
            }
            if stop < hi {
                leaf_neighbours(&t, stop.wrapping_add_signed(shift) as LeafId, &mut adj);
                offsets.push(adj.len() as u32);
                ti += 1;
            }
            i = stop + 1;
        }
        if let Some(r) = news.get(g) {
            for j in r.clone() {
                leaf_neighbours(&t, j as LeafId, &mut adj);
                offsets.push(adj.len() as u32);
            }
        }
    }
    debug_assert_eq!(offsets.len(), n_new + 1);
    t.adj_offsets = offsets;
    t.adj = adj;
    times.adjacency = lap(&mut since);

    // Flags. Surface and label where a neighbour changed; clearance near the changed cells;
    // open-to-sky for the connected regions the change borders (`update_open`).
    let mut recompute: Vec<usize> = touched.clone();
    for r in &news {
        recompute.extend(r.clone());
    }
    for &j in &recompute {
        let (f, l) = surface_of(&t, ctx.prio, j as LeafId);
        t.flags[j] = (t.flags[j] & !(flags::SURFACE | flags::SOLID)) | f;
        t.labels[j] = l;
    }
    let reach = ctx.clear_cells.ceil() as u32 + 1;
    let (dlo, dhi) = dirty;
    let grow = |c: [u32; 3], by: u32| c.map(|v| v.saturating_sub(by));
    let shrink = |c: [u32; 3], by: u32| c.map(|v| v.saturating_add(by));
    let mut near: Vec<usize> = Vec::new();
    t.for_each_leaf_in_cells(grow(dlo, reach), shrink(dhi, reach), &mut |j| {
        near.push(j as usize)
    });
    for r in &news {
        near.extend(r.clone());
    }
    // The solid cells the clearance spheres of the near leaves can reach (leaves at least
    // twice the radius are clear without a search).
    let mut sphere_box: Option<CellBox> = None;
    for &j in &near {
        let (m, s) = t.leaf_cells(j as LeafId);
        if !t.is_solid(j as LeafId) && (s as f32 * 0.5) < ctx.clear_cells {
            sphere_box = union(sphere_box, Some((grow(m, reach), shrink(m, s + reach))));
        }
    }
    let solids = match sphere_box {
        Some((lo, hi)) => SolidCells::near(&t, lo, hi, reach),
        None => SolidCells::near(&t, [1; 3], [0; 3], reach),
    };
    for &j in &near {
        let c = solids.clear_of(&t, j as LeafId, ctx.clear_cells);
        t.flags[j] = (t.flags[j] & !flags::CLEAR) | if c { flags::CLEAR } else { 0 };
    }
    let opened = update_open(&mut t, &news, &touched);
    times.flags = lap(&mut since);

    // The prior: the old values where nothing a leaf's values read changed, recomputed
    // elsewhere.
    let na = ctx.actions.len();
    let mut compat = Vec::with_capacity(n_new * na);
    {
        let mut at = 0;
        for (r, nr) in olds.iter().zip(&news) {
            compat.extend_from_slice(&old.compat[at * na..r.start * na]);
            compat.resize(compat.len() + nr.len() * na, 0);
            at = r.end;
        }
        compat.extend_from_slice(&old.compat[at * na..]);
    }
    // Which leaves the prior must redo. A leaf's values read its own flags and label, the
    // water surfaces within 10 m, the tree solids within 6 m and the column above it up to
    // 15 m (`prior::prior_for`). So: the rebuilt leaves unlike the old leaf of their key, the
    // outside leaves whose flags or label changed, the open surfaces near a water surface or
    // tree solid that appeared or went, and the open surfaces under the rebuilt nodes.
    let labels = old.labels();
    let (water, tree) = (labels.id("water"), labels.id("tree"));
    let water_seed = |x: &Octree, i: usize| prior::is_water_seed(x, i as LeafId, water);
    let tree_seed = |x: &Octree, i: usize| prior::is_tree_seed(x, i as LeafId, tree);
    let cells_of = |x: &Octree, i: usize| {
        let (m, s) = x.leaf_cells(i as LeafId);
        Some((m, m.map(|v| v + s - 1)))
    };
    let surface_open = |x: &Octree, j: usize| {
        x.flags[j] & (flags::SURFACE | flags::OPEN) == flags::SURFACE | flags::OPEN
    };
    let (mut water_box, mut tree_box) = (None, None);
    let mut redo: Vec<LeafId> = Vec::new();
    // Rebuilt leaves, matched to the old ones by key: a leaf of the same key, flags and label
    // keeps its values (what else they read is redone below where it changed); every other
    // one is redone, and a seed that is not in both marks its reach.
    for (r, nr) in olds.iter().zip(&news) {
        let (mut i, mut j) = (r.start, nr.start);
        while i < r.end || j < nr.end {
            let ki = (i < r.end).then(|| o.keys[i]);
            let kj = (j < nr.end).then(|| t.keys[j]);
            match (ki, kj) {
                (Some(a), Some(b)) if a == b => {
                    if water_seed(o, i) != water_seed(&t, j) {
                        water_box = union(water_box, cells_of(&t, j));
                    }
                    if tree_seed(o, i) != tree_seed(&t, j) {
                        tree_box = union(tree_box, cells_of(&t, j));
                    }
                    if o.flags[i] == t.flags[j] && o.labels[i] == t.labels[j] {
                        compat[j * na..(j + 1) * na]
                            .copy_from_slice(&old.compat[i * na..(i + 1) * na]);
                    } else {
                        redo.push(j as LeafId);
                    }
                    i += 1;
                    j += 1;
                }
                (Some(a), b) if b.is_none_or(|b| a < b) => {
                    if water_seed(o, i) {
                        water_box = union(water_box, cells_of(o, i));
                    }
                    if tree_seed(o, i) {
                        tree_box = union(tree_box, cells_of(o, i));
                    }
                    i += 1;
                }
                _ => {
                    if water_seed(&t, j) {
                        water_box = union(water_box, cells_of(&t, j));
                    }
                    if tree_seed(&t, j) {
                        tree_box = union(tree_box, cells_of(&t, j));
                    }
                    redo.push(j as LeafId);
                    j += 1;
                }
            }
        }
    }
    for &j in touched.iter().chain(&near).chain(&opened) {
        let Some(i) = gaps.old_of(j) else { continue };
        if t.flags[j] != o.flags[i] || t.labels[j] != o.labels[i] {
            redo.push(j as LeafId);
            if water_seed(o, i) != water_seed(&t, j) {
                water_box = union(water_box, cells_of(&t, j));
            }
            if tree_seed(o, i) != tree_seed(&t, j) {
                tree_box = union(tree_box, cells_of(&t, j));
            }
        }
    }
    // Leaves that are not open surfaces have no values to change (0 for every action) unless
    // their flags changed, and those are in `redo` already.
    let cells = |m: f32| (m / o.cell).ceil() as u32 + 1;
    let push_surfaces = |lo: [u32; 3], hi: [u32; 3], redo: &mut Vec<LeafId>| {
        t.for_each_leaf_in_cells(lo, hi, &mut |j| {
            if surface_open(&t, j as usize) {
                redo.push(j)
            }
        })
    };
    if let Some(b) = water_box {
        let r = cells(prior::WATER_REACH);
        push_surfaces(grow(b.0, r), shrink(b.1, r), &mut redo);
    }
    if let Some(b) = tree_box {
        let r = cells(prior::TREE_REACH);
        push_surfaces(grow(b.0, r), shrink(b.1, r), &mut redo);
    }
    // Under the rebuilt nodes: the canopy search walks up through their leaves.
    let mut node_box = Some(dirty);
    for n in &nodes {
        let m = morton::decode(n.code);
        node_box = union(node_box, Some((m, m.map(|v| v + (1u32 << n.level) - 1))));
    }
    if let Some((mut below, above)) = node_box {
        below[1] = below[1].saturating_sub(cells(prior::CANOPY_REACH));
        push_surfaces(below, above, &mut redo);
    }
    redo.sort_unstable();
    redo.dedup();
    // The prior's seeds (water surfaces, trees) within their reach of the open surfaces it
    // redoes (only those look for seeds).
    let mut query_box: Option<CellBox> = None;
    for &j in &redo {
        if surface_open(&t, j as usize) {
            let (m, s) = t.leaf_cells(j);
            query_box = union(query_box, Some((m, m.map(|v| v + s - 1))));
        }
    }
    let seed_boxes = query_box.map(|(a, b)| {
        let (w, tr) = (cells(prior::WATER_REACH), cells(prior::TREE_REACH));
        [(grow(a, w), shrink(b, w)), (grow(a, tr), shrink(b, tr))]
    });
    let mut stats = SpliceStats {
        nodes: nodes.len(),
        removed: olds.iter().map(|r| r.len()).sum(),
        inserted: news.iter().map(|r| r.len()).sum(),
        prior_leaves: redo.len(),
        ms: times,
    };
    if na > 0 {
        // The prior reads a scene; this one shares the octree only for the call.
        let probe = Scene::from_parts(
            t,
            old.labels().clone(),
            Vec::new(),
            Vec::new(),
            String::new(),
            Default::default(),
            old.clearance(),
        )
        .expect("no compatibility, no mesh: nothing to disagree");
        let values = match seed_boxes {
            Some(b) => prior::prior_for_near(&probe, ctx.actions, &redo, Some(b)),
            // No open surface to redo: every value is 0, no seed needed.
            None => vec![0.0; redo.len() * na],
        };
        for (k, &j) in redo.iter().enumerate() {
            for a in 0..na {
                compat[j as usize * na + a] = (values[k * na + a] * 255.0).round() as u8;
            }
        }
        t = probe.octree;
    }
    stats.ms.prior = lap(&mut since);
    (t, compat, stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::procedural::{Preset, generate};
    use crate::bake::{BakeParams, bake};

    /// The bucketed clearance test, with a dense and with a sparse index, equals a scan of
    /// every solid cell, for sampled leaves of two scenes at three clearance radii.
    #[test]
    fn bucketed_clearance_equals_a_scan_of_every_solid_cell() {
        let (mut checked, mut clear) = (0, 0);
        for (seed, voxel) in [(1u64, 1.0), (2, 0.5)] {
            let soup = generate(Preset::Small, seed);
            let params = BakeParams {
                min_voxel: voxel,
                ..BakeParams::default()
            };
            let scene = bake(&soup, &params, None).unwrap();
            let t = scene.octree();
            let solids: Vec<[u32; 3]> = (0..t.leaf_count() as LeafId)
                .filter(|&j| t.is_solid(j))
                .map(|j| t.leaf_cells(j).0)
                .collect();
            let side = t.cells_per_side() - 1;
            for r in [0.5f32, 1.5, 3.0] {
                let reach = r.ceil() as u32 + 1;
                let dense = SolidCells::near_indexed(t, [0; 3], [side; 3], reach, u64::MAX);
                let sparse = SolidCells::near_indexed(t, [0; 3], [side; 3], reach, 0);
                assert!(matches!(sparse.index, BucketIndex::Sparse(..)));
                let step = (t.leaf_count() / 700).max(1);
                for i in (0..t.leaf_count()).step_by(step) {
                    let i = i as LeafId;
                    let (m, s) = t.leaf_cells(i);
                    let c = Vec3::new(m[0] as f32, m[1] as f32, m[2] as f32)
                        + Vec3::splat(s as f32 * 0.5);
                    let want = !t.is_solid(i)
                        && (s as f32 * 0.5 >= r
                            || !solids.iter().any(|q| {
                                let lo = Vec3::new(q[0] as f32, q[1] as f32, q[2] as f32);
                                crate::scene::point_box_dist2(c, lo, lo + Vec3::ONE) < r * r
                            }));
                    assert_eq!(dense.clear_of(t, i, r), want, "leaf {i}, r {r}");
                    assert_eq!(sparse.clear_of(t, i, r), want, "leaf {i}, r {r}");
                    checked += 1;
                    clear += usize::from(want);
                }
            }
        }
        assert!(
            checked > 3000 && clear > 300 && clear < checked,
            "{clear} of {checked}"
        );
    }
}
