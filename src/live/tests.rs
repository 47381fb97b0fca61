use super::*;
use crate::bake::procedural::{Preset, generate};
use crate::bake::{BakeParams, bake_on};
use crate::scene::LeafId;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};

/// The world's parameters for a soup: its bounds, 1 m voxels, leaves up to 8 m.
fn params_for(soup: &TriangleSoup) -> WorldParams {
    params_with(soup, 1.0, 8.0, 1.0)
}

/// The world's parameters for a soup: its bounds, `voxel` m voxels, leaves up to `max_leaf`
/// m, a clearance of `clearance` m.
fn params_with(soup: &TriangleSoup, voxel: f32, max_leaf: f32, clearance: f32) -> WorldParams {
    let (lo, hi) = soup.bounds().unwrap();
    let mut p = WorldParams::new((lo - Vec3::new(0.0, 0.375, 0.0), hi));
    p.min_voxel = voxel;
    p.max_leaf = max_leaf;
    p.clearance = clearance;
    p.ceiling_y = hi.y + 10.0;
    p
}

/// A full bake of the chunks concatenated in id order, on the world's grid.
fn full_bake(w: &World, chunks: &BTreeMap<ChunkId, SceneMesh>) -> Scene {
    let mut soup = TriangleSoup::new();
    soup.label_set = w.params.labels.clone();
    for m in chunks.values() {
        let base = soup.vertices.len() as u32;
        soup.vertices.extend_from_slice(&m.vertices);
        soup.triangles
            .extend(m.triangles.iter().map(|t| t.map(|v| v + base)));
        soup.labels.extend_from_slice(&m.labels);
    }
    let bp: BakeParams = w.params.bake_params();
    bake_on(&soup, &bp, w.grid, w.params.ceiling_y, None).unwrap()
}

/// Says where two scenes first differ (leaf arrays, adjacency, compatibility, mesh).
fn diff(a: &Scene, b: &Scene) -> Option<String> {
    let (x, y) = (a.octree(), b.octree());
    if x.keys != y.keys {
        let i = x.keys.iter().zip(&y.keys).position(|(p, q)| p != q);
        return Some(format!(
            "keys differ ({} vs {} leaves, first at {i:?})",
            x.keys.len(),
            y.keys.len()
        ));
    }
    for (name, p, q) in [
        ("flags", &x.flags, &y.flags),
        ("labels", &x.labels, &y.labels),
    ] {
        if let Some(i) = p.iter().zip(q).position(|(u, v)| u != v) {
            return Some(format!(
                "{name} differ at leaf {i} ({:?}, level {}): {} vs {}",
                x.leaf_cells(i as LeafId),
                x.leaf_level(i as LeafId),
                p[i],
                q[i]
            ));
        }
    }
    if x.adj_offsets != y.adj_offsets || x.adj != y.adj {
        let i = (0..x.leaf_count() as LeafId).find(|&i| x.neighbours(i) != y.neighbours(i));
        return Some(format!("adjacency differs, first at leaf {i:?}"));
    }
    if a.compat != b.compat {
        let na = a.actions().len();
        let i = a
            .compat
            .iter()
            .zip(&b.compat)
            .position(|(u, v)| u != v)
            .unwrap()
            / na;
        return Some(format!(
            "compatibility differs at leaf {i} ({:?}): {:?} vs {:?}",
            x.leaf_cells(i as LeafId),
            &a.compat[i * na..(i + 1) * na],
            &b.compat[i * na..(i + 1) * na]
        ));
    }
    if a.mesh() != b.mesh() {
        return Some("meshes differ".into());
    }
    (a != b).then(|| "scenes differ elsewhere".into())
}

/// ±`amp` metres of noise on every vertex (a spatial map "improving" a chunk).
fn jitter(m: &SceneMesh, rng: &mut impl rand::Rng, amp: f32) -> SceneMesh {
    let mut m = m.clone();
    for v in &mut m.vertices {
        *v += Vec3::new(
            rng.random_range(-amp..amp),
            rng.random_range(-amp..amp),
            rng.random_range(-amp..amp),
        );
    }
    m
}

