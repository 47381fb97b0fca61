//! The user's head pose and view frustum.

use glam::{Quat, Vec3};

/// HoloLens 2 vertical field of view, degrees (about 43° × 29° of holographic view).
pub const HOLOLENS2_VFOV_DEG: f32 = 29.0;
/// HoloLens 2 aspect ratio of the frustum (tan of half-angles, 43° / 29°).
pub const HOLOLENS2_ASPECT: f32 = 1.52;
/// Eye height of a standing user above the ground, metres: where the demo, the benchmarks and
/// the tests put a user's eye.
pub const EYE_HEIGHT: f32 = 1.7;

/// Where the user is and looks. The camera looks along its local −Z with +Y up (the glTF
/// camera convention), in the scene frame (metres, right-handed, +Y up).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct UserPose {
    /// Eye position, metres.
    pub eye: Vec3,
    /// Head orientation (unit quaternion).
    pub orientation: Quat,
    /// Vertical field of view, degrees, in (0, 180).
    pub vfov_deg: f32,
    /// Width / height of the view (ratio of tangents of the half-angles).
    pub aspect: f32,
    /// Near plane, metres.
    pub near: f32,
    /// Far plane, metres.
    pub far: f32,
}

impl UserPose {
    /// A HoloLens 2 pose at `eye` turned `yaw_deg` about +Y (0 looks along −Z, 90 along −X)
    /// and tilted `pitch_deg` up.
    pub fn looking(eye: Vec3, yaw_deg: f32, pitch_deg: f32) -> Self {
        UserPose {
            eye,
            orientation: Quat::from_rotation_y(yaw_deg.to_radians())
                * Quat::from_rotation_x(pitch_deg.to_radians()),
            vfov_deg: HOLOLENS2_VFOV_DEG,
            aspect: HOLOLENS2_ASPECT,
            near: 0.1,
            far: 500.0,
        }
    }
    /// The pose with its view cone widened by `margin_deg` on every side (for users expected
    /// to turn their head); the vertical field of view stays below 179°.
    pub fn widened(&self, margin_deg: f32) -> UserPose {
        if margin_deg <= 0.0 {
            return *self;
        }
        let half_v = (self.vfov_deg * 0.5).to_radians();
        let half_h = (half_v.tan() * self.aspect).atan();
        let m = margin_deg.to_radians();
        let limit = 89.5f32.to_radians();
        let (v, h) = ((half_v + m).min(limit), (half_h + m).min(limit));
        UserPose {
            vfov_deg: 2.0 * v.to_degrees(),
            aspect: h.tan() / v.tan(),
            ..*self
        }
    }
    /// Unit view direction.
    pub fn forward(&self) -> Vec3 {
        self.orientation * Vec3::NEG_Z
    }
    /// Checks finiteness and ranges.
    pub fn validate(&self) -> Result<(), String> {
        if !self.eye.is_finite() {
            return Err(format!("eye {} is not finite", self.eye));
        }
        if !(self.orientation.is_finite() && (self.orientation.length() - 1.0).abs() < 1e-3) {
            return Err(format!(
                "orientation {} is not a unit quaternion",
                self.orientation
            ));
        }
        if !(self.vfov_deg > 0.0 && self.vfov_deg < 179.0) {
            return Err(format!(
                "vertical field of view {}° must be in (0, 179)",
                self.vfov_deg
            ));
        }
        if !(self.aspect.is_finite() && self.aspect > 0.05 && self.aspect < 20.0) {
            return Err(format!("aspect {} must be in (0.05, 20)", self.aspect));
        }
        if !(self.near.is_finite()
            && self.near > 0.0
            && self.far.is_finite()
            && self.far > self.near)
        {
            return Err(format!(
                "near {} / far {} must satisfy 0 < near < far",
                self.near, self.far
            ));
        }
        Ok(())
    }
    /// The camera-space transform and tangents of this pose.
    pub fn frustum(&self) -> Frustum {
        let tan_v = (self.vfov_deg.to_radians() * 0.5).tan();
        Frustum {
            eye: self.eye,
            inv: self.orientation.conjugate(),
            tan_h: tan_v * self.aspect,
            tan_v,
            near: self.near,
            far: self.far,
        }
    }
}

/// Precomputed view frustum of a pose.
#[derive(Clone, Copy, Debug)]
pub struct Frustum {
    /// Eye position, metres.
    pub eye: Vec3,
    /// World → camera rotation.
    pub inv: Quat,
    /// Tangent of the horizontal half-angle.
    pub tan_h: f32,
    /// Tangent of the vertical half-angle.
    pub tan_v: f32,
    /// Near plane, metres.
    pub near: f32,
    /// Far plane, metres.
    pub far: f32,
}

impl Frustum {
    /// Camera-space position (x right, y up, z = forward depth, metres).
    #[inline]
    pub fn to_camera(&self, p: Vec3) -> Vec3 {
        let l = self.inv * (p - self.eye);
        Vec3::new(l.x, l.y, -l.z)
    }
    /// Normalised screen coordinates in `[-1, 1]²` (x right, y up) and depth, if in front.
    #[inline]
    pub fn project(&self, p: Vec3) -> Option<(f32, f32, f32)> {
        let c = self.to_camera(p);
        (c.z > 1e-6).then(|| (c.x / (c.z * self.tan_h), c.y / (c.z * self.tan_v), c.z))
    }
    /// `true` if `p` lies inside the frustum.
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        match self.project(p) {
            Some((x, y, z)) => z >= self.near && z <= self.far && x.abs() <= 1.0 && y.abs() <= 1.0,
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_zero_looks_down_negative_z_and_frustum_is_hololens_sized() {
        let p = UserPose::looking(Vec3::new(0.0, 1.7, 0.0), 0.0, 0.0);
        assert!(p.forward().distance(Vec3::NEG_Z) < 1e-6);
        let f = p.frustum();
        assert!(f.contains(Vec3::new(0.0, 1.7, -10.0)));
        assert!(!f.contains(Vec3::new(0.0, 1.7, 10.0)));
        // 14.5° up is the top edge: 13° is in, 16° is out.
        let at = |deg: f32| Vec3::new(0.0, 1.7 + 10.0 * deg.to_radians().tan(), -10.0);
        assert!(f.contains(at(13.0)) && !f.contains(at(16.0)));
        let q = UserPose::looking(Vec3::ZERO, 90.0, 0.0);
        assert!(q.forward().distance(Vec3::NEG_X) < 1e-6);
    }
}
