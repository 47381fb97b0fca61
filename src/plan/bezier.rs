//! Composite cubic Bézier curves: De Casteljau evaluation, C1 joins, arc-length table.

use glam::Vec3;

/// De Casteljau evaluation of one cubic piece at `t ∈ [0, 1]`.
#[inline]
pub fn de_casteljau(p: &[Vec3; 4], t: f32) -> Vec3 {
    let a = p[0].lerp(p[1], t);
    let b = p[1].lerp(p[2], t);
    let c = p[2].lerp(p[3], t);
    let d = a.lerp(b, t);
    let e = b.lerp(c, t);
    d.lerp(e, t)
}

/// Derivative of one cubic piece at `t` (per unit of `t`).
#[inline]
pub fn derivative(p: &[Vec3; 4], t: f32) -> Vec3 {
    let a = (p[1] - p[0]) * 3.0;
    let b = (p[2] - p[1]) * 3.0;
    let c = (p[3] - p[2]) * 3.0;
    let u = 1.0 - t;
    a * (u * u) + b * (2.0 * u * t) + c * (t * t)
}

/// Splits one cubic piece at `u ∈ [0, 1]` (De Casteljau): the pieces over `[0, u]` and
/// `[u, 1]`, which together trace exactly the same points.
pub fn split(p: &[Vec3; 4], u: f32) -> ([Vec3; 4], [Vec3; 4]) {
    let a = p[0].lerp(p[1], u);
    let b = p[1].lerp(p[2], u);
    let c = p[2].lerp(p[3], u);
    let d = a.lerp(b, u);
    let e = b.lerp(c, u);
    let f = d.lerp(e, u);
    ([p[0], a, d, f], [f, e, c, p[3]])
}

/// Arc-length samples per piece in the table.
const TABLE_STEPS: usize = 32;

/// A composite cubic Bézier curve. Piece `i` spans global parameter `[i, i + 1]`.
///
/// ```
/// use dragonpath::plan::bezier::Bezier;
/// use glam::Vec3;
/// let c = Bezier::new(vec![[Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::X * 3.0]]);
/// assert!((c.length() - 3.0).abs() < 1e-4);
/// assert!(c.point_at_length(1.5).distance(Vec3::new(1.5, 0.0, 0.0)) < 1e-3);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Bezier {
    pieces: Vec<[Vec3; 4]>,
    /// Cumulative arc length at each table sample (global parameter `k / TABLE_STEPS`).
    arc: Vec<f32>,
}