#[test]
fn a_world_after_chunks_in_any_order_equals_a_full_bake_leaf_for_leaf() {
    let (mut runs, mut equal) = (0, 0);
    // 1 m voxels with leaves up to 8 m (three levels above the rebuilt unit), and 0.5 m
    // voxels with leaves up to 2 m and a clearance of 1.5 m (3 cells: the bucketed clearance
    // search reaches past its own bucket).
    for (seed, voxel, max_leaf, clearance) in [
        (1u64, 1.0, 8.0, 1.0),
        (2, 1.0, 8.0, 1.0),
        (3, 1.0, 8.0, 1.0),
        (4, 0.5, 2.0, 1.5),
    ] {
        let soup = generate(Preset::Small, seed);
        let w = World::new(params_with(&soup, voxel, max_leaf, clearance)).unwrap();
        let all = chunk_soup(&soup, 8.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut order: Vec<usize> = (0..all.len()).collect();
        order.shuffle(&mut rng);
        let mut now: BTreeMap<ChunkId, SceneMesh> = BTreeMap::new();
        for (step, &k) in order.iter().enumerate() {
            let (id, m) = &all[k];
            w.update_chunk(*id, m.clone()).unwrap();
            now.insert(*id, m.clone());
            // Re-send an earlier chunk with noise, or take one away and bring it back later.
            if step % 3 == 1 {
                let ids: Vec<ChunkId> = now.keys().copied().collect();
                let j = ids[rng.random_range(0..ids.len())];
                let noisy = jitter(&now[&j], &mut rng, 0.02);
                w.update_chunk(j, noisy.clone()).unwrap();
                now.insert(j, noisy);
            }
            if step % 7 == 3 {
                let ids: Vec<ChunkId> = now.keys().copied().collect();
                let j = ids[rng.random_range(0..ids.len())];
                assert!(w.remove_chunk(j).is_some());
                now.remove(&j);
            }
            if step % 17 == 16 || step + 1 == order.len() {
                runs += 1;
                let d = diff(&w.scene().scene, &full_bake(&w, &now));
                assert!(w.full_bake().unwrap() == full_bake(&w, &now));
                assert!(
                    d.is_none(),
                    "seed {seed}, after {} updates: {}",
                    step + 1,
                    d.unwrap()
                );
                equal += 1;
            }
        }
        assert_eq!(w.chunk_ids(), now.keys().copied().collect::<Vec<_>>());
    }
    assert_eq!(equal, runs);
    assert!(runs >= 12, "{runs} comparisons");
}

/// Order-sensitive fingerprint of everything a planner reads from a scene.
fn fingerprint(s: &Scene) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    let o = s.octree();
    (
        &o.keys,
        &o.flags,
        &o.labels,
        &o.adj_offsets,
        &o.adj,
        &s.compat,
    )
        .hash(&mut h);
    s.mesh().triangles.hash(&mut h);
    h.finish()
}

