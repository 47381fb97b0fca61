// The C++ RAII wrapper through the CMake package: bake, plan, read, and errors as exceptions;
// with DRAGONPATH_ONNX, the predictor flow (sample, render, predict, apply); with
// DRAGONPATH_LIVE, a live world fed chunks and obstacles, a live planner and its checks.
#include <dragonpath.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

static int passed = 0, failed = 0;

static void expect(bool ok, const char* what) {
    if (ok) {
        ++passed;
    } else {
        ++failed;
        std::fprintf(stderr, "FAILED: %s\n", what);
    }
}

static dragonpath::Scene lawn_with_pond() {
    static const float pos[] = {-64, 0, -64, 64, 0, -64, 64, 0, 64, -64, 0, 64,
                                -30, 0.05f, -70, -20, 0.05f, -70, -20, 0.05f, -60, -30, 0.05f, -60};
    static const uint32_t idx[] = {0, 2, 1, 0, 3, 2, 4, 6, 5, 4, 7, 6};
    static const uint32_t lab[] = {0, 0, 1, 1};
    static const char* names[] = {"grass", "water"};
    DpBakeMesh m{};  // struct_size left 0 on purpose: the wrapper sets it
    m.positions = pos;
    m.vertex_count = 8;
    m.indices = idx;
    m.triangle_count = 4;
    m.triangle_labels = lab;
    m.label_names = names;
    m.label_count = 2;
    DpBakeParams p = dragonpath::Scene::bake_params_default();
    p.struct_size = 0;  // the wrapper sets it
    p.min_voxel_m = 1.0f;
    return dragonpath::Scene::bake(m, &p);
}

// The package defines DRAGONPATH_LIVE from the library's exports; `bake` implies `live`.
#if defined(DRAGONPATH_BAKE) && !defined(DRAGONPATH_LIVE)
#error "a library with the bake half has the live world: the CMake package must define DRAGONPATH_LIVE"
#endif

#if defined(DRAGONPATH_LIVE)
static float dist(DpVec3 a, DpVec3 b) {
    float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}