impl Bezier {
    /// A curve from control points, building its arc-length table.
    pub fn new(pieces: Vec<[Vec3; 4]>) -> Bezier {
        let mut arc = Vec::with_capacity(pieces.len() * TABLE_STEPS + 1);
        arc.push(0.0);
        let mut s = 0.0;
        for p in &pieces {
            let mut prev = p[0];
            for k in 1..=TABLE_STEPS {
                let q = de_casteljau(p, k as f32 / TABLE_STEPS as f32);
                s += prev.distance(q);
                arc.push(s);
                prev = q;
            }
        }
        Bezier { pieces, arc }
    }
    /// Control points, four per piece.
    pub fn pieces(&self) -> &[[Vec3; 4]] {
        &self.pieces
    }
    /// Number of pieces (the global parameter runs over `[0, pieces]`).
    pub fn piece_count(&self) -> usize {
        self.pieces.len()
    }
    /// Total arc length, metres (from the table: chords of 1/32 of a piece).
    pub fn length(&self) -> f32 {
        *self.arc.last().unwrap_or(&0.0)
    }
    /// Point at global parameter `t` (clamped to the curve).
    pub fn eval(&self, t: f32) -> Vec3 {
        let Some(last) = self.pieces.len().checked_sub(1) else {
            return Vec3::ZERO;
        };
        let t = t.clamp(0.0, self.pieces.len() as f32);
        let i = (t.floor() as usize).min(last);
        de_casteljau(&self.pieces[i], t - i as f32)
    }
    /// Tangent (derivative by the global parameter) at `t`.
    pub fn tangent(&self, t: f32) -> Vec3 {
        let Some(last) = self.pieces.len().checked_sub(1) else {
            return Vec3::ZERO;
        };
        let t = t.clamp(0.0, self.pieces.len() as f32);
        let i = (t.floor() as usize).min(last);
        derivative(&self.pieces[i], t - i as f32)
    }
    /// Global parameter at arc length `s` metres (clamped), by the table and linear
    /// interpolation: constant-speed playback.
    pub fn t_at_length(&self, s: f32) -> f32 {
        if self.arc.len() < 2 {
            return 0.0;
        }
        let s = s.clamp(0.0, self.length());
        let k = self
            .arc
            .partition_point(|&a| a < s)
            .clamp(1, self.arc.len() - 1);
        let (a, b) = (self.arc[k - 1], self.arc[k]);
        let f = if b > a { (s - a) / (b - a) } else { 0.0 };
        ((k - 1) as f32 + f) / TABLE_STEPS as f32
    }
    /// Point at arc length `s` metres.
    pub fn point_at_length(&self, s: f32) -> Vec3 {
        self.eval(self.t_at_length(s))
    }
    /// The part of the curve between global parameters `t0` and `t1` (clamped to the curve;
    /// empty unless `t1 > t0`), as cubic pieces cut exactly from this curve's (De Casteljau
    /// subdivision), one per piece of this curve it touches.
    pub fn section(&self, t0: f32, t1: f32) -> Vec<[Vec3; 4]> {
        let n = self.pieces.len() as f32;
        let (t0, t1) = (t0.clamp(0.0, n), t1.clamp(0.0, n));
        let mut out = Vec::new();
        if t1 - t0 <= 1e-6 {
            return out;
        }
        let first = (t0.floor() as usize).min(self.pieces.len() - 1);
        for (i, piece) in self.pieces.iter().enumerate().skip(first) {
            let (a, b) = ((t0 - i as f32).max(0.0), (t1 - i as f32).min(1.0));
            if b - a <= 1e-6 {
                if b <= 0.0 {
                    break;
                }
                continue;
            }
            // [0, b] first, then [a, b] as the part of it after a / b.
            let (left, _) = split(piece, b);
            let (_, mid) = split(&left, a / b);
            out.push(mid);
        }
        out
    }
    /// The point of the curve nearest to `point`: its arc length from the start (metres, the
    /// table's, so [`point_at_length`](Self::point_at_length) returns that point) and its
    /// distance to `point` (metres). Of several equally near points the first wins. Scans the
    /// table's samples (1/32 of a piece), then refines between the two samples around the best
    /// by golden-section search.
    pub fn nearest_length(&self, point: Vec3) -> (f32, f32) {
        let samples = self.pieces.len() * TABLE_STEPS;
        if samples == 0 {
            return (0.0, self.eval(0.0).distance(point));
        }
        let step = 1.0 / TABLE_STEPS as f32;
        let d2 = |t: f32| self.eval(t).distance_squared(point);
        let (mut best_t, mut best) = (0.0f32, f32::INFINITY);
        for k in 0..=samples {
            let t = k as f32 * step;
            let d = d2(t);
            if d < best {
                (best_t, best) = (t, d);
            }
        }
        let top = self.pieces.len() as f32;
        let (mut lo, mut hi) = ((best_t - step).max(0.0), (best_t + step).min(top));
        const G: f32 = 0.618_034;
        let (mut x1, mut x2) = (hi - G * (hi - lo), lo + G * (hi - lo));
        let (mut f1, mut f2) = (d2(x1), d2(x2));
        for _ in 0..40 {
            if f1 <= f2 {
                hi = x2;
                (x2, f2) = (x1, f1);
                x1 = hi - G * (hi - lo);
                f1 = d2(x1);
            } else {
                lo = x1;
                (x1, f1) = (x2, f2);
                x2 = lo + G * (hi - lo);
                f2 = d2(x2);
            }
        }
        let t = 0.5 * (lo + hi);
        if d2(t) < best {
            (best_t, best) = (t, d2(t));
        }
        (self.length_at(best_t), best.sqrt())
    }
    /// Arc length at global parameter `t`.
    pub fn length_at(&self, t: f32) -> f32 {
        if self.arc.len() < 2 {
            return 0.0;
        }
        let x = (t.clamp(0.0, self.pieces.len() as f32) * TABLE_STEPS as f32)
            .min((self.arc.len() - 1) as f32);
        let k = (x.floor() as usize).min(self.arc.len() - 2);
        self.arc[k] + (self.arc[k + 1] - self.arc[k]) * (x - k as f32)
    }
}