/// 10,000 chunk updates (`DP_LIVE_STRESS_UPDATES` to change) on one thread while two replan
/// services plan on the world, a third thread checks every snapshot it takes against the
/// fingerprint recorded when that version was published, and a fourth moves obstacles and
/// queries points. Guards: no deadlock, no snapshot that is not exactly a published scene,
/// every snapshot a valid octree, and the final scene equal to a full bake.
#[test]
fn updates_interleaved_with_replans_on_four_threads_never_show_a_half_updated_scene() {
    use crate::plan::{StoryStep, UserPose};
    use crate::runtime::{JobState, ReplanInput, ReplanService, SceneSource};
    use std::collections::HashMap;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::time::Duration;

    let updates: usize = std::env::var("DP_LIVE_STRESS_UPDATES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    let soup = generate(Preset::Small, 4);
    let mut p = params_for(&soup);
    p.min_voxel = 2.0;
    p.max_leaf = 16.0;
    let world = Arc::new(World::new(p).unwrap());
    let all = chunk_soup(&soup, 16.0);
    let mut ms = Vec::new();
    for (id, m) in &all {
        ms.push(world.update_chunk(*id, m.clone()).unwrap().ms);
    }
    ms.sort_by(f64::total_cmp);
    eprintln!(
        "{} chunks, {} leaves; first arrival p50 {:.2} ms, max {:.2} ms",
        all.len(),
        world.scene().scene.octree().leaf_count(),
        ms[ms.len() / 2],
        ms[ms.len() - 1]
    );
    let published: Arc<Mutex<HashMap<u64, u64>>> = Arc::new(Mutex::new(HashMap::new()));
    {
        let (s, v) = world.versioned_scene();
        published.lock().insert(v, fingerprint(&s.scene));
    }
    let done = Arc::new(AtomicBool::new(false));
    let checked = Arc::new(AtomicUsize::new(0));
    let plans = Arc::new(AtomicUsize::new(0));
    let (lo, hi) = soup.bounds().unwrap();
    let centre = (lo + hi) * 0.5;
    // Above the campus's south edge, looking north and down over it.
    let pose = UserPose::looking(Vec3::new(centre.x, hi.y + 2.0, hi.z - 10.0), 0.0, -20.0);

    std::thread::scope(|sc| {
        // The updater: re-sends chunks with noise, or takes one away and brings it back.
        let (w, pubs, fin) = (world.clone(), published.clone(), done.clone());
        let all = &all;
        sc.spawn(move || {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
            let mut present: Vec<bool> = vec![true; all.len()];
            for _ in 0..updates {
                let k = rng.random_range(0..all.len());
                let (id, m) = &all[k];
                if present[k] && rng.random_bool(0.2) {
                    w.remove_chunk(*id).unwrap();
                    present[k] = false;
                } else {
                    w.update_chunk(*id, jitter(m, &mut rng, 0.02)).unwrap();
                    present[k] = true;
                }
                let (s, v) = w.versioned_scene();
                pubs.lock().insert(v, fingerprint(&s.scene));
            }
            // End on exact geometry everywhere.
            for (id, m) in all {
                w.update_chunk(*id, m.clone()).unwrap();
                let (s, v) = w.versioned_scene();
                pubs.lock().insert(v, fingerprint(&s.scene));
            }
            fin.store(true, Ordering::Release);
        });
        // Two planners on the world.
        for seed in [1u64, 2] {
            let (w, fin, plans) = (world.clone(), done.clone(), plans.clone());
            sc.spawn(move || {
                let svc = ReplanService::with_source(w, None).unwrap();
                let story = Arc::new(vec![StoryStep::new("sit"), StoryStep::new("eat")]);
                let params = Arc::new(crate::plan::PlanParams {
                    seed,
                    ..Default::default()
                });
                while !fin.load(Ordering::Acquire) {
                    let t = svc.request(
                        ReplanInput {
                            viewers: vec![pose],
                            creature: None,
                            actions_done: 0,
                            handover: None,
                        },
                        story.clone(),
                        params.clone(),
                    );
                    let st = svc.wait(t, Duration::from_secs(120)).unwrap();
                    assert!(
                        st.is_final(),
                        "a replan did not finish in 2 minutes: {st:?}"
                    );
                    if let JobState::Done(_) = st {
                        plans.fetch_add(1, Ordering::Relaxed);
                    }
                }
            });
        }
        // A checker of snapshots.
        let (w, pubs, fin, checked) = (
            world.clone(),
            published.clone(),
            done.clone(),
            checked.clone(),
        );
        sc.spawn(move || {
            while !fin.load(Ordering::Acquire) {
                let snap = w.snapshot();
                let s = &snap.scene.scene;
                assert!(
                    crate::scene::octree::Octree::from_parts(
                        s.octree().clone().into_parts(),
                        s.labels().len()
                    )
                    .is_ok()
                );
                let fp = fingerprint(s);
                // The updater records a version right after publishing it: wait for it.
                let mut tries = 0;
                loop {
                    if let Some(&f) = pubs.lock().get(&snap.version.0) {
                        assert_eq!(
                            f, fp,
                            "version {} is not the scene published",
                            snap.version.0
                        );
                        break;
                    }
                    tries += 1;
                    assert!(tries < 10_000, "version {} never recorded", snap.version.0);
                    std::thread::sleep(Duration::from_micros(200));
                }
                checked.fetch_add(1, Ordering::Relaxed);
            }
        });
        // Obstacles and point queries.
        let (w, fin) = (world.clone(), done.clone());
        sc.spawn(move || {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
            while !fin.load(Ordering::Acquire) {
                let id = rng.random_range(0..12u64);
                let at = Vec3::new(
                    rng.random_range(lo.x..hi.x),
                    lo.y + 1.0,
                    rng.random_range(lo.z..hi.z),
                );
                if rng.random_bool(0.1) {
                    w.remove_obstacle(id);
                } else {
                    w.set_obstacle(
                        id,
                        Obstacle::Capsule {
                            a: at,
                            b: at + Vec3::Y * 1.8,
                            radius: 0.3,
                        },
                    )
                    .unwrap();
                }
                let s = w.scene();
                let _ = s.scene.query_point(at, 2.0);
            }
        });
    });
    assert!(
        checked.load(Ordering::Relaxed) > 10,
        "{checked:?} snapshots checked"
    );
    assert!(plans.load(Ordering::Relaxed) > 2, "{plans:?} plans");
    let now: BTreeMap<ChunkId, SceneMesh> = all.iter().cloned().collect();
    assert_eq!(diff(&world.scene().scene, &full_bake(&world, &now)), None);
}

#[test]
fn setting_an_obstacle_to_what_it_is_leaves_the_obstacle_version() {
    let soup = generate(Preset::Small, 1);
    let w = World::new(params_for(&soup)).unwrap();
    let ball = Obstacle::Sphere {
        center: Vec3::new(1.0, 2.0, 3.0),
        radius: 0.5,
    };
    let v0 = w.versions().1;
    w.set_obstacle(7, ball).unwrap();
    assert_eq!(w.versions().1, v0 + 1, "a new obstacle");
    for _ in 0..3 {
        w.set_obstacle(7, ball).unwrap();
    }
    assert_eq!(
        w.versions().1,
        v0 + 1,
        "the same obstacle again, every frame"
    );
    let moved = Obstacle::Sphere {
        center: Vec3::new(1.0, 2.0, 3.01),
        radius: 0.5,
    };
    w.set_obstacle(7, moved).unwrap();
    assert_eq!(w.versions().1, v0 + 2, "moved by a centimetre");
    w.set_obstacle(8, moved).unwrap();
    assert_eq!(w.versions().1, v0 + 3, "the same shape under another id");
    assert!(w.remove_obstacle(7));
    assert_eq!(w.versions().1, v0 + 4);
}