/// The C test's lawn, wall and pond as three chunks of a live world.
static void live_world(const DpReplanRequest& request) {
    const std::vector<uint32_t> quad = {0, 2, 1, 0, 3, 2};
    const std::vector<float> lawn = {-64, 0, -64, 64, 0, -64, 64, 0, 64, -64, 0, 64};
    const std::vector<float> wall = {-8, 0, -31, 8, 0, -31, 8, 12, -31, -8, 12, -31};
    const std::vector<float> pond = {-30, 0.05f, -70, -20, 0.05f, -70, -20, 0.05f, -60, -30, 0.05f, -60};
    DpWorldParams wp = dragonpath::World::params_default();
    expect(wp.min_voxel_m > 0 && wp.struct_size == sizeof wp, "world params default");
    wp.struct_size = 0;  // the wrapper sets it
    wp.bounds_min = DpVec3{-64, -1, -80};
    wp.bounds_max = DpVec3{64, 40, 64};
    wp.min_voxel_m = 1.0f;
    wp.max_leaf_m = 16.0f;
    wp.clearance_m = 0.5f;
    wp.ceiling_y_m = 60.0f;
    wp.default_label = 1;  // grass
    dragonpath::World world(wp);
    expect(world.versions().scene == 1 && world.versions().obstacles == 1, "a new world's versions: both start at 1");
    DpUpdateInfo u = world.update_chunk(1, lawn, quad);
    expect(u.scene_version == 2 && u.nodes_rebuilt > 0 && u.leaves_inserted > 0, "lawn chunk rebuilds nodes");
    world.update_chunk(2, wall, quad, {4, 4});  // building
    world.update_chunk(3, pond, quad, {2, 2});  // water
    expect(world.versions().scene == 4, "three chunk updates");

    // Above the lawn: free, flyable, about 3 m clear; on it: solid grass.
    DpPointInfo above = world.query_point(DpVec3{10, 3.5f, 10}, 8.0f);
    expect(!(above.flags & DP_LEAF_SOLID) && above.flyable == 1 && above.clearance_m > 1.5f && above.clearance_m < 4.0f &&
               std::isinf(above.obstacle_distance_m),
           "a point above the lawn is flyable, clear of the ground");
    DpPointInfo on = world.query_point(DpVec3{0, 0.2f, 0});
    expect((on.flags & DP_LEAF_SOLID) && on.label == 1 && on.clearance_m == 0.0f, "the lawn is solid grass");

    // A snapshot is a Scene: point queries and segments; it does not change with the world.
    dragonpath::Scene snap = world.scene();
    expect(snap.info().leaf_count > 0 && snap.find_action("swim") < snap.info().action_count, "the snapshot is a scene");
    expect((snap.query_point(DpVec3{0, 0.2f, 0}).flags & DP_LEAF_SOLID) != 0, "Scene::query_point");
    DpSegmentHit h = snap.first_hit(DpVec3{0, 5, 0}, DpVec3{0, 5, -60});
    expect(h.hit == 1 && h.label == 4 && std::fabs(h.distance_m - 30.0f) < 2.5f, "Scene::first_hit meets the wall at 30 m");
    expect(snap.first_hit(DpVec3{0, 20, 0}, DpVec3{0, 20, -60}).hit == 0, "over the wall nothing is hit");
    DpUpdateInfo r = world.remove_chunk(2);
    expect(r.scene_version == 5 && world.scene().first_hit(DpVec3{0, 5, 0}, DpVec3{0, 5, -60}).hit == 0 &&
               snap.first_hit(DpVec3{0, 5, 0}, DpVec3{0, 5, -60}).hit == 1,
           "removing the wall changes the world, not the snapshot");
    world.update_chunk(2, wall, quad, {4, 4});

    // A person beside a point makes it unflyable; moving them away frees it.
    world.set_obstacle(7, dragonpath::World::capsule(DpVec3{5, 0, 5}, DpVec3{5, 1.8f, 5}, 0.3f));
    DpPointInfo near = world.query_point(DpVec3{5.5f, 1.0f, 5});
    expect(std::fabs(near.obstacle_distance_m - 0.2f) < 1e-4f && near.flyable == 0, "a capsule obstacle blocks the point beside it");
    world.set_obstacle(7, dragonpath::World::capsule(DpVec3{20, 0, 5}, DpVec3{20, 1.8f, 5}, 0.3f));
    expect(world.query_point(DpVec3{5.5f, 1.0f, 5}).obstacle_distance_m > 14.0f && world.versions().obstacles == 3,
           "a moved obstacle");
    world.set_obstacle(8, dragonpath::World::box(DpVec3{-5, 1, 5}, DpVec3{1, 1, 1}, DpQuat{0, 0, 0, 1}));
    expect(world.query_point(DpVec3{-5, 1.5f, 5}).obstacle_distance_m == 0.0f, "inside a box obstacle");
    world.remove_obstacle(8);
    world.remove_obstacle(7);

    // A live planner plans on the world; an obstacle on its curve blocks it; the replan avoids it.
    DpPlannerParams pp = dragonpath::Planner::params_default();
    pp.seed = 3;
    dragonpath::Planner planner(world, pp);
    planner.set_story({snap.find_action("sit"), snap.find_action("swim")});
    DpReplanRequest req = request;
    req.has_creature = 1;
    req.creature_position = DpVec3{25, 25, -20};
    req.creature_heading = DpVec3{-1, 0, 0};
    uint64_t t = planner.request(req);
    expect(planner.wait(t, 60000) == DP_JOB_STATE_DONE, "live plan finishes");
    dragonpath::Result res = planner.take_result(t);
    std::vector<DpWaypoint> wps = res.waypoints();
    expect(wps.size() == 2 && wps[1].compatibility > 0.9f, "the live plan swims in the pond the world was sent");
    expect(planner.check_result(res).blocked == 0, "the fresh curve is not blocked");
    float len = res.length();
    DpVec3 mid = res.evaluate_at_length(0.5f * len).first;
    world.set_obstacle(1, dragonpath::World::sphere(mid, 0.2f));
    DpBlockCheck c = planner.check_result(res);
    expect(c.blocked == 1 && c.at_length_m > 0.5f * len - 0.96f && c.at_length_m <= 0.5f * len,
           "a ball on the curve blocks it just before the ball");
    DpVec3 end = res.evaluate_at_length(len).first;
    expect(planner.check_result(res, len).blocked == (dist(end, mid) < 0.7f ? 1u : 0u), "check_result from the end");
    uint64_t t2 = planner.request(req);
    expect(planner.wait(t2, 60000) == DP_JOB_STATE_DONE, "replan finishes");
    expect(planner.check_result(planner.take_result(t2)).blocked == 0, "the replan goes around the ball");
    // A plain planner checks against its scene: the snapshot's lawn is solid under the curve only.
    dragonpath::Planner plain(snap);
    expect(plain.check_result(res).blocked == 0, "check_result on a scene planner");

    // Errors: the library's message, naming the problem.
    try {
        world.update_chunk(9, {0, 0, 0, 1, NAN, 0, 0, 0, 1}, {0, 1, 2});
        expect(false, "a NaN vertex throws");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_INVALID_ARGUMENT && std::string(e.what()).find("vertex 1 is not finite") != std::string::npos,
               "a NaN vertex throws naming it");
    }
    try {
        world.update_chunk(9, lawn, quad, {0, 99});
        expect(false, "a bad label throws");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_INVALID_ARGUMENT && std::string(e.what()).find("label id 99") != std::string::npos,
               "a bad label throws naming it");
    }
    try {
        world.update_chunk(9, lawn, quad, {1, 1, 1});
        expect(false, "labels of the wrong count throw");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_INVALID_ARGUMENT && std::string(e.what()).find("3 labels for 2 triangles") != std::string::npos,
               "labels of the wrong count throw before the call");
    }
    try {
        world.remove_chunk(42);
        expect(false, "an unknown chunk throws");
    } catch (const dragonpath::Error& e) {
        expect(std::string(e.what()).find("no chunk 42") != std::string::npos, "an unknown chunk throws naming it");
    }
    try {
        world.set_obstacle(2, dragonpath::World::sphere(DpVec3{0, 1, 0}, -1.0f));
        expect(false, "a negative radius throws");
    } catch (const dragonpath::Error& e) {
        expect(std::string(e.what()).find("radius") != std::string::npos, "a negative radius throws naming it");
    }
    try {
        world.query_point(DpVec3{1e6f, 0, 0});
        expect(false, "a point outside the world throws");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_INVALID_ARGUMENT, "a point outside the world throws");
    }
    try {
        DpWorldParams bad = wp;
        bad.bounds_max = bad.bounds_min;
        dragonpath::World none(bad);
        expect(false, "empty bounds throw");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_INVALID_ARGUMENT, "empty bounds throw");
    }
    expect(world.versions().scene == 6, "failed updates leave the world alone");
    dragonpath::World moved = std::move(world);
    expect(moved.query_point(DpVec3{10, 3.5f, 10}).flyable == 1, "a moved world works");
}
#endif

