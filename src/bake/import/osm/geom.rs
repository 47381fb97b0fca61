//! Plane geometry for the OSM importer, in east-north metres (x east, y north: the map's
//! orientation, so "counter-clockwise" and "land on the left" mean what they mean on a map):
//! an axis-aligned box, clipping of rings and lines to it, the closing of rings whose nodes the
//! extract cut off, and the sea from coastlines.

use glam::Vec2;

/// An axis-aligned box in east-north metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// South-west corner.
    pub min: Vec2,
    /// North-east corner.
    pub max: Vec2,
}

impl Rect {
    /// `true` if `p` is inside or on the box.
    pub fn contains(&self, p: Vec2) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// The intersection of two boxes (`None` if they do not overlap).
    pub fn intersect(&self, o: &Rect) -> Option<Rect> {
        let r = Rect {
            min: self.min.max(o.min),
            max: self.max.min(o.max),
        };
        (r.min.cmplt(r.max).all()).then_some(r)
    }

    fn perimeter(&self) -> f32 {
        let d = self.max - self.min;
        2.0 * (d.x + d.y)
    }

    /// Corners counter-clockwise from the south-west one, with their perimeter parameters.
    fn corners(&self) -> [(f32, Vec2); 4] {
        let d = self.max - self.min;
        [
            (0.0, self.min),
            (d.x, Vec2::new(self.max.x, self.min.y)),
            (d.x + d.y, self.max),
            (2.0 * d.x + d.y, Vec2::new(self.min.x, self.max.y)),
        ]
    }

    /// The nearest point of the box's boundary to `p` (inside or outside).
    pub fn to_boundary(&self, p: Vec2) -> Vec2 {
        let q = p.clamp(self.min, self.max);
        if q != p {
            return q;
        }
        let d = [
            q.x - self.min.x,
            self.max.x - q.x,
            q.y - self.min.y,
            self.max.y - q.y,
        ];
        let k = (0..4)
            .min_by(|&a, &b| d[a].total_cmp(&d[b]))
            .expect("four sides");
        match k {
            0 => Vec2::new(self.min.x, q.y),
            1 => Vec2::new(self.max.x, q.y),
            2 => Vec2::new(q.x, self.min.y),
            _ => Vec2::new(q.x, self.max.y),
        }
    }

    /// Where a boundary point lies along the boundary, counter-clockwise from the south-west
    /// corner, metres.
    fn param(&self, q: Vec2) -> f32 {
        let d = self.max - self.min;
        let eps = 1e-3 * d.max_element().max(1.0);
        if (q.y - self.min.y).abs() <= eps {
            q.x - self.min.x
        } else if (q.x - self.max.x).abs() <= eps {
            d.x + (q.y - self.min.y)
        } else if (q.y - self.max.y).abs() <= eps {
            d.x + d.y + (self.max.x - q.x)
        } else {
            2.0 * d.x + d.y + (self.max.y - q.y)
        }
    }

    /// The corners passed walking the boundary the shorter way from `a` to `b` (both on it).
    fn shorter_walk(&self, a: Vec2, b: Vec2) -> Vec<Vec2> {
        let d = (self.param(b) - self.param(a)).rem_euclid(self.perimeter());
        self.walk(a, b, d <= self.perimeter() * 0.5)
    }

    /// The corners passed walking the boundary from `a` to `b` (both on it), in walking order;
    /// counter-clockwise if `ccw`, else clockwise.
    fn walk(&self, a: Vec2, b: Vec2, ccw: bool) -> Vec<Vec2> {
        let per = self.perimeter();
        let (ta, tb) = (self.param(a), self.param(b));
        // Distance walked from `a` to a parameter `t` in the walking direction.
        let ahead = |t: f32| {
            let d = if ccw { t - ta } else { ta - t };
            d.rem_euclid(per)
        };
        let to_b = ahead(tb);
        let mut passed: Vec<(f32, Vec2)> = self
            .corners()
            .into_iter()
            .map(|(t, c)| (ahead(t), c))
            .filter(|&(d, _)| d > 0.0 && d < to_b)
            .collect();
        passed.sort_by(|x, y| x.0.total_cmp(&y.0));
        passed.into_iter().map(|(_, c)| c).collect()
    }
}

/// Twice the signed area of a ring (positive: counter-clockwise), m².
pub fn signed_area2(ring: &[Vec2]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|i| {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            f64::from(a.x) * f64::from(b.y) - f64::from(b.x) * f64::from(a.y)
        })
        .sum()
}

/// Area of a ring, m².
pub fn area(ring: &[Vec2]) -> f64 {
    signed_area2(ring).abs() * 0.5
}

