use dragonpath::plan::*;
use std::time::Instant;
fn main() {
    let (soup, layout) = dragonpath::bake::procedural::generate_with_layout(
        dragonpath::bake::procedural::Preset::Campus,
        1,
    );
    let scene = dragonpath::bake::bake(&soup, &Default::default(), None).unwrap();
    let prep = Prepared::new(&scene);
    let eye = glam::Vec3::new(-41.0, layout.ground_height(-41.0, 94.0) + 1.7, 94.0);
    let pose = UserPose::looking(eye, 90.0, 5.0);
    for _ in 0..3 {
        let t = Instant::now();
        let m = visibility::DepthMap::render_tiled(&scene, &prep, &pose, 320);
        let a = t.elapsed();
        let t = Instant::now();
        let _m2 = visibility::DepthMap::render(&scene, &pose, 320);
        let b = t.elapsed();
        let t = Instant::now();
        let v = vec![f32::NAN; scene.octree().leaf_count()];
        let c = t.elapsed();
        let params = PlanParams::default();
        let viewers = [pose];
        let t = Instant::now();
        let f = cost::CostField::new(&scene, &prep, &params, &viewers);
        let d = t.elapsed();
        let t = Instant::now();
        let cands =
            anneal::Candidates::new(&f, &prep.surface, &prep.surface_centers, &prep.surface_grid);
        let e = t.elapsed();
        println!(
            "tiled {a:?} full {b:?} alloc {c:?} field {d:?} cands {e:?} ({} / {}) {}",
            cands.all.len(),
            cands.in_view.len(),
            m.frustum().near + v[0]
        );
    }
}