/// A baked scene has no geo frame; one given it round-trips WGS84 positions within a centimetre
/// and survives a save to memory-loadable bytes.
static void geo_frame(const dragonpath::Scene& scene) {
    expect(!scene.geo_frame().has_value(), "a baked scene has no geo frame");
    try {
        scene.geo_to_scene(60.0, 25.0, 0.0);
        expect(false, "geo_to_scene without a frame throws");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_NOT_FOUND, "geo_to_scene without a frame: DP_STATUS_ERR_NOT_FOUND");
    }
    const DpGeoFrame origin{-33.8568, 151.2153, 5.0};  // Sydney Opera House
    dragonpath::Scene geo = scene.with_geo_frame(origin);
    std::optional<DpGeoFrame> g = geo.geo_frame();
    expect(g && g->lat_deg == origin.lat_deg && g->lon_deg == origin.lon_deg && g->height_m == origin.height_m,
           "Scene::with_geo_frame then geo_frame");
    expect(!scene.geo_frame(), "the original scene keeps no frame");
    const double m_per_deg_lat = 110922.0;  // at 33.9° S, the meridian's metres per degree (±1 m)
    bool ok = true;
    for (double d : {0.0, 0.0005, -0.002, 0.01, 0.04}) {
        double lat = origin.lat_deg + d, lon = origin.lon_deg - 0.7 * d;
        DpVec3d p = geo.geo_to_scene(lat, lon, 6.0);
        DpGeoFrame b = geo.scene_to_geo(p);
        double north_err = (b.lat_deg - lat) * m_per_deg_lat;
        double east_err = (b.lon_deg - lon) * m_per_deg_lat * std::cos(lat * 3.14159265358979 / 180.0);
        ok = ok && std::fabs(north_err) < 0.01 && std::fabs(east_err) < 0.01 && std::fabs(b.height_m - 6.0) < 0.01 &&
             std::fabs(p.y - 1.0) < 1e-9 && (d == 0 || (-p.z * d > 0 && p.x * d < 0)) &&
             std::fabs(-p.z - d * m_per_deg_lat) < 0.005 * std::fabs(d * m_per_deg_lat) + 0.01;
    }
    expect(ok, "geo_to_scene / scene_to_geo round trip within 1 cm, north is -z, east is +x");
    expect(!geo.with_geo_frame(std::nullopt).geo_frame(), "with_geo_frame(nullopt) clears the frame");
}

