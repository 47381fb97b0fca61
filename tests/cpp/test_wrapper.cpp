// The C++ RAII wrapper through the CMake package: bake, plan, read, and errors as exceptions.
#include <dragonpath.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>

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

    std::printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
