//! A labelled triangle soup: what the importers and generators produce and the voxelizer eats.

use crate::bake::BakeError;
use crate::scene::{LabelId, LabelSet};
use glam::{Mat4, Vec3};

/// Most triangles one bake accepts.
pub const MAX_TRIANGLES: usize = 1 << 24;
/// Most vertices one bake accepts.
pub const MAX_VERTICES: usize = 1 << 25;

/// Triangles with one semantic label each, in the scene frame (metres, right-handed, +Y up).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleSoup {
    /// Vertex positions, metres.
    pub vertices: Vec<Vec3>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
    /// Label id per triangle, into `label_set`.
    pub labels: Vec<LabelId>,
    /// The labels the ids refer to.
    pub label_set: LabelSet,
    /// Where the soup is on Earth (its frame x east, y up, z south), if its source said; a bake
    /// records it in the scene.
    pub geo: Option<crate::scene::GeoFrame>,
}

impl TriangleSoup {
    /// An empty soup with the built-in labels.
    pub fn new() -> Self {
        Self::default()
    }
    /// Id of a label by name, adding it if new.
    pub fn label(&mut self, name: &str) -> Result<LabelId, BakeError> {
        self.label_set.get_or_add(name).map_err(BakeError::Invalid)
    }
    /// Id of a built-in label (panics on an unknown name: only for the fixed built-ins).
    pub fn builtin(&self, name: &str) -> LabelId {
        self.label_set.id(name).expect("built-in label")
    }
    /// Appends one vertex and returns its index.
    pub fn vertex(&mut self, p: Vec3) -> u32 {
        self.vertices.push(p);
        (self.vertices.len() - 1) as u32
    }
    /// Appends a triangle over existing vertices.
    pub fn tri(&mut self, a: u32, b: u32, c: u32, label: LabelId) {
        self.triangles.push([a, b, c]);
        self.labels.push(label);
    }
    /// Appends a triangle with new vertices.
    pub fn push_triangle(&mut self, a: Vec3, b: Vec3, c: Vec3, label: LabelId) {
        let i = self.vertex(a);
        self.vertex(b);
        self.vertex(c);
        self.tri(i, i + 1, i + 2, label);
    }
    /// Appends a quad `a b c d` (counter-clockwise seen from its front) as two triangles.
    pub fn push_quad(&mut self, a: Vec3, b: Vec3, c: Vec3, d: Vec3, label: LabelId) {
        let i = self.vertex(a);
        self.vertex(b);
        self.vertex(c);
        self.vertex(d);
        self.tri(i, i + 1, i + 2, label);
        self.tri(i, i + 2, i + 3, label);
    }
    /// Appends the six faces of an axis-aligned box.
    pub fn push_box(&mut self, min: Vec3, max: Vec3, label: LabelId) {
        let c = |x: bool, y: bool, z: bool| {
            Vec3::new(
                if x { max.x } else { min.x },
                if y { max.y } else { min.y },
                if z { max.z } else { min.z },
            )
        };
        let (f, t) = (false, true);
        self.push_quad(c(f, f, f), c(f, f, t), c(f, t, t), c(f, t, f), label); // -x
        self.push_quad(c(t, f, f), c(t, t, f), c(t, t, t), c(t, f, t), label); // +x
        self.push_quad(c(f, f, f), c(t, f, f), c(t, f, t), c(f, f, t), label); // -y
        self.push_quad(c(f, t, f), c(f, t, t), c(t, t, t), c(t, t, f), label); // +y
        self.push_quad(c(f, f, f), c(f, t, f), c(t, t, f), c(t, f, f), label); // -z
        self.push_quad(c(f, f, t), c(t, f, t), c(t, t, t), c(f, t, t), label); // +z
    }
    /// Appends a closed low-poly ellipsoid (UV sphere with `seg` segments, `seg / 2` rings).
    pub fn push_ellipsoid(&mut self, center: Vec3, radii: Vec3, seg: u32, label: LabelId) {
        let rings = (seg / 2).max(2);
        let seg = seg.max(3);
        let base = self.vertices.len() as u32;
        self.vertex(center + Vec3::new(0.0, radii.y, 0.0));
        for r in 1..rings {
            let phi = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..seg {
                let th = std::f32::consts::TAU * s as f32 / seg as f32;
                let d = Vec3::new(phi.sin() * th.cos(), phi.cos(), phi.sin() * th.sin());
                self.vertex(center + d * radii);
            }
        }
        let bottom = self.vertex(center - Vec3::new(0.0, radii.y, 0.0));
        let at = |r: u32, s: u32| base + 1 + (r - 1) * seg + (s % seg);
        for s in 0..seg {
            self.tri(base, at(1, s + 1), at(1, s), label);
            self.tri(bottom, at(rings - 1, s), at(rings - 1, s + 1), label);
        }
        for r in 1..rings - 1 {
            for s in 0..seg {
                self.tri(at(r, s), at(r, s + 1), at(r + 1, s + 1), label);
                self.tri(at(r, s), at(r + 1, s + 1), at(r + 1, s), label);
            }
        }
    }
    /// Appends another soup, mapping its labels by name into this soup's label set.
    pub fn merge(&mut self, other: &TriangleSoup) -> Result<(), BakeError> {
        let map: Vec<LabelId> = other
            .label_set
            .names()
            .iter()
            .map(|n| self.label(n))
            .collect::<Result<_, _>>()?;
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + base)));
        self.labels
            .extend(other.labels.iter().map(|&l| map[l as usize]));
        Ok(())
    }
    /// Applies an affine transform to every vertex.
    pub fn transform(&mut self, m: Mat4) {
        for v in &mut self.vertices {
            *v = m.transform_point3(*v);
        }
    }
    /// Bounds of the vertices, or `None` if empty.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.vertices.first()?;
        Some(
            self.vertices
                .iter()
                .fold((first, first), |(lo, hi), v| (lo.min(*v), hi.max(*v))),
        )
    }
    /// Checks sizes, indices, labels and that every vertex is finite.
    pub fn validate(&self) -> Result<(), BakeError> {
        if self.triangles.len() > MAX_TRIANGLES {
            return Err(BakeError::Limit {
                what: "triangle count",
                value: self.triangles.len() as u64,
                max: MAX_TRIANGLES as u64,
            });
        }
        if self.vertices.len() > MAX_VERTICES {
            return Err(BakeError::Limit {
                what: "vertex count",
                value: self.vertices.len() as u64,
                max: MAX_VERTICES as u64,
            });
        }
        if self.labels.len() != self.triangles.len() {
            return Err(BakeError::Invalid(format!(
                "{} labels for {} triangles",
                self.labels.len(),
                self.triangles.len()
            )));
        }
        let nv = self.vertices.len() as u32;
        if let Some(t) = self
            .triangles
            .iter()
            .position(|t| t.iter().any(|&i| i >= nv))
        {
            return Err(BakeError::Invalid(format!(
                "triangle {t} refers to vertex {:?} of {nv}",
                self.triangles[t]
            )));
        }
        if let Some(i) = self.vertices.iter().position(|v| !v.is_finite()) {
            return Err(BakeError::Invalid(format!(
                "vertex {i} is not finite: {}",
                self.vertices[i]
            )));
        }
        let nl = self.label_set.len();
        if let Some(t) = self.labels.iter().position(|&l| l as usize >= nl) {
            return Err(BakeError::Invalid(format!(
                "triangle {t} has label id {} of {nl}",
                self.labels[t]
            )));
        }
        Ok(())
    }
}