/// The scene saved by regions and streamed: regions near the focus only, a planner in them.
static void streamed(const dragonpath::Scene& scene, const DpReplanRequest& r) {
    const std::string path = std::string(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp") + "/dp-cpp-stream.dpscene";
    scene.save_regions(path, 16.0f);
    DpStreamParams sp = dragonpath::Stream::params_default();
    sp.radius_m = 40.0f;
    sp.struct_size = 0;  // the wrapper sets it
    dragonpath::Stream stream(path, sp);
    stream.set_focus(r.pose.eye);
    expect(stream.wait_settled(60000), "stream settles");
    DpStreamStats st = stream.stats();
    expect(st.resident > 0 && st.resident < st.regions && st.load_errors == 0, "only the regions near the focus load");
    expect(stream.scene().info().leaf_count < scene.info().leaf_count, "the snapshot holds less than the scene");
    dragonpath::Planner planner(stream, dragonpath::Planner::params_default());
    planner.set_story({scene.find_action("sit")});
    uint64_t t = planner.request(r);
    expect(planner.wait(t, 60000) == DP_JOB_STATE_DONE, "streamed plan finishes");
    expect((planner.take_result(t).metrics().flags & DP_RESULT_UNKNOWN_NEARBY) != 0, "unknown regions within D_max are flagged");
    try {
        DpStreamParams bad = sp;
        bad.radius_m = -1.0f;
        dragonpath::Stream none(path, bad);
        expect(false, "a negative radius throws");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_INVALID_ARGUMENT && std::string(e.what()).find("radius_m") != std::string::npos,
               "a negative radius throws naming the field");
    }
    std::remove(path.c_str());
}

