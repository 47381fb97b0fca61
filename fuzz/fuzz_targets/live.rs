//! A live world driven by a byte-coded sequence of chunk updates and removals (junk geometry
//! included: NaN, huge, degenerate, bad labels), obstacle changes, point and segment queries
//! and plans. Checks: nothing panics, every published octree is valid, and the world's scene
//! equals a full bake of its chunks at the end.
#![no_main]
use dragonpath::live::{World, WorldParams};
use dragonpath::plan::{PlanRequest, StoryStep, UserPose, plan_with};
use dragonpath::runtime::SceneSource;
use dragonpath::scene::SceneMesh;
use dragonpath::scene::obstacle::Obstacle;
use glam::{Quat, Vec3};
use libfuzzer_sys::fuzz_target;

struct Input<'a>(&'a [u8]);
impl Input<'_> {
    fn u8(&mut self) -> u8 {
        let (h, t) = self
            .0
            .split_first()
            .map(|(h, t)| (*h, t))
            .unwrap_or((0, &[]));
        self.0 = t;
        h
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    /// Mostly a coordinate inside the world, sometimes raw bits (NaN, inf, huge).
    fn f32(&mut self) -> f32 {
        if self.u8() < 230 {
            (self.u8() as f32 - 128.0) * 0.15
        } else {
            f32::from_bits(self.u32())
        }
    }
    fn v3(&mut self) -> Vec3 {
        Vec3::new(self.f32(), self.f32().abs() * 0.5, self.f32())
    }
}

fuzz_target!(|data: &[u8]| {
    let mut inp = Input(data);
    let mut p = WorldParams::new((Vec3::new(-16.0, -1.0, -16.0), Vec3::new(16.0, 15.0, 16.0)));
    p.min_voxel = 1.0;
    p.max_leaf = 8.0;
    p.clearance = 0.5;
    p.ceiling_y = 12.0;
    let w = World::new(p).unwrap();
    for _ in 0..24 {
        if inp.0.is_empty() {
            break;
        }
        match inp.u8() % 8 {
            0 | 1 | 2 => {
                let id = u64::from(inp.u8() % 6);
                let nv = (inp.u8() % 16) as usize;
                let nt = (inp.u8() % 12) as usize;
                let vertices: Vec<Vec3> = (0..nv).map(|_| inp.v3()).collect();
                let triangles: Vec<[u32; 3]> = (0..nt)
                    .map(|_| {
                        let m = nv.max(1) as u32 + u32::from(inp.u8() == 0);
                        [
                            u32::from(inp.u8()) % m,
                            u32::from(inp.u8()) % m,
                            u32::from(inp.u8()) % m,
                        ]
                    })
                    .collect();
                let labels: Vec<u8> = if inp.u8() & 1 == 0 {
                    Vec::new()
                } else {
                    (0..nt)
                        .map(|_| match inp.u8() % 10 {
                            9 => 255,
                            8 => 7,
                            k => k % 7,
                        })
                        .collect()
                };
                let _ = w.update_chunk(
                    id,
                    SceneMesh {
                        vertices,
                        triangles,
                        labels,
                    },
                );
            }
            3 => {
                let _ = w.remove_chunk(u64::from(inp.u8() % 6));
            }
            4 => {
                let id = u64::from(inp.u8() % 4);
                let (a, b, r) = (inp.v3(), inp.v3(), inp.f32());
                let o = match inp.u8() % 3 {
                    0 => Obstacle::Sphere {
                        center: a,
                        radius: r,
                    },
                    1 => Obstacle::Capsule { a, b, radius: r },
                    _ => Obstacle::Box {
                        center: a,
                        half: b,
                        rotation: Quat::from_xyzw(inp.f32(), inp.f32(), inp.f32(), inp.f32()),
                    },
                };
                let _ = w.set_obstacle(id, o);
            }
            5 => {
                let _ = w.remove_obstacle(u64::from(inp.u8() % 4));
            }
            6 => {
                let s = w.scene();
                let (a, b) = (inp.v3(), inp.v3());
                if let Some(q) = s.scene.query_point(a, inp.f32().abs().min(4.0)) {
                    assert!(q.clearance >= 0.0);
                }
                if let Some(h) = s.scene.first_solid_on_segment(a, b) {
                    assert!(s.scene.octree().is_solid(h.leaf));
                }
            }
            _ => {
                let snap = w.snapshot();
                let pose = UserPose::looking(
                    Vec3::new(inp.f32(), 1.6, inp.f32()),
                    inp.f32() * 10.0,
                    -10.0,
                );
                let mut req = PlanRequest::new(pose, vec![StoryStep::new("sit")]);
                req.obstacles = snap.obstacles.to_vec();
                req.params.max_iterations = 40;
                let _ = plan_with(&snap.scene.scene, snap.scene.prepared(), &req, None);
            }
        }
    }
    let s = w.scene();
    assert!(
        s.scene == w.full_bake().unwrap(),
        "the live scene differs from a full bake"
    );
});