/// Even–odd point-in-polygon test.
pub fn inside(poly: &[Vec2], p: Vec2) -> bool {
    let mut c = false;
    let mut j = poly.len().wrapping_sub(1);
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            c = !c;
        }
        j = i;
    }
    c
}

/// A point well inside a ring (for "which ring holds which"): the centroid if it is inside,
/// else the midpoint of the first chord across the ring through the first vertex's level.
pub fn interior_point(ring: &[Vec2]) -> Vec2 {
    let c = ring.iter().copied().sum::<Vec2>() / ring.len().max(1) as f32;
    if inside(ring, c) {
        return c;
    }
    // Cross the ring horizontally at the centroid's y and take the widest inside span's middle.
    let mut xs: Vec<f32> = Vec::new();
    let n = ring.len();
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        if (a.y > c.y) != (b.y > c.y) {
            xs.push(a.x + (c.y - a.y) / (b.y - a.y) * (b.x - a.x));
        }
    }
    xs.sort_by(f32::total_cmp);
    xs.chunks_exact(2)
        .max_by(|p, q| (p[1] - p[0]).total_cmp(&(q[1] - q[0])))
        .map(|p| Vec2::new((p[0] + p[1]) * 0.5, c.y))
        .unwrap_or(c)
}

/// Clips a ring to a box (Sutherland–Hodgman against its four sides). The result may hold
/// zero-width slivers along the box's edge where a concave ring leaves and re-enters; they
/// cover no area. Fewer than 3 points: nothing of the ring is inside.
pub fn clip_ring(ring: &[Vec2], r: &Rect) -> Vec<Vec2> {
    let mut pts = ring.to_vec();
    // (axis, value, keep if coordinate >= value)
    for (axis, v, keep_ge) in [
        (0, r.min.x, true),
        (0, r.max.x, false),
        (1, r.min.y, true),
        (1, r.max.y, false),
    ] {
        if pts.is_empty() {
            break;
        }
        let ins = |p: Vec2| if keep_ge { p[axis] >= v } else { p[axis] <= v };
        let mut out = Vec::with_capacity(pts.len() + 4);
        for i in 0..pts.len() {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            let (ia, ib) = (ins(a), ins(b));
            if ia {
                out.push(a);
            }
            if ia != ib {
                let t = (v - a[axis]) / (b[axis] - a[axis]);
                let mut q = a + (b - a) * t;
                q[axis] = v;
                out.push(q);
            }
        }
        pts = out;
    }
    pts.dedup();
    if pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
    }
    pts
}