#if defined(DRAGONPATH_ONNX)
/// The predictor flow through the wrapper (paper section 4): sample the scene's locations,
/// render them, predict on the real ONNX Runtime ($ORT_DYLIB_PATH) with the committed fixture
/// model; the same compatibility from the engine's own batches applied as values; sizes
/// checked before the C call; cancel and exceptions from the progress callback.
static void predictor_flow(const dragonpath::Scene& scene) {
    const std::string fixtures = DRAGONPATH_FIXTURES;
    try {
        dragonpath::Predictor::load(fixtures + "/missing.onnx");
        expect(false, "a missing model throws");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_IO && std::string(e.what()).find("missing.onnx") != std::string::npos,
               "a missing model throws DP_STATUS_ERR_IO naming the file");
    }
    dragonpath::Predictor model = dragonpath::Predictor::load(fixtures + "/predictor.onnx");
    dragonpath::Predictor::Info info = model.info();
    expect(info.width == 8 && info.height == 8 && info.action_count == 5, "Predictor::info: 8 x 8 input, 5 actions");
    std::vector<std::string> names = model.action_names();
    expect(names == std::vector<std::string>{"drink", "eat", "sit", "sleep", "swim"}, "Predictor::action_names");
    expect(model.source().rfind("model:predictor.onnx#", 0) == 0, "Predictor::source names the model and its checksum");

    std::vector<DpLocationSample> samples = scene.sample_locations(1);
    expect(samples.size() > 100, "Scene::sample_locations");
    const uint32_t w = 12, h = 10;  // not the model's 8 x 8: the library resizes
    std::vector<uint8_t> rgb = scene.render_locations(samples, w, h);
    expect(rgb.size() == samples.size() * w * h * 3 && scene.render_location(samples[3], w, h) ==
                                                           std::vector<uint8_t>(rgb.begin() + 3 * w * h * 3, rgb.begin() + 4 * w * h * 3),
           "render_locations is render_location image after image");

    std::vector<float> fractions;
    dragonpath::Scene predicted = scene.predict(model, samples, rgb, w, h, [&](float f) {
        fractions.push_back(f);
        return true;
    });
    bool rising = !fractions.empty() && fractions.back() == 1.0f;
    for (size_t i = 1; i < fractions.size(); ++i) rising = rising && fractions[i] >= fractions[i - 1];
    expect(rising, "Scene::predict reports rising progress up to 1");

    // The engine's own batches of 7 images, applied with the predictor's names and source:
    // the same scene as predict's, leaf for leaf and action for action.
    std::vector<float> values;
    const size_t one = static_cast<size_t>(w) * h * 3;
    for (size_t i = 0; i < samples.size(); i += 7) {
        size_t m = std::min<size_t>(7, samples.size() - i);
        std::vector<float> v = model.predict(rgb.data() + i * one, w, h, m);
        expect(v.size() == m * 5, "Predictor::predict: 5 values an image");
        values.insert(values.end(), v.begin(), v.end());
    }
    bool in_range = true;
    for (float v : values) in_range = in_range && v >= 0.0f && v <= 1.0f;
    expect(in_range, "predicted values in [0, 1]");
    dragonpath::Scene applied = scene.apply_location_values(samples, values, names, model.source());
    bool same = true;
    for (uint32_t a = 0; a < 5; ++a) {
        std::vector<DpLeafInfo> x = predicted.export_surface_leaves(a), y = applied.export_surface_leaves(a);
        same = same && !x.empty() && x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof x[0]) == 0;
    }
    expect(same, "apply_location_values of the engine's batches = Scene::predict");
    expect(model.predict(std::vector<uint8_t>(rgb.begin(), rgb.begin() + 2 * one), w, h) ==
               std::vector<float>(values.begin(), values.begin() + 10),
           "Predictor::predict over a buffer of whole images");

    // Sizes the C API cannot see are checked before the call.
    auto throws_invalid = [](const std::function<void()>& f) {
        try {
            f();
        } catch (const dragonpath::Error& e) {
            return e.status() == DP_STATUS_ERR_INVALID_ARGUMENT;
        }
        return false;
    };
    expect(throws_invalid([&] { scene.apply_location_values(samples, std::vector<float>(values.size() - 1), names); }),
           "apply_location_values: too few values throw");
    expect(throws_invalid([&] { scene.predict(model, samples, std::vector<uint8_t>(rgb.size() - 1), w, h); }),
           "predict: a short image buffer throws");
    expect(throws_invalid([&] { model.predict(std::vector<uint8_t>(one + 1), w, h); }),
           "Predictor::predict: a partial image throws");

    // Cancel from the callback; an exception from it comes back out, the scene untouched.
    try {
        scene.predict(model, samples, rgb, w, h, [](float) { return false; });
        expect(false, "a cancelled predict throws");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_CANCELLED, "progress returning false cancels: DP_STATUS_ERR_CANCELLED");
    }
    try {
        scene.predict(model, samples, rgb, w, h, [](float) -> bool { throw std::runtime_error("engine quits"); });
        expect(false, "an exception in the callback comes back out");
    } catch (const dragonpath::Error&) {
        expect(false, "the callback's own exception, not an Error");
    } catch (const std::runtime_error& e) {
        expect(std::string(e.what()) == "engine quits", "the callback's exception is rethrown");
    }
    expect(scene.info().leaf_count > 0, "the scene is usable after a cancelled predict");
}
#endif

