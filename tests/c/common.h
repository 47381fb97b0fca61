/* Shared helpers for the C tests: a small baked scene (lawn, wall, pond). */
#ifndef DP_TEST_COMMON_H
#define DP_TEST_COMMON_H

#include "dragonpath.h"
#include <math.h>
#include <string.h>

#include <stdio.h>
#include <stdlib.h>

#if defined(DRAGONPATH_BAKE)
/* Lawn 128 m square at y = 0, a 16 m wide, 12 m tall wall 30 m ahead (-z), a pond ahead left. */
static inline DpStatus dp_test_bake(DpScene **out) {
    static const float pos[] = {
        -64, 0, -64, 64, 0, -64, 64, 0, 64, -64, 0, 64,          /* lawn 0..3 */
        -8, 0, -31, 8, 0, -31, 8, 12, -31, -8, 12, -31,          /* wall front 4..7 */
        -30, 0.05f, -70, -20, 0.05f, -70, -20, 0.05f, -60, -30, 0.05f, -60, /* pond 8..11 */
    };
    static const uint32_t idx[] = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 8, 10, 9, 8, 11, 10};
    static const uint32_t lab[] = {0, 0, 1, 1, 2, 2};
    static const char *names[] = {"grass", "building", "water"};
    DpBakeMesh m;
    memset(&m, 0, sizeof m);
    m.struct_size = sizeof m;
    m.positions = pos;
    m.vertex_count = 12;
    m.indices = idx;
    m.triangle_count = 6;
    m.triangle_labels = lab;
    m.label_names = names;
    m.label_count = 3;
    DpBakeParams p;
    DpStatus s = dp_bake_params_default(&p);
    if (s != DP_STATUS_OK) return s;
    p.min_voxel_m = 1.0f;
    p.max_leaf_m = 16.0f;
    p.clearance_m = 0.5f;
    return dp_scene_bake(&m, &p, NULL, NULL, out);
}
#else
/* A run-only build (--no-default-features, as on the headset) cannot bake: load the same scene,
 * baked by the host library (tests/c/windows/bake_fixture.c) into $DP_TEST_SCENE. */
static inline DpStatus dp_test_bake(DpScene **out) {
    const char *path = getenv("DP_TEST_SCENE");
    if (path == NULL) {
        fprintf(stderr, "DP_TEST_SCENE is not set: a run-only build loads its test scene from that file\n");
        return DP_STATUS_ERR_IO;
    }
    return dp_scene_load_file(path, out);
}
#endif

/* A scratch file path: $TEMP (Windows: a path with backslashes) or /tmp, plus name. */
static inline void dp_test_temp_path(char *buf, size_t cap, const char *name) {
#if defined(_WIN32)
    const char *dir = getenv("TEMP");
    snprintf(buf, cap, "%s\\%s", dir ? dir : ".", name);
#else
    snprintf(buf, cap, "/tmp/%s", name);
#endif
}

/* The user at the origin, eye 1.7 m up, looking down -z, HoloLens 2 frustum. */
static inline DpPose dp_test_pose(void) {
    DpPose p;
    memset(&p, 0, sizeof p);
    p.eye.y = 1.7f;
    p.orientation.w = 1.0f;
    p.vfov_deg = 29.0f;
    p.aspect = 1.52f;
    p.near_m = 0.1f;
    p.far_m = 500.0f;
    return p;
}

static inline DpReplanRequest dp_test_request(void) {
    DpReplanRequest r;
    memset(&r, 0, sizeof r);
    r.struct_size = sizeof r;
    r.pose = dp_test_pose();
    return r;
}

#endif