/// Clips a polyline to a box: the pieces inside, each with at least two points.
pub fn clip_line(line: &[Vec2], r: &Rect) -> Vec<Vec<Vec2>> {
    let mut out: Vec<Vec<Vec2>> = Vec::new();
    let mut cur: Vec<Vec2> = Vec::new();
    for w in line.windows(2) {
        match clip_segment(w[0], w[1], r) {
            Some((a, b, cut_end)) => {
                if cur.last() != Some(&a) {
                    if cur.len() >= 2 {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                    cur.push(a);
                }
                cur.push(b);
                if cut_end {
                    out.push(std::mem::take(&mut cur));
                }
            }
            None => {
                if cur.len() >= 2 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() >= 2 {
        out.push(cur);
    }
    out
}

/// Liang–Barsky: the part of segment `a`–`b` inside the box, and whether `b`'s end was cut.
fn clip_segment(a: Vec2, b: Vec2, r: &Rect) -> Option<(Vec2, Vec2, bool)> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (p, q) in [
        (-d.x, a.x - r.min.x),
        (d.x, r.max.x - a.x),
        (-d.y, a.y - r.min.y),
        (d.y, r.max.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then(|| {
        let pa = if t0 > 0.0 { a + d * t0 } else { a };
        let pb = if t1 < 1.0 { a + d * t1 } else { b };
        (pa, pb, t1 < 1.0)
    })
}

/// Closes a ring of which the extract kept only `runs` (the stretches of present nodes, in
/// ring order; the missing nodes between them lie outside `data`, the box the extract was cut
/// to): each gap becomes the way out to the box's edge, along the edge, and back in.
///
/// Where the ring really crosses the edge is not in the data (the nodes outside are gone), so
/// the way out is straight to the nearest edge point, and the way along the edge is the
/// shorter one. Its turning sense cannot decide: two crossings a few metres apart swap order
/// as soon as they are estimated, and the long way round then covers the whole box. A feature
/// whose part outside spans more than half the box's edge is drawn by its nearer side. A ring
/// that kept a single node is drawn as the square from that node to the edge: its extent
/// inside is not in the data either.
pub fn close_cut_ring(runs: &[Vec<Vec2>], data: &Rect) -> Vec<Vec2> {
    let kept: usize = runs.iter().map(Vec::len).sum();
    if kept == 1 {
        let a = runs[0][0];
        let b = data.to_boundary(a);
        // Inward normal of the edge `b` lies on; side at least a metre.
        let inward = if (b.x - data.min.x).abs() < 1e-3 {
            Vec2::X
        } else if (b.x - data.max.x).abs() < 1e-3 {
            Vec2::NEG_X
        } else if (b.y - data.min.y).abs() < 1e-3 {
            Vec2::Y
        } else {
            Vec2::NEG_Y
        };
        let side = a.distance(b).max(1.0);
        let (n, t) = (inward * side, inward.perp() * (side * 0.5));
        return [b - t, b + t, b + n + t, b + n - t]
            .into_iter()
            .map(|p| p.clamp(data.min, data.max))
            .collect();
    }
    let mut out = Vec::with_capacity(kept + 6 * runs.len());
    for (k, run) in runs.iter().enumerate() {
        out.extend_from_slice(run);
        let next = &runs[(k + 1) % runs.len()];
        let (a, b) = (
            data.to_boundary(*run.last().expect("runs are non-empty")),
            data.to_boundary(next[0]),
        );
        out.push(a);
        out.extend(data.shorter_walk(a, b));
        out.push(b);
    }
    out.dedup();
    out
}

/// The sea inside `r` from coastline pieces (land on their left): `open` are pieces that
/// start and end at the box's edge (projected onto it if the extract cut them short), `closed`
/// are rings wholly inside. Returns the water polygons, each with the islands inside it as
/// holes. With no open piece, the box is sea if some closed ring is an island
/// (counter-clockwise) and land otherwise; clockwise closed rings are water bodies.
pub fn sea_polygons(open: &[Vec<Vec2>], closed: &[Vec<Vec2>], r: &Rect) -> Vec<Polygon> {
    let (islands, lakes): (Vec<&Vec<Vec2>>, Vec<&Vec<Vec2>>) =
        closed.iter().partition(|c| signed_area2(c) > 0.0);
    let mut outers: Vec<Vec<Vec2>> = lakes.into_iter().cloned().collect();
    let open: Vec<&Vec<Vec2>> = open.iter().filter(|c| c.len() >= 2).collect();
    if open.is_empty() {
        if !islands.is_empty() {
            outers.push(vec![
                r.min,
                Vec2::new(r.max.x, r.min.y),
                r.max,
                Vec2::new(r.min.x, r.max.y),
            ]);
        }
    } else {
        let starts: Vec<Vec2> = open.iter().map(|c| r.to_boundary(c[0])).collect();
        let ends: Vec<Vec2> = open
            .iter()
            .map(|c| r.to_boundary(*c.last().expect("two points")))
            .collect();
        let per = r.perimeter();
        let mut used = vec![false; open.len()];
        for first in 0..open.len() {
            if used[first] {
                continue;
            }
            // Water is on the right: follow a piece, then the box's edge clockwise to the next
            // piece's start, until back at the first piece.
            let mut ring: Vec<Vec2> = Vec::new();
            let mut i = first;
            for _ in 0..=open.len() {
                used[i] = true;
                ring.push(starts[i]);
                ring.extend_from_slice(open[i]);
                ring.push(ends[i]);
                let te = r.param(ends[i]);
                // The first start met walking clockwise (decreasing parameter) from the end.
                let j = (0..open.len())
                    .min_by(|&a, &b| {
                        let da = (te - r.param(starts[a])).rem_euclid(per);
                        let db = (te - r.param(starts[b])).rem_euclid(per);
                        da.total_cmp(&db)
                    })
                    .expect("non-empty");
                ring.extend(r.walk(ends[i], starts[j], false));
                if j == first || used[j] {
                    break;
                }
                i = j;
            }
            ring.dedup();
            if ring.len() >= 3 {
                outers.push(ring);
            }
        }
    }
    let mut polys: Vec<Polygon> = outers
        .into_iter()
        .map(|outer| Polygon {
            outer,
            holes: Vec::new(),
        })
        .collect();
    for isl in islands {
        let p = interior_point(isl);
        if let Some(w) = polys.iter_mut().find(|w| inside(&w.outer, p)) {
            w.holes.push(isl.clone());
        }
    }
    polys
}

/// A polygon with holes (east-north metres).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Polygon {
    /// The outer ring, without repeating its first point.
    pub outer: Vec<Vec2>,
    /// Inner rings.
    pub holes: Vec<Vec<Vec2>>,
}

impl Polygon {
    /// Area of the outer ring minus the holes', m².
    pub fn area(&self) -> f64 {
        area(&self.outer) - self.holes.iter().map(|h| area(h)).sum::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect() -> Rect {
        Rect {
            min: Vec2::ZERO,
            max: Vec2::new(100.0, 50.0),
        }
    }

    #[test]
    fn a_ring_half_outside_is_clipped_to_the_half_inside() {
        let ring = [
            Vec2::new(80.0, 10.0),
            Vec2::new(120.0, 10.0),
            Vec2::new(120.0, 30.0),
            Vec2::new(80.0, 30.0),
        ];
        let c = clip_ring(&ring, &rect());
        assert!((area(&c) - 400.0).abs() < 1e-3, "{c:?}");
        assert!(clip_ring(&[Vec2::new(200.0, 0.0); 3], &rect()).len() < 3);
    }

    #[test]
    fn a_line_crossing_the_box_twice_gives_two_pieces_ending_on_its_edge() {
        let line = [
            Vec2::new(-10.0, 10.0),
            Vec2::new(50.0, 10.0),
            Vec2::new(50.0, 70.0),
            Vec2::new(60.0, 70.0),
            Vec2::new(60.0, 40.0),
        ];
        let p = clip_line(&line, &rect());
        assert_eq!(p.len(), 2, "{p:?}");
        assert_eq!(p[0][0], Vec2::new(0.0, 10.0));
        assert_eq!(*p[0].last().unwrap(), Vec2::new(50.0, 50.0));
        assert_eq!(p[1][0], Vec2::new(60.0, 50.0));
    }

    #[test]
    fn a_ring_cut_by_the_extract_is_closed_along_the_edge_the_shorter_way() {
        // A 20 m square straddling the east edge, either orientation; the extract kept the two
        // inside corners only.
        for ccw in [true, false] {
            let mut run = vec![Vec2::new(90.0, 10.0), Vec2::new(90.0, 30.0)];
            if ccw {
                run.reverse();
            }
            let ring = close_cut_ring(&[run], &rect());
            assert!((area(&ring) - 200.0).abs() < 1e-3, "{ccw}: {ring:?}");
        }
        // One node kept, 0.1 m from the edge: a square of a metre from the edge, holding it.
        let one = close_cut_ring(&[vec![Vec2::new(99.9, 20.0)]], &rect());
        assert!(
            (area(&one) - 1.0).abs() < 1e-3 && inside(&one, Vec2::new(99.95, 20.0)),
            "{one:?}"
        );
        // A ring around the south-east corner: the walk passes the corner.
        let run = vec![
            Vec2::new(90.0, 0.5),
            Vec2::new(90.0, 10.0),
            Vec2::new(99.0, 10.0),
        ];
        let ring = close_cut_ring(&[run], &rect());
        assert!((area(&ring) - 100.0).abs() < 1.0, "{ring:?}");
    }

    #[test]
    fn sea_lies_right_of_the_coast_with_islands_as_holes() {
        // Coast running west → east at y = 20 (land on the left = north): the sea is the south.
        let open = vec![vec![Vec2::new(0.0, 20.0), Vec2::new(100.0, 20.0)]];
        let island = vec![
            Vec2::new(40.0, 5.0),
            Vec2::new(50.0, 5.0),
            Vec2::new(50.0, 10.0),
            Vec2::new(40.0, 10.0),
        ];
        let sea = sea_polygons(&open, std::slice::from_ref(&island), &rect());
        assert_eq!(sea.len(), 1);
        assert!((sea[0].area() - (2000.0 - 50.0)).abs() < 1e-3, "{sea:?}");
        // The other way round, the sea is the north.
        let rev = vec![vec![Vec2::new(100.0, 20.0), Vec2::new(0.0, 20.0)]];
        let sea = sea_polygons(&rev, &[], &rect());
        assert!((sea[0].area() - 3000.0).abs() < 1e-3, "{sea:?}");
        // Two headlands cutting the box: two seas.
        let two = vec![
            vec![
                Vec2::new(0.0, 10.0),
                Vec2::new(30.0, 10.0),
                Vec2::new(30.0, 0.0),
            ],
            vec![
                Vec2::new(70.0, 0.0),
                Vec2::new(70.0, 10.0),
                Vec2::new(100.0, 10.0),
            ],
        ];
        let sea = sea_polygons(&two, &[], &rect());
        let total: f64 = sea.iter().map(Polygon::area).sum();
        assert!((total - 600.0).abs() < 1e-3, "{sea:?}");
        // Only an island: the rest of the box is sea.
        let sea = sea_polygons(&[], &[island], &rect());
        assert!((sea[0].area() - (5000.0 - 50.0)).abs() < 1e-3);
        assert!(sea_polygons(&[], &[], &rect()).is_empty());
    }
}