int main() {
    dragonpath::check_abi();
    dragonpath::Scene scene = lawn_with_pond();
    DpSceneInfo info = scene.info();
    expect(info.leaf_count > 1000 && info.action_count == 5, "scene info");
    uint32_t swim = scene.find_action("swim");
    expect(scene.compatibility_at(DpVec3{-25, 1, -65}, swim) > 0.9f, "pond suits swimming");

    // The macros follow what the linked library was built with (the CMake package reads it).
#if defined(DRAGONPATH_ONNX)
    expect(dp_has_predictor() == 1, "DRAGONPATH_ONNX defined for a library with the predictor");
#else
    expect(dp_has_predictor() == 0, "DRAGONPATH_ONNX undefined for a library without the predictor");
#endif
    std::vector<std::string> names = scene.action_names();
    expect(names.size() == info.action_count && names[swim] == "swim" && scene.action_name(swim) == "swim",
           "action names");
    std::vector<DpLeafInfo> leaves = scene.export_surface_leaves(swim);
    bool flags_ok = !leaves.empty();
    for (const DpLeafInfo& l : leaves)
        flags_ok = flags_ok && (l.flags & DP_LEAF_SURFACE) && !(l.flags & DP_LEAF_SOLID) && l.visibility == -1.0f;
    expect(flags_ok, "export_surface_leaves: surface leaves, DP_LEAF_* flags, no pose");

    DpPlannerParams pp = dragonpath::Planner::params_default();
    expect(pp.lambda_way == 50.0f && pp.mode == DP_MODE_FLYING, "planner params default");
    pp.struct_size = 0;  // the wrapper sets it
    pp.seed = 7;
    dragonpath::Planner planner(scene, pp);
    planner.set_story({scene.find_action("sit"), swim});
    DpReplanRequest r{};  // struct_size left 0: the wrapper sets it
    r.pose.eye = DpVec3{0, 1.7f, 0};
    r.pose.orientation.w = 1;
    r.pose.vfov_deg = 29;
    r.pose.aspect = 1.52f;
    r.pose.near_m = 0.1f;
    r.pose.far_m = 500;
    uint64_t t = planner.request(r);
    expect(planner.wait(t, 60000) == DP_JOB_STATE_DONE, "plan finishes");
    streamed(scene, r);
    dragonpath::Result res = planner.take_result(t);
    std::vector<DpWaypoint> wps = res.waypoints();
    expect(wps.size() == 2 && wps[1].action == swim && wps[1].compatibility > 0.9f, "swims in the pond");
    expect(res.dropped_steps().empty() && (wps[0].flags & DP_WAYPOINT_BELOW_FLOOR) == 0, "nothing below the floor");
    std::vector<DpVec3> cps = res.control_points();
    expect(!cps.empty() && cps.size() % 4 == 0, "control points");
    auto [p0, d0] = res.evaluate(0.0f);
    expect(std::fabs(p0.x - cps[0].x) < 1e-4f, "curve starts at its first control point");
    auto [pe, de] = res.evaluate_at_length(res.length());
    expect(std::fabs(de.x * de.x + de.y * de.y + de.z * de.z - 1.0f) < 1e-3f, "unit tangent at the end");
    (void)pe;
    (void)d0;
    expect(res.metrics().length_m > 0 && res.costs().total > 0, "metrics and costs");
    expect(res.length_at(0.0f) == 0.0f && std::fabs(res.length_at(wps.back().curve_t) - res.length()) < 0.05f * res.length() + 1e-3f &&
               res.length_at(wps.front().curve_t) <= res.length_at(wps.back().curve_t),
           "length_at along the waypoints");

    // Latency-aware handover: the creature flies this result at 3 m/s; the next result
    // starts where it was and follows this curve for the lead; resume at the nearest point.
    float s0 = 0.5f * res.length();
    DpReplanRequest h = r;
    h.has_creature = 1;
    h.actions_done = 1;
    h.creature_curve = res.get();
    h.creature_curve_length_m = s0;
    h.creature_speed_mps = 3.0f;
    h.handover_lead_ms = 300.0f;
    uint64_t th = planner.request(h);
    expect(planner.wait(th, 60000) == DP_JOB_STATE_DONE, "handover plan finishes");
    dragonpath::Result next = planner.take_result(th);
    DpVec3 now = res.evaluate_at_length(s0 + 3.0f * 0.25f).first;
    float at = next.length_nearest(now);
    DpVec3 there = next.evaluate_at_length(at).first;
    float dx = there.x - now.x, dy = there.y - now.y, dz = there.z - now.z;
    expect(std::sqrt(dx * dx + dy * dy + dz * dz) < 0.01f && std::fabs(at - 0.75f) < 0.02f,
           "resumes where the creature is, 250 ms in");

    // Fixed waypoints: the sit action pinned at a chosen spot on the lawn.
    dragonpath::Planner fixed_planner(scene);
    DpVec3 spot{10, 1.5f, -10};
    fixed_planner.set_story({dragonpath::Planner::Step{scene.find_action("sit"), true, spot}, dragonpath::Planner::Step{swim}});
    uint64_t tf = fixed_planner.request(r);
    expect(fixed_planner.wait(tf, 60000) == DP_JOB_STATE_DONE, "fixed plan finishes");
    std::vector<DpWaypoint> fw = fixed_planner.take_result(tf).waypoints();
    expect(fw.size() == 2 && fw[0].fixed == 1 && fw[1].fixed == 0 && std::fabs(fw[0].position.x - spot.x) <= 1.0f &&
               std::fabs(fw[0].position.z - spot.z) <= 1.0f,
           "fixed waypoint stays in the leaf it was pinned to");

    // Errors arrive as exceptions with status and message.
    try {
        scene.find_action("juggle");
        expect(false, "unknown action throws");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_INVALID_ARGUMENT && std::string(e.what()).find("juggle") != std::string::npos,
               "unknown action throws with its name");
    }
    try {
        planner.poll(987654);
        expect(false, "stale ticket throws");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_UNKNOWN_TICKET, "stale ticket throws DP_STATUS_ERR_UNKNOWN_TICKET");
    }
    try {
        dragonpath::Scene::load_memory(std::vector<uint8_t>(100, 7));
        expect(false, "garbage bytes throw");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_CORRUPT_DATA, "garbage bytes are corrupt data");
    }
    // Move-only handles: moving transfers ownership, the moved-from one frees nothing.
    dragonpath::Planner moved = std::move(planner);
    uint64_t t2 = moved.request(r);
    expect(moved.wait(t2, 60000) == DP_JOB_STATE_DONE, "moved planner works");

    // Point and segment queries on a baked scene; a plan checked against it.
    DpPointInfo above = scene.query_point(DpVec3{0, 3, 0}, 4.0f);
    expect(above.flyable == 1 && above.clearance_m > 1.0f && above.clearance_m <= 4.0f && std::isinf(above.obstacle_distance_m),
           "Scene::query_point above the lawn");
    DpSegmentHit down = scene.first_hit(DpVec3{0, 10, 0}, DpVec3{0, -0.5f, 0});
    expect(down.hit == 1 && down.label == 1 /* grass, built-in 1 */ && down.distance_m > 8.0f && down.distance_m < 10.5f, "Scene::first_hit meets the lawn");
    expect(moved.check_result(res).blocked == 0, "Planner::check_result: a plan is flyable in its own scene");
    geo_frame(scene);
    expect(dragonpath::has_predictor() == (dp_has_predictor() == 1), "has_predictor");
    expect(scene.label_name(down.label) == "grass", "Scene::label_name of the lawn's label");
    try {
        scene.label_name(255);
        expect(false, "label 255 throws");
    } catch (const dragonpath::Error& e) {
        expect(e.status() == DP_STATUS_ERR_INVALID_ARGUMENT, "label 255 (no label) throws DP_STATUS_ERR_INVALID_ARGUMENT");
    }
#if defined(DRAGONPATH_ONNX)
    predictor_flow(scene);
#endif
#if defined(DRAGONPATH_LIVE)
    live_world(r);
#endif

    std::printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