/// Fits a C1 composite cubic through `keys` (Catmull–Rom-style tangents with equal handle
/// lengths on both sides of each join). `start_tangent` (unless zero) fixes the direction at the first key
/// (a replan continues the creature's heading); `scale[i]` shrinks the handles at key `i`
/// (1 = full, 0 = a corner with zero speed, still C1).
pub fn fit_through(keys: &[Vec3], start_tangent: Vec3, scale: &[f32]) -> Bezier {
    if keys.len() < 2 {
        let p = keys.first().copied().unwrap_or(Vec3::ZERO);
        return Bezier::new(vec![[p; 4]]);
    }
    let n = keys.len();
    let mut handle = vec![Vec3::ZERO; n];
    for i in 0..n {
        let prev = if i > 0 {
            keys[i].distance(keys[i - 1])
        } else {
            f32::INFINITY
        };
        let next = if i + 1 < n {
            keys[i + 1].distance(keys[i])
        } else {
            f32::INFINITY
        };
        let len = prev.min(next) / 3.0;
        let dir = if i == 0 {
            if start_tangent != Vec3::ZERO {
                start_tangent.normalize_or_zero()
            } else {
                (keys[1] - keys[0]).normalize_or_zero()
            }
        } else if i + 1 == n {
            (keys[i] - keys[i - 1]).normalize_or_zero()
        } else {
            (keys[i + 1] - keys[i - 1]).normalize_or_zero()
        };
        handle[i] = dir * len * scale.get(i).copied().unwrap_or(1.0);
    }
    let pieces = (0..n - 1)
        .map(|i| {
            [
                keys[i],
                keys[i] + handle[i],
                keys[i + 1] - handle[i + 1],
                keys[i + 1],
            ]
        })
        .collect();
    Bezier::new(pieces)
}

/// Ramer–Douglas–Peucker simplification of `pts[a..=b]`: indices kept (ends included) so no
/// dropped point is farther than `tol` from the simplified line.
pub fn simplify(pts: &[Vec3], a: usize, b: usize, tol: f32, keep: &mut Vec<usize>) {
    let mut stack = vec![(a, b)];
    let mut marks = vec![false; b + 1 - a];
    marks[0] = true;
    marks[b - a] = true;
    while let Some((i, j)) = stack.pop() {
        if j <= i + 1 {
            continue;
        }
        let (p, q) = (pts[i], pts[j]);
        let d = q - p;
        let (mut far, mut at) = (0.0f32, i);
        for (k, &x) in pts.iter().enumerate().take(j).skip(i + 1) {
            let t = if d.length_squared() > 0.0 {
                ((x - p).dot(d) / d.length_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let e = x.distance(p + d * t);
            if e > far {
                far = e;
                at = k;
            }
        }
        if far > tol {
            marks[at - a] = true;
            stack.push((i, at));
            stack.push((at, j));
        }
    }
    keep.extend(
        marks
            .iter()
            .enumerate()
            .filter(|(_, m)| **m)
            .map(|(k, _)| a + k),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fitted_curve_interpolates_keys_and_is_c1_at_joins() {
        let keys = [
            Vec3::ZERO,
            Vec3::new(10.0, 2.0, 0.0),
            Vec3::new(15.0, 2.0, 8.0),
            Vec3::new(30.0, 0.0, 8.0),
        ];
        let c = fit_through(&keys, Vec3::ZERO, &[1.0; 4]);
        for (i, k) in keys.iter().enumerate() {
            assert!(c.eval(i as f32).distance(*k) < 1e-5);
        }
        for i in 1..3 {
            let left = derivative(&c.pieces()[i - 1], 1.0);
            let right = derivative(&c.pieces()[i], 0.0);
            assert!(left.distance(right) < 1e-4, "join {i}: {left} vs {right}");
        }
    }

    #[test]
    fn start_tangent_is_respected() {
        let keys = [Vec3::ZERO, Vec3::new(10.0, 0.0, 0.0)];
        let c = fit_through(&keys, Vec3::Z, &[1.0; 2]);
        assert!(c.tangent(0.0).normalize().distance(Vec3::Z) < 1e-5);
    }

    #[test]
    fn arc_length_playback_is_constant_speed() {
        let c = fit_through(
            &[
                Vec3::ZERO,
                Vec3::new(10.0, 5.0, 0.0),
                Vec3::new(20.0, 0.0, 3.0),
            ],
            Vec3::ZERO,
            &[1.0; 3],
        );
        let n = 50;
        let step = c.length() / n as f32;
        for k in 0..n {
            let a = c.point_at_length(k as f32 * step);
            let b = c.point_at_length((k + 1) as f32 * step);
            assert!((a.distance(b) - step).abs() < 0.02 * step, "step {k}");
        }
        assert!((c.length_at(c.t_at_length(7.0)) - 7.0).abs() < 1e-3);
    }

    #[test]
    fn simplify_keeps_corners_and_drops_collinear_points() {
        let pts: Vec<Vec3> = (0..10)
            .map(|i| Vec3::new(i as f32, 0.0, 0.0))
            .chain((1..10).map(|i| Vec3::new(9.0, 0.0, i as f32)))
            .collect();
        let mut keep = Vec::new();
        simplify(&pts, 0, pts.len() - 1, 0.1, &mut keep);
        assert_eq!(keep, vec![0, 9, 18]);
    }

    #[test]
    fn a_section_traces_the_same_points_and_nearest_finds_them_back() {
        let c = fit_through(
            &[
                Vec3::ZERO,
                Vec3::new(10.0, 5.0, 0.0),
                Vec3::new(20.0, 0.0, 3.0),
                Vec3::new(25.0, 4.0, -6.0),
            ],
            Vec3::Z,
            &[1.0, 0.5, 1.0, 1.0],
        );
        for (t0, t1) in [
            (0.3f32, 2.6f32),
            (1.0, 2.0),
            (0.0, 3.0),
            (2.2, 2.9),
            (0.5, 0.5),
        ] {
            let s = Bezier::new(c.section(t0, t1));
            if t1 <= t0 {
                assert!(c.section(t0, t1).is_empty());
                continue;
            }
            assert_eq!(s.piece_count(), (t1.ceil() - t0.floor()) as usize);
            assert!(s.eval(0.0).distance(c.eval(t0)) < 1e-4);
            assert!(s.eval(s.piece_count() as f32).distance(c.eval(t1)) < 1e-4);
            for k in 0..=50 {
                let p = s.eval(k as f32 / 50.0 * s.piece_count() as f32);
                let (at, d) = c.nearest_length(p);
                assert!(d < 1e-3, "{t0}..{t1} sample {k}: {d}");
                assert!(c.point_at_length(at).distance(p) < 1e-3);
            }
            let expect = c.length_at(t1) - c.length_at(t0);
            assert!((s.length() - expect).abs() < 1e-2 * expect.max(1.0));
        }
        // Off the curve: the distance is to the nearest point, not more.
        let p = c.eval(1.4) + Vec3::Y * 0.5;
        let (_, d) = c.nearest_length(p);
        assert!(d <= 0.5 + 1e-4 && d > 0.3, "{d}");
        // Of two equally near points (a straight line's ends seen from its middle), the first.
        let line = Bezier::new(vec![[Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::X * 3.0]]);
        let (at, d) = line.nearest_length(Vec3::new(1.5, 0.0, 0.0));
        assert!((at - 1.5).abs() < 1e-3 && d < 1e-3);
        let (at, _) = Bezier::new(vec![[Vec3::ZERO, Vec3::Y, Vec3::Y, Vec3::ZERO]])
            .nearest_length(Vec3::new(0.0, -1.0, 0.0));
        assert!(at < 1e-3, "{at}");
    }
}
