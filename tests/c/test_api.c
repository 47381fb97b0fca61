/* cmocka tests of every C ABI function: happy paths and the ways callers get it wrong. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#if defined(DP_MINI_CMOCKA)
#include "windows/mini_cmocka.h" /* the MinGW build (Debian has no MinGW cmocka) */
#else
#include <cmocka.h>
#endif
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "common.h"
#include "platform.h"

static DpScene *g_scene;

static int setup_scene(void **state) {
    (void)state;
    return dp_test_bake(&g_scene) == DP_STATUS_OK ? 0 : -1;
}

static int teardown_scene(void **state) {
    (void)state;
    dp_scene_free(g_scene);
    return 0;
}

static uint32_t action(const char *name) {
    uint32_t a = 999;
    assert_int_equal(dp_scene_find_action(g_scene, name, &a), DP_STATUS_OK);
    return a;
}

static void test_version_and_status_strings(void **state) {
    (void)state;
    assert_int_equal(dp_abi_version(), DP_ABI_VERSION);
    assert_memory_equal(dp_version_string(), "dragonpath ", 11);
    for (uint32_t s = 0; s <= DP_STATUS_ERR_NOT_FOUND; s++) {
        assert_non_null(dp_status_string(s));
        assert_true(strncmp(dp_status_string(s), "DP_STATUS_", 10) == 0);
    }
    assert_string_equal(dp_status_string(12345), "unknown status");
}

static void test_last_error_message_and_small_buffers(void **state) {
    (void)state;
    DpSceneInfo info;
    assert_int_equal(dp_scene_info(NULL, &info), DP_STATUS_ERR_NULL_ARGUMENT);
    size_t n = 0;
    assert_int_equal(dp_last_error_message(NULL, 0, &n), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    assert_int_equal(n, strlen("scene is NULL"));
    char tiny[4];
    assert_int_equal(dp_last_error_message(tiny, sizeof tiny, &n), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    char buf[128];
    assert_int_equal(dp_last_error_message(buf, sizeof buf, &n), DP_STATUS_OK);
    assert_string_equal(buf, "scene is NULL");
    assert_int_equal(dp_last_error_message(buf, sizeof buf, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
}

static void test_scene_info_actions_and_compatibility(void **state) {
    (void)state;
    DpSceneInfo info;
    memset(&info, 0, sizeof info);
    assert_int_equal(dp_scene_info(g_scene, &info), DP_STATUS_ERR_INVALID_ARGUMENT); /* struct_size 0 */
    info.struct_size = sizeof info;
    assert_int_equal(dp_scene_info(g_scene, &info), DP_STATUS_OK);
    assert_true(info.leaf_count > 1000 && info.solid_count > 0 && info.surface_count > 0);
    assert_true(info.flyable_count > 0 && info.triangle_count == 6 && info.action_count == 5);
    assert_true(fabsf(info.min_voxel_m - 1.0f) < 1e-6f);
    assert_true(info.bounds_max.x > info.bounds_min.x);

    char name[16];
    size_t n = 0;
    assert_int_equal(dp_scene_action_name(g_scene, 4, name, sizeof name, &n), DP_STATUS_OK);
    assert_string_equal(name, "swim");
    assert_int_equal(dp_scene_action_name(g_scene, 5, name, sizeof name, &n), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_scene_action_name(g_scene, 0, name, 2, &n), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    assert_int_equal(n, 5); /* "drink" */
    uint32_t a = 77;
    assert_int_equal(dp_scene_find_action(g_scene, "dance", &a), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(a, 77); /* untouched on failure */
    assert_int_equal(dp_scene_find_action(g_scene, NULL, &a), DP_STATUS_ERR_NULL_ARGUMENT);

    float z = -1.0f;
    DpVec3 on_pond = {-25.0f, 1.0f, -65.0f};
    DpVec3 on_lawn = {20.0f, 1.0f, 20.0f};
    assert_int_equal(dp_scene_compatibility_at(g_scene, on_pond, action("swim"), &z), DP_STATUS_OK);
    assert_true(z > 0.9f);
    assert_int_equal(dp_scene_compatibility_at(g_scene, on_lawn, action("swim"), &z), DP_STATUS_OK);
    assert_true(z < 0.01f);
    DpVec3 nan_point = {NAN, 0, 0};
    assert_int_equal(dp_scene_compatibility_at(g_scene, nan_point, 0, &z), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_scene_compatibility_at(g_scene, on_lawn, 9, &z), DP_STATUS_ERR_INVALID_ARGUMENT);
    DpVec3 far_away = {1e6f, 0, 0};
    assert_int_equal(dp_scene_compatibility_at(g_scene, far_away, 0, &z), DP_STATUS_ERR_INVALID_ARGUMENT);
}

static void test_export_surface_leaves(void **state) {
    (void)state;
    size_t need = 0;
    assert_int_equal(dp_scene_export_surface_leaves(g_scene, NULL, 0, NULL, 0, &need), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    assert_true(need > 100);
    DpLeafInfo *leaves = calloc(need, sizeof *leaves);
    size_t got = 0;
    DpPose pose = dp_test_pose();
    assert_int_equal(dp_scene_export_surface_leaves(g_scene, &pose, action("swim"), leaves, need, &got), DP_STATUS_OK);
    assert_int_equal(got, need);
    size_t seen = 0, wet = 0;
    for (size_t i = 0; i < got; i++) {
        assert_true(leaves[i].flags & DP_LEAF_SURFACE);
        assert_false(leaves[i].flags & DP_LEAF_SOLID);
        assert_true(leaves[i].visibility >= 0.0f && leaves[i].visibility <= 1.0f);
        seen += leaves[i].visibility > 0.5f;
        wet += leaves[i].compatibility > 0.9f;
    }
    assert_true(seen > 10 && wet > 10);
    pose.eye.x = NAN;
    assert_int_equal(dp_scene_export_surface_leaves(g_scene, &pose, 0, leaves, need, &got), DP_STATUS_ERR_INVALID_ARGUMENT);
    free(leaves);
}

static int g_errors_logged;
static void count_errors(void *userdata, uint32_t level, const char *msg) {
    (void)userdata;
    (void)msg;
    g_errors_logged += level == 0;
}

/* The documented NULL size probe (bindings make one per result) is not an error: it neither
 * logs nor replaces the last error message. */
static void test_size_probe_keeps_last_error(void **state) {
    (void)state;
    DpSceneInfo info;
    assert_int_equal(dp_scene_info(NULL, &info), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_set_log_callback(count_errors, NULL), DP_STATUS_OK);
    g_errors_logged = 0;
    size_t need = 0;
    assert_int_equal(dp_scene_export_surface_leaves(g_scene, NULL, 0, NULL, 0, &need), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    assert_true(need > 0);
    char buf[128];
    size_t n = 0;
    assert_int_equal(dp_last_error_message(buf, sizeof buf, &n), DP_STATUS_OK);
    assert_string_equal(buf, "scene is NULL");
    assert_int_equal(g_errors_logged, 0);
    /* A real buffer too small is still reported. */
    DpLeafInfo one;
    assert_int_equal(dp_scene_export_surface_leaves(g_scene, NULL, 0, &one, 1, &n), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    assert_int_equal(n, need);
    assert_int_equal(g_errors_logged, 1);
    assert_int_equal(dp_set_log_callback(NULL, NULL), DP_STATUS_OK);
}

#if defined(DRAGONPATH_BAKE)
static uint32_t progress_stop(void *userdata, float f) {
    (void)f;
    int *calls = userdata;
    return ++*calls < 2;
}

static void test_bake_errors(void **state) {
    (void)state;
    DpScene *s = (DpScene *)0x1;
    assert_int_equal(dp_scene_bake(NULL, NULL, NULL, NULL, &s), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_ptr_equal(s, (DpScene *)0x1);
    float pos[] = {0, 0, 0, 1, 0, 0, 0, 0, 1};
    uint32_t idx[] = {0, 1, 2};
    uint32_t lab[] = {3};
    const char *names[] = {"ground"};
    DpBakeMesh m;
    memset(&m, 0, sizeof m);
    m.struct_size = sizeof m;
    m.positions = pos;
    m.vertex_count = 3;
    m.indices = idx;
    m.triangle_count = 1;
    m.triangle_labels = lab;
    m.label_names = names;
    m.label_count = 1;
    assert_int_equal(dp_scene_bake(&m, NULL, NULL, NULL, &s), DP_STATUS_ERR_INVALID_ARGUMENT); /* label 3 of 1 */
    lab[0] = 0;
    idx[2] = 7;
    assert_int_equal(dp_scene_bake(&m, NULL, NULL, NULL, &s), DP_STATUS_ERR_INVALID_ARGUMENT); /* vertex 7 of 3 */
    idx[2] = 2;
    pos[4] = NAN;
    assert_int_equal(dp_scene_bake(&m, NULL, NULL, NULL, &s), DP_STATUS_ERR_INVALID_ARGUMENT);
    pos[4] = 0;
    DpBakeParams p;
    assert_int_equal(dp_bake_params_default(&p), DP_STATUS_OK);
    p.min_voxel_m = -1.0f;
    assert_int_equal(dp_scene_bake(&m, &p, NULL, NULL, &s), DP_STATUS_ERR_INVALID_ARGUMENT);
    p.min_voxel_m = 0.1f;
    int calls = 0;
    assert_int_equal(dp_scene_bake(&m, &p, progress_stop, &calls, &s), DP_STATUS_ERR_CANCELLED);
    assert_true(calls >= 2);
    m.struct_size = 4;
    assert_int_equal(dp_scene_bake(&m, NULL, NULL, NULL, &s), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_ptr_equal(s, (DpScene *)0x1);
    m.struct_size = sizeof m;
    assert_int_equal(dp_scene_bake(&m, &p, NULL, NULL, &s), DP_STATUS_OK);
    dp_scene_free(s);
    dp_scene_free(NULL);
}
#endif

static unsigned char *read_all(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc((size_t)n);
    assert_int_equal(fread(b, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    *len = (size_t)n;
    return b;
}

static void test_save_load_and_corrupt_bytes(void **state) {
    (void)state;
    char path[512], name[64];
    snprintf(name, sizeof name, "dp-c-test-%ld.dpscene", (long)getpid());
    dp_test_temp_path(path, sizeof path, name);
    assert_int_equal(dp_scene_save(g_scene, path), DP_STATUS_OK);
    assert_int_equal(dp_scene_save(g_scene, "/nonexistent-dir/x.dpscene"), DP_STATUS_ERR_IO);
    assert_int_equal(dp_scene_save(NULL, path), DP_STATUS_ERR_NULL_ARGUMENT);
    DpScene *a = NULL;
    assert_int_equal(dp_scene_load_file(path, &a), DP_STATUS_OK);
    size_t len = 0;
    unsigned char *bytes = read_all(path, &len);
    DpScene *b = NULL;
    assert_int_equal(dp_scene_load_memory(bytes, len, &b), DP_STATUS_OK);
    DpSceneInfo ia = {.struct_size = sizeof ia}, ib = {.struct_size = sizeof ib}, ig = {.struct_size = sizeof ig};
    assert_int_equal(dp_scene_info(a, &ia), DP_STATUS_OK);
    assert_int_equal(dp_scene_info(b, &ib), DP_STATUS_OK);
    assert_int_equal(dp_scene_info(g_scene, &ig), DP_STATUS_OK);
    assert_int_equal(ia.leaf_count, ig.leaf_count);
    assert_int_equal(ib.flyable_count, ig.flyable_count);
    dp_scene_free(a);
    dp_scene_free(b);

    DpScene *c = (DpScene *)0x1;
    bytes[len / 2] ^= 0x40;
    assert_int_equal(dp_scene_load_memory(bytes, len, &c), DP_STATUS_ERR_CORRUPT_DATA);
    bytes[len / 2] ^= 0x40;
    assert_int_equal(dp_scene_load_memory(bytes, len - 1, &c), DP_STATUS_ERR_CORRUPT_DATA);
    assert_int_equal(dp_scene_load_memory(bytes, 0, &c), DP_STATUS_ERR_CORRUPT_DATA);
    bytes[4] = 9; /* format version */
    assert_int_equal(dp_scene_load_memory(bytes, len, &c), DP_STATUS_ERR_UNSUPPORTED_VERSION);
    bytes[0] = 'X';
    assert_int_equal(dp_scene_load_memory(bytes, len, &c), DP_STATUS_ERR_CORRUPT_DATA);
    char msg[256];
    size_t n;
    assert_int_equal(dp_last_error_message(msg, sizeof msg, &n), DP_STATUS_OK);
    assert_non_null(strstr(msg, "DPSC"));
    assert_int_equal(dp_scene_load_memory(NULL, 10, &c), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_scene_load_file("/nonexistent.dpscene", &c), DP_STATUS_ERR_IO);
    assert_int_equal(dp_scene_load_file(NULL, &c), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_ptr_equal(c, (DpScene *)0x1);
    free(bytes);
    remove(path);
}

/* Metres per degree of latitude at lat_deg (the WGS84 meridian series): independent of the
 * library's tangent-plane code. */
static double metres_per_degree_lat(double lat_deg) {
    double p = lat_deg * 3.14159265358979323846 / 180.0;
    return 111132.954 - 559.822 * cos(2 * p) + 1.175 * cos(4 * p);
}

static void test_geo_frame_conversions_and_file(void **state) {
    (void)state;
    /* The test scene was baked from a mesh: it has no geo frame. */
    DpGeoFrame g = {-1, -2, -3};
    assert_int_equal(dp_scene_geo_frame(g_scene, &g), DP_STATUS_ERR_NOT_FOUND);
    assert_true(g.lat_deg == -1 && g.lon_deg == -2 && g.height_m == -3); /* untouched */
    char msg[256];
    size_t n = 0;
    assert_int_equal(dp_last_error_message(msg, sizeof msg, &n), DP_STATUS_OK);
    assert_non_null(strstr(msg, "no geo frame"));
    DpVec3d p = {7, 7, 7};
    assert_int_equal(dp_scene_geo_to_scene(g_scene, 60.0, 25.0, 0.0, &p), DP_STATUS_ERR_NOT_FOUND);
    assert_int_equal(dp_scene_scene_to_geo(g_scene, p, &g), DP_STATUS_ERR_NOT_FOUND);
    assert_true(p.x == 7 && g.lat_deg == -1);
    assert_string_equal(dp_status_string(DP_STATUS_ERR_NOT_FOUND),
                        "DP_STATUS_ERR_NOT_FOUND: the scene holds no such data (no geo frame)");

    /* Helsinki, 20 m above the ellipsoid. */
    const DpGeoFrame origin = {60.1716, 24.9441, 20.0};
    DpScene *geo = NULL;
    DpGeoFrame bad = origin;
    bad.lon_deg = 200.0;
    assert_int_equal(dp_scene_with_geo_frame(g_scene, &bad, &geo), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_null(geo);
    assert_int_equal(dp_scene_with_geo_frame(NULL, &origin, &geo), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_scene_with_geo_frame(g_scene, &origin, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_scene_with_geo_frame(g_scene, &origin, &geo), DP_STATUS_OK);
    assert_int_equal(dp_scene_geo_frame(g_scene, &g), DP_STATUS_ERR_NOT_FOUND); /* the original is unchanged */
    assert_int_equal(dp_scene_geo_frame(geo, &g), DP_STATUS_OK);
    assert_true(g.lat_deg == origin.lat_deg && g.lon_deg == origin.lon_deg && g.height_m == origin.height_m);

    /* Points up to ~5.5 km out in every direction round-trip within 1 cm, and north is -z by
     * the meridian's length of a degree. */
    const double offsets[][3] = {
        {0, 0, 0}, {0.001, 0, 1.5}, {-0.002, 0.003, -4}, {0.05, -0.05, 30}, {-0.03, 0.09, 0}, {0.0001, 0.0001, 0.25},
    };
    double m_lat = metres_per_degree_lat(origin.lat_deg);
    for (size_t i = 0; i < sizeof offsets / sizeof offsets[0]; i++) {
        double lat = origin.lat_deg + offsets[i][0], lon = origin.lon_deg + offsets[i][1];
        double h = origin.height_m + offsets[i][2];
        assert_int_equal(dp_scene_geo_to_scene(geo, lat, lon, h, &p), DP_STATUS_OK);
        assert_true(fabs(p.y - offsets[i][2]) < 1e-9);
        if (offsets[i][1] == 0) assert_true(fabs(-p.z - offsets[i][0] * m_lat) < 0.5 && fabs(p.x) < 1e-6);
        assert_true(offsets[i][1] * p.x >= 0 && offsets[i][0] * -p.z >= 0); /* x east, z south */
        DpGeoFrame back = {0};
        assert_int_equal(dp_scene_scene_to_geo(geo, p, &back), DP_STATUS_OK);
        double north_err_m = (back.lat_deg - lat) * m_lat;
        double east_err_m = (back.lon_deg - lon) * m_lat * cos(lat * 3.14159265358979323846 / 180.0);
        assert_true(fabs(north_err_m) < 0.01 && fabs(east_err_m) < 0.01 && fabs(back.height_m - h) < 0.01);
    }

    /* Arguments: NULLs and values out of range, outputs untouched. */
    p.x = 7;
    assert_int_equal(dp_scene_geo_to_scene(geo, NAN, 0, 0, &p), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_scene_geo_to_scene(geo, 91.0, 0, 0, &p), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_scene_geo_to_scene(geo, 0, 0, INFINITY, &p), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_true(p.x == 7);
    assert_int_equal(dp_scene_geo_to_scene(geo, 0, 0, 0, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_scene_geo_to_scene(NULL, 0, 0, 0, &p), DP_STATUS_ERR_NULL_ARGUMENT);
    DpVec3d distant = {DP_GEO_MAX_DISTANCE_M * 2, 0, 0};
    g.lat_deg = -1;
    assert_int_equal(dp_scene_scene_to_geo(geo, distant, &g), DP_STATUS_ERR_INVALID_ARGUMENT);
    distant.x = NAN;
    assert_int_equal(dp_scene_scene_to_geo(geo, distant, &g), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_true(g.lat_deg == -1);
    assert_int_equal(dp_scene_scene_to_geo(geo, p, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_scene_scene_to_geo(NULL, p, &g), DP_STATUS_ERR_NULL_ARGUMENT);

    /* Saved and loaded, the frame survives bit for bit (format version 2); a scene without one
     * is still version 1. */
    char path[512], name[64];
    snprintf(name, sizeof name, "dp-c-geo-%ld.dpscene", (long)getpid());
    dp_test_temp_path(path, sizeof path, name);
    assert_int_equal(dp_scene_save(geo, path), DP_STATUS_OK);
    size_t len = 0;
    unsigned char *bytes = read_all(path, &len);
    assert_int_equal(bytes[4], 2);
    DpScene *loaded = NULL;
    assert_int_equal(dp_scene_load_memory(bytes, len, &loaded), DP_STATUS_OK);
    free(bytes);
    assert_int_equal(dp_scene_geo_frame(loaded, &g), DP_STATUS_OK);
    assert_memory_equal(&g, &origin, sizeof g);
    DpScene *cleared = NULL;
    assert_int_equal(dp_scene_with_geo_frame(loaded, NULL, &cleared), DP_STATUS_OK);
    assert_int_equal(dp_scene_geo_frame(cleared, &g), DP_STATUS_ERR_NOT_FOUND);
    assert_int_equal(dp_scene_save(cleared, path), DP_STATUS_OK);
    bytes = read_all(path, &len);
    assert_int_equal(bytes[4], 1);
    free(bytes);
    remove(path);
    dp_scene_free(cleared);
    dp_scene_free(loaded);
    dp_scene_free(geo);
}

static void expect_loads_like_g_scene(const char *path) {
    DpScene *a = NULL;
    assert_int_equal(dp_scene_load_file(path, &a), DP_STATUS_OK);
    DpSceneInfo ia = {.struct_size = sizeof ia}, ig = {.struct_size = sizeof ig};
    assert_int_equal(dp_scene_info(a, &ia), DP_STATUS_OK);
    assert_int_equal(dp_scene_info(g_scene, &ig), DP_STATUS_OK);
    assert_int_equal(ia.leaf_count, ig.leaf_count);
    dp_scene_free(a);
}

/* Paths and atomic replace, where Windows differs: a UTF-8 path with non-ASCII characters in the
 * folder and the file name (and backslashes on Windows; the file is checked through the wide API
 * there), saving over an existing file (replaced, no temporary file left), and saving over a file
 * another handle holds open (C's fopen shares no delete access on Windows, so the replace may be
 * refused there: either way, the old or the new scene whole and no temporary file left). */
static void test_save_unicode_path_and_replace(void **state) {
    (void)state;
    char dir[512], path[600], name[64];
    snprintf(name, sizeof name, "dp-c-test-\xc3\xbc\xc3\x9f-%ld", (long)getpid()); /* "ü", "ß" */
    dp_test_temp_path(dir, sizeof dir, name);
    assert_int_equal(dp_test_mkdir(dir), 0);
    snprintf(path, sizeof path, "%s" DP_SEP "sc\xc3\xa8ne \xe2\x9c\x93 \xe9\xbe\x99.dpscene", dir); /* "è", "✓", "龙" */

    assert_int_equal(dp_scene_save(g_scene, path), DP_STATUS_OK);
    FILE *f = dp_test_fopen(path, "rb");
    assert_non_null(f); /* under exactly that Unicode name */
    fclose(f);
    expect_loads_like_g_scene(path);
    assert_int_equal(dp_test_count_entries(dir), 1);

    /* Over an existing file (not a scene): replaced by the whole new scene. */
    f = dp_test_fopen(path, "wb");
    assert_non_null(f);
    fputs("not a scene", f);
    fclose(f);
    DpScene *junk = (DpScene *)0x1;
    assert_int_equal(dp_scene_load_file(path, &junk), DP_STATUS_ERR_CORRUPT_DATA);
    assert_int_equal(dp_scene_save(g_scene, path), DP_STATUS_OK);
    expect_loads_like_g_scene(path);
    assert_int_equal(dp_test_count_entries(dir), 1);

    /* Over a file held open by a reader, which also does not stop loading it. */
    f = dp_test_fopen(path, "rb");
    assert_non_null(f);
    expect_loads_like_g_scene(path);
    DpStatus s = dp_scene_save(g_scene, path);
    if (s != DP_STATUS_OK) {
        char msg[512];
        size_t n = 0;
        assert_int_equal(s, DP_STATUS_ERR_IO);
        assert_int_equal(dp_last_error_message(msg, sizeof msg, &n), DP_STATUS_OK);
        printf("  saving over an open file: refused (%s)\n", msg);
    } else {
        printf("  saving over an open file: replaced\n");
    }
    fclose(f);
    expect_loads_like_g_scene(path);
    assert_int_equal(dp_test_count_entries(dir), 1);

    assert_int_equal(dp_test_remove(path), 0);
    assert_int_equal(dp_test_rmdir(dir), 0);
}

static DpPlanner *make_planner(void) {
    DpPlannerParams p;
    assert_int_equal(dp_planner_params_default(&p), DP_STATUS_OK);
    p.seed = 3;
    DpPlanner *pl = NULL;
    assert_int_equal(dp_planner_create(g_scene, &p, &pl), DP_STATUS_OK);
    uint32_t story[2] = {action("sit"), action("swim")};
    assert_int_equal(dp_planner_set_story(pl, story, 2, NULL, NULL), DP_STATUS_OK);
    return pl;
}

static void test_plan_and_read_every_result(void **state) {
    (void)state;
    DpPlanner *pl = make_planner();
    DpReplanRequest r = dp_test_request();
    uint64_t t = 0;
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_OK);
    assert_true(t != 0);
    uint32_t st = 99;
    assert_int_equal(dp_planner_poll(pl, t, &st), DP_STATUS_OK);
    assert_true(st <= DP_JOB_STATE_CANCELLED);
    assert_int_equal(dp_planner_wait(pl, t, 60000, &st), DP_STATUS_OK);
    assert_int_equal(st, DP_JOB_STATE_DONE);
    DpResult *res = NULL;
    assert_int_equal(dp_planner_take_result(pl, t, &res), DP_STATUS_OK);

    size_t need = 0;
    assert_int_equal(dp_result_control_points(res, NULL, 0, &need), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    assert_true(need >= 4 && need % 4 == 0);
    DpVec3 *cp = calloc(need, sizeof *cp);
    size_t got = 0;
    assert_int_equal(dp_result_control_points(res, cp, need - 1, &got), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    assert_int_equal(got, need);
    assert_int_equal(dp_result_control_points(res, cp, need, &got), DP_STATUS_OK);
    DpWaypoint wp[2];
    assert_int_equal(dp_result_waypoints(res, wp, 2, &got), DP_STATUS_OK);
    assert_int_equal(got, 2);
    assert_int_equal(wp[0].action, action("sit"));
    assert_int_equal(wp[1].action, action("swim"));
    assert_true(wp[1].compatibility > 0.9f); /* swims in the pond */
    for (int k = 0; k < 2; k++) {
        /* The look direction points from the eye at the waypoint; the flag follows visibility. */
        float dx = wp[k].position.x - r.pose.eye.x, dy = wp[k].position.y - r.pose.eye.y;
        float dz = wp[k].position.z - r.pose.eye.z;
        float yaw = atan2f(-dx, -dz) * 57.29578f, pitch = atan2f(dy, sqrtf(dx * dx + dz * dz)) * 57.29578f;
        assert_true(fabsf(yaw - wp[k].look_yaw_deg) < 0.01f && fabsf(pitch - wp[k].look_pitch_deg) < 0.01f);
        assert_int_equal((wp[k].flags & DP_WAYPOINT_OUT_OF_VIEW) != 0, wp[k].visibility == 0.0f);
    }
    DpCostBreakdown c;
    assert_int_equal(dp_result_costs(res, &c), DP_STATUS_OK);
    assert_true(c.total > 0.0f && c.total >= c.compatibility);
    DpPlanMetrics m;
    assert_int_equal(dp_result_metrics(res, &m), DP_STATUS_OK);
    assert_true(m.length_m > 0.0f && m.visible_fraction >= 0.0f && m.visible_fraction <= 1.0f);
    float len = 0;
    assert_int_equal(dp_result_length(res, &len), DP_STATUS_OK);
    assert_true(fabsf(len - m.length_m) < 1e-3f);
    DpVec3 p0, tan0, pe;
    assert_int_equal(dp_result_evaluate(res, 0.0f, &p0, &tan0), DP_STATUS_OK);
    assert_true(fabsf(p0.x - cp[0].x) < 1e-4f && fabsf(p0.z - cp[0].z) < 1e-4f);
    assert_int_equal(dp_result_evaluate(res, wp[1].curve_t, &pe, NULL), DP_STATUS_OK);
    assert_true(fabsf(pe.x - wp[1].position.x) < 1e-3f && fabsf(pe.z - wp[1].position.z) < 1e-3f);
    assert_int_equal(dp_result_evaluate_at_length(res, len, &pe, &tan0), DP_STATUS_OK);
    assert_true(fabsf(tan0.x * tan0.x + tan0.y * tan0.y + tan0.z * tan0.z - 1.0f) < 1e-3f);
    assert_int_equal(dp_result_evaluate(res, NAN, &pe, NULL), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_result_evaluate_at_length(res, INFINITY, &pe, NULL), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_result_costs(NULL, &c), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_result_metrics(res, NULL), DP_STATUS_ERR_NULL_ARGUMENT);

    /* Replan from the creature's spot on the curve: the new curve starts there. */
    DpVec3 here, dir;
    assert_int_equal(dp_result_evaluate(res, 0.5f, &here, &dir), DP_STATUS_OK);
    r.has_creature = 1;
    r.creature_position = here;
    r.creature_heading = dir;
    r.actions_done = 1;
    r.pose.eye.x += 1.0f;
    uint64_t t2 = 0;
    assert_int_equal(dp_planner_request_replan(pl, &r, &t2), DP_STATUS_OK);
    assert_true(t2 > t);
    assert_int_equal(dp_planner_wait(pl, t2, 60000, &st), DP_STATUS_OK);
    assert_int_equal(st, DP_JOB_STATE_DONE);
    DpResult *res2 = NULL;
    assert_int_equal(dp_planner_take_result(pl, t2, &res2), DP_STATUS_OK);
    assert_int_equal(dp_result_waypoints(res2, wp, 2, &got), DP_STATUS_OK);
    assert_int_equal(got, 1);
    assert_int_equal(dp_result_evaluate(res2, 0.0f, &p0, NULL), DP_STATUS_OK);
    assert_true(fabsf(p0.x - here.x) < 1e-3f && fabsf(p0.y - here.y) < 1e-3f && fabsf(p0.z - here.z) < 1e-3f);
    dp_planner_free(pl);
    /* Results outlive their planner. */
    assert_int_equal(dp_result_length(res2, &len), DP_STATUS_OK);
    dp_result_free(res);
    dp_result_free(res2);
    dp_result_free(NULL);
    free(cp);
}

/* An action with no place at the compatibility floor (sleep: no trees, lawn 0.3 < 0.5) is
 * placed and flagged, dropped and listed, or fails naming it, as the parameters ask. */
static DpResult *plan_with_floor_policy(uint32_t policy, DpStatus *take) {
    DpPlannerParams p;
    assert_int_equal(dp_planner_params_default(&p), DP_STATUS_OK);
    assert_true(p.min_compatibility == 0.5f && p.below_floor == DP_BELOW_FLOOR_BEST_AVAILABLE);
    p.seed = 3;
    p.below_floor = policy;
    DpPlanner *pl = NULL;
    assert_int_equal(dp_planner_create(g_scene, &p, &pl), DP_STATUS_OK);
    uint32_t story[2] = {action("swim"), action("sleep")};
    assert_int_equal(dp_planner_set_story(pl, story, 2, NULL, NULL), DP_STATUS_OK);
    DpReplanRequest r = dp_test_request();
    uint64_t t = 0;
    uint32_t st = 0;
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_OK);
    assert_int_equal(dp_planner_wait(pl, t, 60000, &st), DP_STATUS_OK);
    DpResult *res = NULL;
    *take = dp_planner_take_result(pl, t, &res);
    dp_planner_free(pl);
    return res;
}

static void test_compatibility_floor_policies(void **state) {
    (void)state;
    DpStatus take;
    DpWaypoint wp[2];
    size_t got = 0;
    DpPlanMetrics m;

    DpResult *best = plan_with_floor_policy(DP_BELOW_FLOOR_BEST_AVAILABLE, &take);
    assert_int_equal(take, DP_STATUS_OK);
    assert_int_equal(dp_result_waypoints(best, wp, 2, &got), DP_STATUS_OK);
    assert_int_equal(got, 2);
    assert_int_equal(wp[0].flags & DP_WAYPOINT_BELOW_FLOOR, 0);
    assert_true(wp[0].compatibility >= 0.5f);
    assert_int_equal(wp[1].flags & DP_WAYPOINT_BELOW_FLOOR, DP_WAYPOINT_BELOW_FLOOR);
    assert_true(wp[1].compatibility < 0.5f);
    uint32_t steps[4] = {99, 99, 99, 99};
    assert_int_equal(dp_result_dropped_steps(best, steps, 4, &got), DP_STATUS_OK);
    assert_int_equal(got, 0);
    dp_result_free(best);

    DpResult *drop = plan_with_floor_policy(DP_BELOW_FLOOR_DROP, &take);
    assert_int_equal(take, DP_STATUS_OK);
    assert_int_equal(dp_result_waypoints(drop, wp, 2, &got), DP_STATUS_OK);
    assert_int_equal(got, 1);
    assert_int_equal(wp[0].action, action("swim"));
    assert_int_equal(dp_result_metrics(drop, &m), DP_STATUS_OK);
    assert_int_equal(m.flags & DP_RESULT_STEPS_DROPPED, DP_RESULT_STEPS_DROPPED);
    assert_int_equal(dp_result_dropped_steps(drop, steps, 4, &got), DP_STATUS_OK);
    assert_int_equal(got, 1);
    assert_int_equal(steps[0], 1);
    dp_result_free(drop);

    assert_int_equal(wp[0].step, 0); /* swim is still step 0; sleep (1) has no waypoint */
    DpResult *none = plan_with_floor_policy(DP_BELOW_FLOOR_FAIL, &take);
    assert_int_equal(take, DP_STATUS_ERR_NO_CANDIDATES);
    assert_null(none);
    char msg[256];
    size_t len = 0;
    assert_int_equal(dp_last_error_message(msg, sizeof msg, &len), DP_STATUS_OK);
    assert_non_null(strstr(msg, "sleep"));

    DpPlannerParams p;
    DpPlanner *pl = NULL;
    assert_int_equal(dp_planner_params_default(&p), DP_STATUS_OK);
    p.below_floor = 3;
    assert_int_equal(dp_planner_create(g_scene, &p, &pl), DP_STATUS_ERR_INVALID_ARGUMENT);
    p.below_floor = DP_BELOW_FLOOR_DROP;
    p.min_compatibility = 1.5f;
    assert_int_equal(dp_planner_create(g_scene, &p, &pl), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_null(pl);
}

/* The search and view options: defaults as documented, out-of-range values refused with the
 * parameter's name in the message. */
static void test_search_and_view_options(void **state) {
    (void)state;
    DpPlannerParams p;
    DpPlanner *pl = NULL;
    assert_int_equal(dp_planner_params_default(&p), DP_STATUS_OK);
    assert_int_equal(p.chains, 4);
    assert_true(p.replan_hysteresis == 0.05f && p.keep_in_view == 1 && p.view_margin_deg == 0.0f);
    assert_true(p.min_step_separation_m == 2.0f);
    const struct {
        uint32_t chains, keep;
        float hysteresis, margin, separation;
        const char *name;
    } bad[] = {
        {0, 1, 0.05f, 0.0f, 2.0f, "chains"},
        {17, 1, 0.05f, 0.0f, 2.0f, "chains"},
        {4, 2, 0.05f, 0.0f, 2.0f, "keep_in_view"},
        {4, 1, -0.1f, 0.0f, 2.0f, "replan_hysteresis"},
        {4, 1, 0.05f, 61.0f, 2.0f, "view_margin_deg"},
        {4, 1, 0.05f, 0.0f, -1.0f, "min_step_separation"},
        {4, 1, 0.05f, 0.0f, NAN, "min_step_separation"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        DpPlannerParams q = p;
        q.chains = bad[i].chains;
        q.keep_in_view = bad[i].keep;
        q.replan_hysteresis = bad[i].hysteresis;
        q.view_margin_deg = bad[i].margin;
        q.min_step_separation_m = bad[i].separation;
        assert_int_equal(dp_planner_create(g_scene, &q, &pl), DP_STATUS_ERR_INVALID_ARGUMENT);
        assert_null(pl);
        char m[512];
        size_t len = 0;
        assert_int_equal(dp_last_error_message(m, sizeof m, &len), DP_STATUS_OK);
        assert_non_null(strstr(m, bad[i].name));
    }
    p.chains = 1;
    p.keep_in_view = 0;
    p.view_margin_deg = 15.0f;
    assert_int_equal(dp_planner_create(g_scene, &p, &pl), DP_STATUS_OK);
    dp_planner_free(pl);
}

static void test_planner_argument_errors(void **state) {
    (void)state;
    DpPlannerParams p;
    assert_int_equal(dp_planner_params_default(NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_planner_params_default(&p), DP_STATUS_OK);
    DpPlanner *pl = (DpPlanner *)0x1;
    p.mode = 7;
    assert_int_equal(dp_planner_create(g_scene, &p, &pl), DP_STATUS_ERR_INVALID_ARGUMENT);
    p.mode = DP_MODE_FLYING;
    p.lambda_d = NAN;
    assert_int_equal(dp_planner_create(g_scene, &p, &pl), DP_STATUS_ERR_INVALID_ARGUMENT);
    p.lambda_d = 0.2f;
    p.struct_size = 8;
    assert_int_equal(dp_planner_create(g_scene, &p, &pl), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_planner_create(NULL, NULL, &pl), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_ptr_equal(pl, (DpPlanner *)0x1);
    assert_int_equal(dp_planner_create(g_scene, NULL, &pl), DP_STATUS_OK);

    DpReplanRequest r = dp_test_request();
    uint64_t t = 0;
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_ERR_INVALID_ARGUMENT); /* no story */
    uint32_t bad[1] = {42};
    assert_int_equal(dp_planner_set_story(pl, bad, 1, NULL, NULL), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_planner_set_story(pl, bad, 0, NULL, NULL), DP_STATUS_ERR_LIMIT);
    assert_int_equal(dp_planner_set_story(pl, NULL, 1, NULL, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    uint32_t story[1] = {action("sit")};
    uint8_t mask[1] = {1};
    DpVec3 fixed[1] = {{NAN, 0, 0}};
    assert_int_equal(dp_planner_set_story(pl, story, 1, fixed, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_planner_set_story(pl, story, 1, fixed, mask), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_planner_set_story(pl, story, 1, NULL, NULL), DP_STATUS_OK);

    r.pose.eye.y = NAN;
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_ERR_INVALID_ARGUMENT);
    r = dp_test_request();
    r.pose.orientation.w = 3.0f; /* not a unit quaternion */
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_ERR_INVALID_ARGUMENT);
    r = dp_test_request();
    r.has_creature = 2;
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_ERR_INVALID_ARGUMENT);
    r.has_creature = 1;
    r.creature_heading.x = INFINITY;
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_ERR_INVALID_ARGUMENT);
    r = dp_test_request();
    r.struct_size = 0;
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(t, 0); /* never written on failure */
    assert_int_equal(dp_planner_request_replan(pl, NULL, &t), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_planner_request_replan(NULL, &r, &t), DP_STATUS_ERR_NULL_ARGUMENT);

    uint32_t st = 99;
    assert_int_equal(dp_planner_poll(pl, 0, &st), DP_STATUS_ERR_UNKNOWN_TICKET);
    assert_int_equal(dp_planner_poll(pl, 12345, &st), DP_STATUS_ERR_UNKNOWN_TICKET);
    assert_int_equal(dp_planner_wait(pl, 12345, 10, &st), DP_STATUS_ERR_UNKNOWN_TICKET);
    assert_int_equal(dp_planner_cancel(pl, 12345), DP_STATUS_ERR_UNKNOWN_TICKET);
    DpResult *res = (DpResult *)0x1;
    assert_int_equal(dp_planner_take_result(pl, 12345, &res), DP_STATUS_ERR_UNKNOWN_TICKET);
    assert_ptr_equal(res, (DpResult *)0x1);
    assert_int_equal(st, 99);
    assert_int_equal(dp_planner_poll(pl, 1, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_planner_cancel(NULL, 1), DP_STATUS_ERR_NULL_ARGUMENT);
    dp_planner_free(pl);
    dp_planner_free(NULL);
}

/* The handover: dp_result_length_nearest on a real curve (NULL arguments, non-finite points,
 * outputs untouched on failure), and a replan that joins the flown curve. */
static void test_handover_and_length_nearest(void **state) {
    (void)state;
    DpPlanner *pl = make_planner();
    DpReplanRequest r = dp_test_request();
    uint64_t t = 0;
    uint32_t st = 0;
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_OK);
    assert_int_equal(dp_planner_wait(pl, t, 60000, &st), DP_STATUS_OK);
    assert_int_equal(st, DP_JOB_STATE_DONE);
    DpResult *res = NULL;
    assert_int_equal(dp_planner_take_result(pl, t, &res), DP_STATUS_OK);
    float len = 0;
    assert_int_equal(dp_result_length(res, &len), DP_STATUS_OK);

    /* Points on the curve come back at their arc length, at distance ~0. */
    for (int k = 0; k <= 20; k++) {
        float s = len * (float)k / 20.0f, at = -1.0f, d = -1.0f;
        DpVec3 p;
        assert_int_equal(dp_result_evaluate_at_length(res, s, &p, NULL), DP_STATUS_OK);
        assert_int_equal(dp_result_length_nearest(res, p, &at, &d), DP_STATUS_OK);
        assert_true(d >= 0.0f && d < 1e-2f);
        DpVec3 q;
        assert_int_equal(dp_result_evaluate_at_length(res, at, &q, NULL), DP_STATUS_OK);
        assert_true(fabsf(q.x - p.x) < 1e-2f && fabsf(q.y - p.y) < 1e-2f && fabsf(q.z - p.z) < 1e-2f);
    }
    /* A point 2 m above the curve's middle: at most 2 m away. */
    DpVec3 mid;
    assert_int_equal(dp_result_evaluate_at_length(res, 0.5f * len, &mid, NULL), DP_STATUS_OK);
    mid.y += 2.0f;
    float at = -1.0f, d = -1.0f;
    assert_int_equal(dp_result_length_nearest(res, mid, &at, NULL), DP_STATUS_OK); /* distance optional */
    assert_true(at >= 0.0f && at <= len);
    assert_int_equal(dp_result_length_nearest(res, mid, &at, &d), DP_STATUS_OK);
    assert_true(d > 0.0f && d <= 2.0f + 1e-3f);

    /* Errors: NULL arguments and non-finite points; outputs untouched. */
    float at0 = 42.0f, d0 = 43.0f;
    assert_int_equal(dp_result_length_nearest(NULL, mid, &at0, &d0), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_result_length_nearest(res, mid, NULL, &d0), DP_STATUS_ERR_NULL_ARGUMENT);
    DpVec3 bad = mid;
    bad.x = NAN;
    assert_int_equal(dp_result_length_nearest(res, bad, &at0, &d0), DP_STATUS_ERR_INVALID_ARGUMENT);
    bad = mid;
    bad.z = -INFINITY;
    assert_int_equal(dp_result_length_nearest(res, bad, &at0, &d0), DP_STATUS_ERR_INVALID_ARGUMENT);
    char msg[128];
    size_t mlen = 0;
    assert_int_equal(dp_last_error_message(msg, sizeof msg, &mlen), DP_STATUS_OK);
    assert_non_null(strstr(msg, "point"));
    assert_true(at0 == 42.0f && d0 == 43.0f);

    /* A handover request: checked at once. */
    DpReplanRequest h = dp_test_request();
    h.creature_curve = res;
    h.creature_curve_length_m = 0.5f * len;
    h.creature_speed_mps = 3.0f;
    h.handover_lead_ms = 300.0f;
    h.actions_done = 1;
    uint64_t th = 0;
    assert_int_equal(dp_planner_request_replan(pl, &h, &th), DP_STATUS_ERR_INVALID_ARGUMENT); /* has_creature 0 */
    h.has_creature = 1;
    h.creature_speed_mps = -1.0f;
    assert_int_equal(dp_planner_request_replan(pl, &h, &th), DP_STATUS_ERR_INVALID_ARGUMENT);
    h.creature_speed_mps = 3.0f;
    h.handover_lead_ms = NAN;
    assert_int_equal(dp_planner_request_replan(pl, &h, &th), DP_STATUS_ERR_INVALID_ARGUMENT);
    h.handover_lead_ms = 300.0f;
    h.creature_curve_length_m = INFINITY;
    assert_int_equal(dp_planner_request_replan(pl, &h, &th), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(th, 0);
    h.creature_curve_length_m = 0.5f * len;
    assert_int_equal(dp_planner_request_replan(pl, &h, &th), DP_STATUS_OK);
    assert_int_equal(dp_planner_wait(pl, th, 60000, &st), DP_STATUS_OK);
    assert_int_equal(st, DP_JOB_STATE_DONE);
    DpResult *next = NULL;
    assert_int_equal(dp_planner_take_result(pl, th, &next), DP_STATUS_OK);
    /* 250 ms later the creature is 0.75 m on; the new curve has it there, 0.75 m from its start. */
    DpVec3 now, there;
    assert_int_equal(dp_result_evaluate_at_length(res, 0.5f * len + 0.75f, &now, NULL), DP_STATUS_OK);
    assert_int_equal(dp_result_length_nearest(next, now, &at, &d), DP_STATUS_OK);
    assert_true(d < 0.01f && fabsf(at - 0.75f) < 0.02f);
    assert_int_equal(dp_result_evaluate_at_length(next, at, &there, NULL), DP_STATUS_OK);
    assert_true(fabsf(there.x - now.x) < 0.01f && fabsf(there.y - now.y) < 0.01f && fabsf(there.z - now.z) < 0.01f);
    dp_result_free(next);
    dp_result_free(res);
    dp_planner_free(pl);
}

static void test_supersede_cancel_and_free_while_running(void **state) {
    (void)state;
    DpPlanner *pl = make_planner();
    DpReplanRequest r = dp_test_request();
    uint64_t t[4];
    for (int i = 0; i < 4; i++) {
        r.pose.eye.x = (float)i;
        assert_int_equal(dp_planner_request_replan(pl, &r, &t[i]), DP_STATUS_OK);
    }
    uint32_t st;
    assert_int_equal(dp_planner_wait(pl, t[3], 60000, &st), DP_STATUS_OK);
    assert_int_equal(st, DP_JOB_STATE_DONE);
    for (int i = 0; i < 3; i++) {
        assert_int_equal(dp_planner_poll(pl, t[i], &st), DP_STATUS_OK);
        assert_true(st == DP_JOB_STATE_CANCELLED || st == DP_JOB_STATE_DONE);
        DpResult *res = NULL;
        DpStatus s = dp_planner_take_result(pl, t[i], &res);
        assert_true(s == (st == DP_JOB_STATE_DONE ? DP_STATUS_OK : DP_STATUS_ERR_CANCELLED));
        dp_result_free(res);
    }
    /* Cancel twice, cancel a finished one: all fine. */
    uint64_t c = 0;
    assert_int_equal(dp_planner_request_replan(pl, &r, &c), DP_STATUS_OK);
    assert_int_equal(dp_planner_cancel(pl, c), DP_STATUS_OK);
    assert_int_equal(dp_planner_cancel(pl, c), DP_STATUS_OK);
    assert_int_equal(dp_planner_cancel(pl, t[3]), DP_STATUS_OK);
    assert_int_equal(dp_planner_wait(pl, c, 60000, &st), DP_STATUS_OK);
    assert_true(st == DP_JOB_STATE_CANCELLED || st == DP_JOB_STATE_DONE);
    DpResult *res = NULL;
    assert_int_equal(dp_planner_take_result(pl, t[3], &res), DP_STATUS_OK);
    dp_result_free(res);
    /* Free the scene first, then the planner with work in flight. */
    DpScene *own = NULL;
    assert_int_equal(dp_test_bake(&own), DP_STATUS_OK);
    DpPlanner *p2 = NULL;
    assert_int_equal(dp_planner_create(own, NULL, &p2), DP_STATUS_OK);
    uint32_t story[1] = {action("swim")};
    assert_int_equal(dp_planner_set_story(p2, story, 1, NULL, NULL), DP_STATUS_OK);
    dp_scene_free(own);
    uint64_t t2;
    assert_int_equal(dp_planner_request_replan(p2, &r, &t2), DP_STATUS_OK);
    assert_int_equal(dp_planner_wait(p2, t2, 60000, &st), DP_STATUS_OK);
    assert_int_equal(st, DP_JOB_STATE_DONE);
    assert_int_equal(dp_planner_request_replan(p2, &r, &t2), DP_STATUS_OK);
    dp_planner_free(p2);
    assert_int_equal(dp_planner_request_replan(pl, &r, &t2), DP_STATUS_OK);
    dp_planner_free(pl);
}

static int g_log_calls;
static char g_log_last[256];

static void on_log(void *userdata, uint32_t level, const char *msg) {
    (void)level;
    *(int *)userdata += 1;
    snprintf(g_log_last, sizeof g_log_last, "%s", msg);
}

static void test_log_callback(void **state) {
    (void)state;
    assert_int_equal(dp_set_log_callback(on_log, &g_log_calls), DP_STATUS_OK);
    uint32_t a;
    assert_int_equal(dp_scene_find_action(g_scene, "fly-to-the-moon", &a), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_true(g_log_calls >= 1);
    assert_non_null(strstr(g_log_last, "fly-to-the-moon"));
    assert_int_equal(dp_set_log_callback(NULL, NULL), DP_STATUS_OK);
    int before = g_log_calls;
    assert_int_equal(dp_scene_find_action(g_scene, "again", &a), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(g_log_calls, before);
}

#if defined(DRAGONPATH_ONNX)
/* Location compatibility from engine-rendered images (issue 5): sample, render, predict with the
 * committed fixture model on the real ONNX Runtime ($ORT_DYLIB_PATH), average per leaf (eq. 3). */
static void test_predictor_on_engine_images(void **state) {
    (void)state;
    assert_int_equal(dp_has_predictor(), 1);
    size_t n = 0;
    assert_int_equal(dp_scene_sample_locations(g_scene, 1, NULL, 0, &n), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    assert_true(n > 100);
    assert_int_equal(dp_scene_sample_locations(g_scene, 0, NULL, 0, &n), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_scene_sample_locations(g_scene, 1, NULL, 0, &n), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    DpLocationSample *smp = calloc(n, sizeof *smp);
    size_t got = 0;
    assert_int_equal(dp_scene_sample_locations(g_scene, 1, smp, n, &got), DP_STATUS_OK);
    assert_int_equal(got, n);

    DpPredictor *p = NULL;
    assert_int_equal(dp_predictor_load("tests/fixtures/missing.onnx", NULL, NULL, &p), DP_STATUS_ERR_IO);
    assert_int_equal(dp_predictor_load("tests/fixtures/predictor.onnx", NULL, "/nonexistent/libonnxruntime.so", &p),
                     DP_STATUS_ERR_UNAVAILABLE);
    assert_null(p); /* untouched on failure */
    assert_int_equal(dp_predictor_load(NULL, NULL, NULL, &p), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_predictor_load("tests/fixtures/predictor.onnx", NULL, NULL, &p), DP_STATUS_OK);
    uint32_t w = 0, h = 0, a = 0;
    assert_int_equal(dp_predictor_info(p, &w, &h, &a), DP_STATUS_OK);
    assert_int_equal(w, 8);
    assert_int_equal(h, 8);
    assert_int_equal(a, 5);

    /* The engine renders each location; here the library's own renderer stands in, at 12×10
     * so the library must resize to the model's 8×8. */
    const uint32_t iw = 12, ih = 10;
    const size_t img = (size_t)iw * ih * 3;
    uint8_t *rgb = malloc(n * img);
    for (size_t i = 0; i < n; i++)
        assert_int_equal(dp_scene_render_location(g_scene, &smp[i], iw, ih, rgb + i * img, img), DP_STATUS_OK);
    assert_int_equal(dp_scene_render_location(g_scene, &smp[0], iw, ih, rgb, img - 1), DP_STATUS_ERR_BUFFER_TOO_SMALL);

    DpScene *predicted = NULL;
    assert_int_equal(dp_scene_predict(g_scene, p, smp, n, NULL, iw, ih, NULL, NULL, &predicted), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_scene_predict(g_scene, p, smp, n, rgb, 0, ih, NULL, NULL, &predicted), DP_STATUS_ERR_INVALID_ARGUMENT);
    DpLocationSample bad = smp[0];
    bad.leaf = 0xFFFFFFFFu;
    assert_int_equal(dp_scene_predict(g_scene, p, &bad, 1, rgb, iw, ih, NULL, NULL, &predicted), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_null(predicted);
    assert_int_equal(dp_scene_predict(g_scene, p, smp, n, rgb, iw, ih, NULL, NULL, &predicted), DP_STATUS_OK);

    /* Leaves holding one location carry exactly that location's prediction. */
    float z[5];
    size_t zn = 0;
    assert_int_equal(dp_predictor_predict(p, rgb, iw, ih, 1, z, 4, &zn), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    assert_int_equal(zn, 5);
    zn = 9;
    assert_int_equal(dp_predictor_predict(p, NULL, iw, ih, 0, NULL, 0, &zn), DP_STATUS_OK);
    assert_int_equal(zn, 0); /* no images, no values */
    int checked = 0;
    for (size_t i = 0; i < n && checked < 20; i += 7) {
        int alone = (i == 0 || smp[i - 1].leaf != smp[i].leaf) && (i + 1 == n || smp[i + 1].leaf != smp[i].leaf);
        if (!alone) continue;
        assert_int_equal(dp_predictor_predict(p, rgb + i * img, iw, ih, 1, z, 5, &zn), DP_STATUS_OK);
        DpVec3 in_leaf = {smp[i].point.x, smp[i].point.y + 0.9f, smp[i].point.z};
        for (uint32_t k = 0; k < 5; k++) {
            float v = -1;
            assert_int_equal(dp_scene_compatibility_at(predicted, in_leaf, k, &v), DP_STATUS_OK);
            assert_true(fabsf(v - z[k]) <= 0.5f / 255.0f + 1e-5f);
        }
        checked++;
    }
    assert_true(checked > 5);

    /* An engine that predicts in batches itself (a bounded image buffer, not all of them at once)
     * and applies the values with the predictor's names and provenance gets the compatibility
     * dp_scene_predict gives, leaf for leaf and action for action. */
    char name[64];
    size_t name_len = 0;
    assert_int_equal(dp_predictor_action_name(p, 0, name, 2, &name_len), DP_STATUS_ERR_BUFFER_TOO_SMALL);
    assert_int_equal(name_len, strlen("drink"));
    assert_int_equal(dp_predictor_action_name(p, 5, name, sizeof name, &name_len), DP_STATUS_ERR_INVALID_ARGUMENT);
    char names5[5][64];
    const char *pnames[5];
    for (uint32_t k = 0; k < 5; k++) {
        assert_int_equal(dp_predictor_action_name(p, k, names5[k], sizeof names5[k], &name_len), DP_STATUS_OK);
        uint32_t idx = 99;
        assert_int_equal(dp_scene_find_action(predicted, names5[k], &idx), DP_STATUS_OK);
        assert_int_equal(idx, k); /* the predicted scene's actions, in column order */
        pnames[k] = names5[k];
    }
    char source[256];
    assert_int_equal(dp_predictor_source(p, source, sizeof source, &name_len), DP_STATUS_OK);
    assert_int_equal(strncmp(source, "model:predictor.onnx#", 21), 0);
    assert_int_equal(dp_predictor_source(NULL, source, sizeof source, &name_len), DP_STATUS_ERR_NULL_ARGUMENT);
    float *batched = malloc(n * 5 * sizeof *batched);
    const size_t per = 7; /* batches of 7 images: not the library's batch size */
    for (size_t i = 0; i < n; i += per) {
        size_t m = n - i < per ? n - i : per;
        assert_int_equal(dp_predictor_predict(p, rgb + i * img, iw, ih, m, batched + i * 5, (n - i) * 5, &zn), DP_STATUS_OK);
        assert_int_equal(zn, m * 5);
    }
    DpScene *applied = NULL;
    assert_int_equal(dp_scene_apply_location_values(g_scene, smp, n, batched, 5, pnames, source, &applied), DP_STATUS_OK);
    size_t leaves = 0, leaves2 = 0;
    dp_scene_export_surface_leaves(predicted, NULL, 0, NULL, 0, &leaves);
    DpLeafInfo *la = calloc(leaves, sizeof *la), *lb = calloc(leaves, sizeof *lb);
    for (uint32_t k = 0; k < 5; k++) {
        assert_int_equal(dp_scene_export_surface_leaves(predicted, NULL, k, la, leaves, &leaves2), DP_STATUS_OK);
        assert_int_equal(dp_scene_export_surface_leaves(applied, NULL, k, lb, leaves, &leaves2), DP_STATUS_OK);
        assert_int_equal(leaves2, leaves);
        assert_int_equal(memcmp(la, lb, leaves * sizeof *la), 0);
    }
    free(la);
    free(lb);
    dp_scene_free(applied);
    free(batched);

    /* Values from the engine's own model, averaged the same way: one action, 0.25 everywhere. */
    float *vals = malloc(n * sizeof *vals);
    for (size_t i = 0; i < n; i++) vals[i] = 0.25f;
    const char *names[] = {"rest"};
    DpScene *own = NULL;
    assert_int_equal(dp_scene_apply_location_values(g_scene, smp, n, vals, 1, names, "sentis:v1", &own), DP_STATUS_OK);
    DpVec3 lawn = {smp[0].point.x, smp[0].point.y + 0.9f, smp[0].point.z};
    float v = -1;
    uint32_t rest = 9;
    assert_int_equal(dp_scene_find_action(own, "rest", &rest), DP_STATUS_OK);
    assert_int_equal(rest, 0);
    assert_int_equal(dp_scene_compatibility_at(own, lawn, 0, &v), DP_STATUS_OK);
    assert_true(fabsf(v - 0.25f) <= 0.5f / 255.0f);
    vals[3] = 1.5f;
    DpScene *none = NULL;
    assert_int_equal(dp_scene_apply_location_values(g_scene, smp, n, vals, 1, names, NULL, &none), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_null(none);
    const char *dup[] = {"rest", "REST"};
    assert_int_equal(dp_scene_apply_location_values(g_scene, smp, 0, vals, 2, dup, NULL, &none), DP_STATUS_ERR_INVALID_ARGUMENT);

    dp_scene_free(own);
    dp_scene_free(predicted);
    dp_predictor_free(p);
    dp_predictor_free(NULL);
    free(vals);
    free(rgb);
    free(smp);
}
#else
/* A build without the predictor says so, and has none of its functions. */
static void test_predictor_on_engine_images(void **state) {
    (void)state;
    assert_int_equal(dp_has_predictor(), 0);
}
#endif


#if defined(DRAGONPATH_LIVE)
/* The C test scene (lawn, wall, pond) sent to a live world as three chunks. */
static const float k_lawn[] = {-64, 0, -64, 64, 0, -64, 64, 0, 64, -64, 0, 64};
static const uint32_t k_quad[] = {0, 2, 1, 0, 3, 2};
static const float k_wall[] = {-8, 0, -31, 8, 0, -31, 8, 12, -31, -8, 12, -31};
static const float k_pond[] = {-30, 0.05f, -70, -20, 0.05f, -70, -20, 0.05f, -60, -30, 0.05f, -60};

static DpWorld *make_world(void) {
    DpWorldParams wp;
    assert_int_equal(dp_world_params_default(&wp), DP_STATUS_OK);
    wp.bounds_min = (DpVec3){-64, -1, -80};
    wp.bounds_max = (DpVec3){64, 40, 64};
    wp.min_voxel_m = 1.0f;
    wp.max_leaf_m = 16.0f;
    wp.clearance_m = 0.5f;
    wp.ceiling_y_m = 60.0f;
    wp.default_label = 1; /* grass */
    DpWorld *w = NULL;
    assert_int_equal(dp_world_create(&wp, &w), DP_STATUS_OK);
    assert_non_null(w);
    return w;
}

static void test_world_chunks_queries_and_obstacles(void **state) {
    (void)state;
    DpWorld *w = make_world();
    uint64_t sv = 0, ov = 0;
    assert_int_equal(dp_world_versions(w, &sv, &ov), DP_STATUS_OK);
    assert_int_equal(sv, 1);
    /* Empty world: all sky, a point on the future lawn is free. */
    DpPointInfo pi;
    assert_int_equal(dp_world_query_point(w, (DpVec3){0, 0.2f, 0}, 2.0f, &pi), DP_STATUS_OK);
    assert_int_equal(pi.flags & DP_LEAF_SOLID, 0);
    DpUpdateInfo ui;
    memset(&ui, 0, sizeof ui);
    assert_int_equal(dp_world_update_chunk(w, 1, k_lawn, 4, k_quad, 2, NULL, &ui), DP_STATUS_OK);
    assert_int_equal(ui.scene_version, 2);
    assert_true(ui.nodes_rebuilt > 0 && ui.leaves_inserted > 0 && ui.update_ms >= 0.0f);
    const uint8_t wall_labels[] = {4, 4}; /* building */
    assert_int_equal(dp_world_update_chunk(w, 2, k_wall, 4, k_quad, 2, wall_labels, NULL), DP_STATUS_OK);
    const uint8_t pond_labels[] = {2, 2}; /* water */
    assert_int_equal(dp_world_update_chunk(w, 3, k_pond, 4, k_quad, 2, pond_labels, NULL), DP_STATUS_OK);
    assert_int_equal(dp_world_versions(w, &sv, NULL), DP_STATUS_OK);
    assert_int_equal(sv, 4);

    /* The lawn is solid grass now; above it is free with a clearance of about a metre. */
    assert_int_equal(dp_world_query_point(w, (DpVec3){0, 0.2f, 0}, 2.0f, &pi), DP_STATUS_OK);
    assert_true(pi.flags & DP_LEAF_SOLID);
    assert_int_equal(pi.label, 1);
    assert_true(pi.clearance_m == 0.0f && isinf(pi.obstacle_distance_m));
    assert_int_equal(dp_world_query_point(w, (DpVec3){10, 3.5f, 10}, 8.0f, &pi), DP_STATUS_OK);
    assert_int_equal(pi.flags & DP_LEAF_SOLID, 0);
    assert_true(pi.flyable == 1 && pi.clearance_m > 1.5f && pi.clearance_m < 4.0f);

    /* A segment towards the wall hits it at about 30 m; one over it hits nothing. */
    DpScene *snap = NULL;
    assert_int_equal(dp_world_scene(w, &snap), DP_STATUS_OK);
    DpSegmentHit h;
    assert_int_equal(dp_scene_first_hit(snap, (DpVec3){0, 5, 0}, (DpVec3){0, 5, -60}, &h), DP_STATUS_OK);
    assert_int_equal(h.hit, 1);
    assert_int_equal(h.label, 4);
    assert_true(fabsf(h.distance_m - 30.0f) < 2.5f);
    char lname[16];
    size_t ln = 0;
    assert_int_equal(dp_scene_label_name(snap, h.label, lname, sizeof lname, &ln), DP_STATUS_OK);
    assert_string_equal(lname, "building");
    assert_int_equal(dp_scene_label_name(snap, 255, lname, sizeof lname, &ln), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_scene_label_name(snap, 1u << 20, lname, sizeof lname, &ln), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_scene_first_hit(snap, (DpVec3){0, 20, 0}, (DpVec3){0, 20, -60}, &h), DP_STATUS_OK);
    assert_int_equal(h.hit, 0);
    DpPointInfo sp;
    assert_int_equal(dp_scene_query_point(snap, (DpVec3){0, 0.2f, 0}, 0.0f, &sp), DP_STATUS_OK);
    assert_true(sp.flags & DP_LEAF_SOLID);

    /* A snapshot is immutable: taking the wall away changes the world, not the snapshot. */
    assert_int_equal(dp_world_remove_chunk(w, 2, &ui), DP_STATUS_OK);
    assert_int_equal(ui.scene_version, 5);
    assert_int_equal(dp_scene_first_hit(snap, (DpVec3){0, 5, 0}, (DpVec3){0, 5, -60}, &h), DP_STATUS_OK);
    assert_int_equal(h.hit, 1);
    DpScene *snap2 = NULL;
    assert_int_equal(dp_world_scene(w, &snap2), DP_STATUS_OK);
    assert_int_equal(dp_scene_first_hit(snap2, (DpVec3){0, 5, 0}, (DpVec3){0, 5, -60}, &h), DP_STATUS_OK);
    assert_int_equal(h.hit, 0);
    dp_scene_free(snap2);
    dp_scene_free(snap);

    /* Obstacles: a person standing at (5, 0, 5) makes the point beside them unflyable. */
    DpObstacle ob;
    memset(&ob, 0, sizeof ob);
    ob.struct_size = sizeof ob;
    ob.kind = DP_OBSTACLE_KIND_CAPSULE;
    ob.a = (DpVec3){5, 0, 5};
    ob.b = (DpVec3){5, 1.8f, 5};
    ob.radius_m = 0.3f;
    assert_int_equal(dp_world_set_obstacle(w, 7, &ob), DP_STATUS_OK);
    assert_int_equal(dp_world_query_point(w, (DpVec3){5.5f, 1.0f, 5}, 2.0f, &pi), DP_STATUS_OK);
    assert_true(fabsf(pi.obstacle_distance_m - 0.2f) < 1e-4f);
    assert_int_equal(pi.flyable, 0);
    ob.a.x = ob.b.x = 20; /* moved away */
    assert_int_equal(dp_world_set_obstacle(w, 7, &ob), DP_STATUS_OK);
    assert_int_equal(dp_world_query_point(w, (DpVec3){5.5f, 1.0f, 5}, 2.0f, &pi), DP_STATUS_OK);
    assert_true(pi.obstacle_distance_m > 14.0f);
    assert_int_equal(dp_world_versions(w, NULL, &ov), DP_STATUS_OK);
    assert_int_equal(ov, 3);
    assert_int_equal(dp_world_remove_obstacle(w, 7), DP_STATUS_OK);
    assert_int_equal(dp_world_remove_obstacle(w, 7), DP_STATUS_ERR_INVALID_ARGUMENT);
    dp_world_free(w);
    dp_world_free(NULL);
}

static void test_world_argument_errors(void **state) {
    (void)state;
    DpWorld *w = make_world();
    DpWorld *none = (DpWorld *)0x1;
    DpWorldParams wp;
    assert_int_equal(dp_world_params_default(NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_world_params_default(&wp), DP_STATUS_OK);
    assert_int_equal(dp_world_create(&wp, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    DpWorldParams bad = wp;
    bad.min_voxel_m = NAN;
    DpWorld *out = none;
    assert_int_equal(dp_world_create(&bad, &out), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_ptr_equal(out, none); /* out-parameters are written only on success */
    bad = wp;
    bad.struct_size = 4;
    assert_int_equal(dp_world_create(&bad, &out), DP_STATUS_ERR_INVALID_ARGUMENT);
    bad = wp;
    bad.default_label = 200;
    assert_int_equal(dp_world_create(&bad, &out), DP_STATUS_ERR_INVALID_ARGUMENT);
    bad = wp;
    bad.bounds_max = bad.bounds_min;
    assert_int_equal(dp_world_create(&bad, &out), DP_STATUS_ERR_INVALID_ARGUMENT);

    /* Chunks: NULL arrays, an index past the vertices, a NaN vertex, a bad label, a limit. */
    assert_int_equal(dp_world_update_chunk(NULL, 1, k_lawn, 4, k_quad, 2, NULL, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_world_update_chunk(w, 1, NULL, 4, k_quad, 2, NULL, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_world_update_chunk(w, 1, k_lawn, 4, NULL, 2, NULL, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    const uint32_t past[] = {0, 1, 4};
    assert_int_equal(dp_world_update_chunk(w, 1, k_lawn, 4, past, 1, NULL, NULL), DP_STATUS_ERR_INVALID_ARGUMENT);
    float nan_v[12];
    memcpy(nan_v, k_lawn, sizeof nan_v);
    nan_v[4] = NAN;
    assert_int_equal(dp_world_update_chunk(w, 1, nan_v, 4, k_quad, 2, NULL, NULL), DP_STATUS_ERR_INVALID_ARGUMENT);
    const uint8_t bad_labels[] = {0, 99};
    assert_int_equal(dp_world_update_chunk(w, 1, k_lawn, 4, k_quad, 2, bad_labels, NULL), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_world_update_chunk(w, 1, k_lawn, 1u << 30, k_quad, 2, NULL, NULL), DP_STATUS_ERR_LIMIT);
    uint64_t sv = 0;
    assert_int_equal(dp_world_versions(w, &sv, NULL), DP_STATUS_OK);
    assert_int_equal(sv, 1); /* nothing above changed the world */
    /* An empty chunk is a valid chunk; removing an unknown one is an error. */
    assert_int_equal(dp_world_update_chunk(w, 9, NULL, 0, NULL, 0, NULL, NULL), DP_STATUS_OK);
    assert_int_equal(dp_world_remove_chunk(w, 9, NULL), DP_STATUS_OK);
    assert_int_equal(dp_world_remove_chunk(w, 9, NULL), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_world_remove_chunk(NULL, 9, NULL), DP_STATUS_ERR_NULL_ARGUMENT);

    /* Obstacles: NULL, bad kind, NaN, negative radius, degenerate rotation, struct_size. */
    DpObstacle ob;
    memset(&ob, 0, sizeof ob);
    ob.struct_size = sizeof ob;
    ob.kind = DP_OBSTACLE_KIND_SPHERE;
    ob.radius_m = 1.0f;
    assert_int_equal(dp_world_set_obstacle(w, 1, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_world_set_obstacle(NULL, 1, &ob), DP_STATUS_ERR_NULL_ARGUMENT);
    DpObstacle b = ob;
    b.kind = 3;
    assert_int_equal(dp_world_set_obstacle(w, 1, &b), DP_STATUS_ERR_INVALID_ARGUMENT);
    b = ob;
    b.a.y = NAN;
    assert_int_equal(dp_world_set_obstacle(w, 1, &b), DP_STATUS_ERR_INVALID_ARGUMENT);
    b = ob;
    b.radius_m = -1.0f;
    assert_int_equal(dp_world_set_obstacle(w, 1, &b), DP_STATUS_ERR_INVALID_ARGUMENT);
    b = ob;
    b.kind = DP_OBSTACLE_KIND_BOX;
    b.b = (DpVec3){1, 1, 1};
    assert_int_equal(dp_world_set_obstacle(w, 1, &b), DP_STATUS_ERR_INVALID_ARGUMENT); /* rotation 0 */
    b.rotation.w = 1.0f;
    assert_int_equal(dp_world_set_obstacle(w, 1, &b), DP_STATUS_OK);
    b.struct_size = 8;
    assert_int_equal(dp_world_set_obstacle(w, 1, &b), DP_STATUS_ERR_INVALID_ARGUMENT);

    /* Queries: outside the root, NaN, NULL out. */
    DpPointInfo pi;
    assert_int_equal(dp_world_query_point(w, (DpVec3){1e6f, 0, 0}, 1.0f, &pi), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_world_query_point(w, (DpVec3){NAN, 0, 0}, 1.0f, &pi), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_world_query_point(w, (DpVec3){0, 0, 0}, 1.0f, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    DpScene *snap = NULL;
    assert_int_equal(dp_world_scene(w, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_world_scene(w, &snap), DP_STATUS_OK);
    DpSegmentHit h;
    assert_int_equal(dp_scene_first_hit(snap, (DpVec3){0, 0, 0}, (DpVec3){INFINITY, 0, 0}, &h), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_scene_first_hit(snap, (DpVec3){0, 0, 0}, (DpVec3){1, 0, 0}, NULL), DP_STATUS_ERR_NULL_ARGUMENT);
    dp_scene_free(snap);
    dp_world_free(w);
}

static void test_live_planner_sees_the_world_and_reports_a_blocked_curve(void **state) {
    (void)state;
    DpWorld *w = make_world();
    const uint8_t wall_labels[] = {4, 4}, pond_labels[] = {2, 2};
    assert_int_equal(dp_world_update_chunk(w, 1, k_lawn, 4, k_quad, 2, NULL, NULL), DP_STATUS_OK);
    assert_int_equal(dp_world_update_chunk(w, 2, k_wall, 4, k_quad, 2, wall_labels, NULL), DP_STATUS_OK);
    assert_int_equal(dp_world_update_chunk(w, 3, k_pond, 4, k_quad, 2, pond_labels, NULL), DP_STATUS_OK);
    DpPlannerParams p;
    assert_int_equal(dp_planner_params_default(&p), DP_STATUS_OK);
    p.seed = 3;
    DpPlanner *pl = NULL;
    assert_int_equal(dp_planner_create_live(NULL, &p, &pl), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_planner_create_live(w, &p, &pl), DP_STATUS_OK);
    DpScene *snap = NULL;
    assert_int_equal(dp_world_scene(w, &snap), DP_STATUS_OK);
    uint32_t sit = 99, swim = 99;
    assert_int_equal(dp_scene_find_action(snap, "sit", &sit), DP_STATUS_OK);
    assert_int_equal(dp_scene_find_action(snap, "swim", &swim), DP_STATUS_OK);
    uint32_t story[2] = {sit, swim};
    assert_int_equal(dp_planner_set_story(pl, story, 2, NULL, NULL), DP_STATUS_OK);
    /* The creature starts 25 m up and to the right: a curve of some length. */
    DpReplanRequest r = dp_test_request();
    r.has_creature = 1;
    r.creature_position = (DpVec3){25, 25, -20};
    r.creature_heading = (DpVec3){-1, 0, 0};
    uint64_t t = 0;
    uint32_t st = 0;
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_OK);
    assert_int_equal(dp_planner_wait(pl, t, 60000, &st), DP_STATUS_OK);
    assert_int_equal(st, DP_JOB_STATE_DONE);
    DpResult *res = NULL;
    assert_int_equal(dp_planner_take_result(pl, t, &res), DP_STATUS_OK);
    DpWaypoint wp[2];
    size_t got = 0;
    assert_int_equal(dp_result_waypoints(res, wp, 2, &got), DP_STATUS_OK);
    assert_true(wp[1].compatibility > 0.9f); /* swims in the pond the world was sent */
    DpBlockCheck c;
    assert_int_equal(dp_planner_check_result(pl, res, 0.0f, &c), DP_STATUS_OK);
    assert_int_equal(c.blocked, 0);
    /* A 0.2 m ball on the curve halfway: the check stops within the ball plus the 0.5 m
     * clearance before it; from the end point on, it is blocked only if the end is that near. */
    float len = 0.0f;
    assert_int_equal(dp_result_length(res, &len), DP_STATUS_OK);
    assert_true(len > 20.0f);
    DpVec3 mid, end;
    assert_int_equal(dp_result_evaluate_at_length(res, 0.5f * len, &mid, NULL), DP_STATUS_OK);
    assert_int_equal(dp_result_evaluate_at_length(res, len, &end, NULL), DP_STATUS_OK);
    DpObstacle ob;
    memset(&ob, 0, sizeof ob);
    ob.struct_size = sizeof ob;
    ob.kind = DP_OBSTACLE_KIND_SPHERE;
    ob.a = mid;
    ob.radius_m = 0.2f;
    assert_int_equal(dp_world_set_obstacle(w, 1, &ob), DP_STATUS_OK);
    assert_int_equal(dp_planner_check_result(pl, res, 0.0f, &c), DP_STATUS_OK);
    assert_int_equal(c.blocked, 1);
    assert_true(c.at_length_m > 0.5f * len - 0.7f - 0.26f && c.at_length_m <= 0.5f * len);
    assert_int_equal(dp_planner_check_result(pl, res, len, &c), DP_STATUS_OK);
    float dx = end.x - mid.x, dy = end.y - mid.y, dz = end.z - mid.z;
    assert_int_equal(c.blocked, sqrtf(dx * dx + dy * dy + dz * dz) < 0.7f);
    assert_int_equal(dp_planner_check_result(pl, res, NAN, &c), DP_STATUS_ERR_INVALID_ARGUMENT);
    /* The replan goes around the ball. */
    dp_world_free(w);
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_OK);
    assert_int_equal(dp_planner_wait(pl, t, 60000, &st), DP_STATUS_OK);
    assert_int_equal(st, DP_JOB_STATE_DONE);
    DpResult *res2 = NULL;
    assert_int_equal(dp_planner_take_result(pl, t, &res2), DP_STATUS_OK);
    assert_int_equal(dp_planner_check_result(pl, res2, 0.0f, &c), DP_STATUS_OK);
    assert_int_equal(c.blocked, 0);
    dp_result_free(res2);
    dp_result_free(res);
    dp_scene_free(snap);
    dp_planner_free(pl);
}
#endif

/* A scene stored by region streams around the focus: only the regions near it load, a planner
 * on it plans in them and flags the unknown regions within D_max. */
static void test_stream_loads_around_the_focus_and_plans_in_what_is_loaded(void **state) {
    (void)state;
    char path[512], one[512], name[64];
    snprintf(name, sizeof name, "dp-c-stream-%ld.dpscene", (long)getpid());
    dp_test_temp_path(path, sizeof path, name);
    snprintf(name, sizeof name, "dp-c-stream1-%ld.dpscene", (long)getpid());
    dp_test_temp_path(one, sizeof one, name);
    assert_int_equal(dp_scene_save_regions(g_scene, path, 16.0f), DP_STATUS_OK);
    assert_int_equal(dp_scene_save_regions(g_scene, path, 0.0f), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_scene_save_regions(NULL, path, 16.0f), DP_STATUS_ERR_NULL_ARGUMENT);
    /* The file loads whole too, with the same leaves. */
    DpScene *whole = NULL;
    assert_int_equal(dp_scene_load_file(path, &whole), DP_STATUS_OK);
    DpSceneInfo iw = {.struct_size = sizeof iw}, ig = {.struct_size = sizeof ig};
    assert_int_equal(dp_scene_info(whole, &iw), DP_STATUS_OK);
    assert_int_equal(dp_scene_info(g_scene, &ig), DP_STATUS_OK);
    assert_int_equal(iw.leaf_count, ig.leaf_count);
    dp_scene_free(whole);

    DpStreamParams sp;
    assert_int_equal(dp_stream_params_default(&sp), DP_STATUS_OK);
    assert_true(sp.radius_m > 250.0f && sp.budget_bytes == 256u << 20);
    sp.radius_m = 30.0f;
    DpStream *st = (DpStream *)0x1;
    /* A scene file without regions, a missing file, bad parameters: errors, *out untouched. */
    assert_int_equal(dp_scene_save(g_scene, one), DP_STATUS_OK);
    assert_int_equal(dp_stream_open(one, &sp, &st), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_stream_open("/nonexistent.dpscene", &sp, &st), DP_STATUS_ERR_IO);
    assert_int_equal(dp_stream_open(NULL, &sp, &st), DP_STATUS_ERR_NULL_ARGUMENT);
    DpStreamParams bad = sp;
    bad.radius_m = NAN;
    assert_int_equal(dp_stream_open(path, &bad, &st), DP_STATUS_ERR_INVALID_ARGUMENT);
    bad = sp;
    bad.struct_size = 4;
    assert_int_equal(dp_stream_open(path, &bad, &st), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_ptr_equal(st, (DpStream *)0x1);
    assert_int_equal(dp_stream_open(path, &sp, &st), DP_STATUS_OK);

    DpStreamStats s0 = {.struct_size = sizeof s0};
    assert_int_equal(dp_stream_stats(st, &s0), DP_STATUS_OK);
    assert_true(s0.regions > 8);
    assert_int_equal(s0.resident, 0);
    assert_int_equal(dp_stream_set_focus(st, (DpVec3){NAN, 0, 0}), DP_STATUS_ERR_INVALID_ARGUMENT);
    assert_int_equal(dp_stream_set_focus(st, (DpVec3){0, 1.7f, 0}), DP_STATUS_OK);
    uint32_t settled = 0;
    assert_int_equal(dp_stream_wait_settled(st, 60000, &settled), DP_STATUS_OK);
    assert_true(settled);
    DpStreamStats s1 = {.struct_size = sizeof s1};
    assert_int_equal(dp_stream_stats(st, &s1), DP_STATUS_OK);
    assert_true(s1.resident > 0 && s1.resident < s1.regions);
    assert_true(s1.resident_bytes > 0 && s1.version >= 2 && s1.load_errors == 0);
    assert_true(s1.load_ms_p50 <= s1.load_ms_p95 && s1.load_ms_p95 <= s1.load_ms_max);
    DpStreamStats small = {.struct_size = 8};
    assert_int_equal(dp_stream_stats(st, &small), DP_STATUS_ERR_INVALID_ARGUMENT);
    /* The snapshot has every leaf of a loaded region and one per region not loaded. */
    DpScene *snap = NULL;
    assert_int_equal(dp_stream_scene(st, &snap), DP_STATUS_OK);
    DpSceneInfo is = {.struct_size = sizeof is};
    assert_int_equal(dp_scene_info(snap, &is), DP_STATUS_OK);
    assert_true(is.leaf_count < ig.leaf_count);

    DpPlanner *pl = NULL;
    assert_int_equal(dp_planner_create_streaming(NULL, NULL, &pl), DP_STATUS_ERR_NULL_ARGUMENT);
    assert_int_equal(dp_planner_create_streaming(st, NULL, &pl), DP_STATUS_OK);
    dp_stream_free(st); /* the planner keeps it alive */
    uint32_t sit = 99;
    assert_int_equal(dp_scene_find_action(snap, "sit", &sit), DP_STATUS_OK);
    assert_int_equal(dp_planner_set_story(pl, &sit, 1, NULL, NULL), DP_STATUS_OK);
    DpReplanRequest r = dp_test_request();
    uint64_t t = 0;
    uint32_t js = 0;
    assert_int_equal(dp_planner_request_replan(pl, &r, &t), DP_STATUS_OK);
    assert_int_equal(dp_planner_wait(pl, t, 60000, &js), DP_STATUS_OK);
    assert_int_equal(js, DP_JOB_STATE_DONE);
    DpResult *res = NULL;
    assert_int_equal(dp_planner_take_result(pl, t, &res), DP_STATUS_OK);
    DpPlanMetrics m;
    assert_int_equal(dp_result_metrics(res, &m), DP_STATUS_OK);
    /* 30 m loaded, D_max 250 m: regions within D_max are unknown, and the result says so. */
    assert_true(m.flags & DP_RESULT_UNKNOWN_NEARBY);
    DpWaypoint wp;
    size_t got = 0;
    assert_int_equal(dp_result_waypoints(res, &wp, 1, &got), DP_STATUS_OK);
    float d = sqrtf(wp.position.x * wp.position.x + wp.position.z * wp.position.z);
    assert_true(d < 30.0f + 16.0f * 1.8f); /* inside a loaded region */
    dp_result_free(res);
    dp_scene_free(snap);
    dp_planner_free(pl);
    dp_stream_free(NULL);
    remove(path);
    remove(one);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_version_and_status_strings),
        cmocka_unit_test(test_last_error_message_and_small_buffers),
        cmocka_unit_test(test_scene_info_actions_and_compatibility),
        cmocka_unit_test(test_export_surface_leaves),
        cmocka_unit_test(test_size_probe_keeps_last_error),
#if defined(DRAGONPATH_BAKE)
        cmocka_unit_test(test_bake_errors),
#endif
        cmocka_unit_test(test_save_load_and_corrupt_bytes),
        cmocka_unit_test(test_save_unicode_path_and_replace),
        cmocka_unit_test(test_stream_loads_around_the_focus_and_plans_in_what_is_loaded),
        cmocka_unit_test(test_geo_frame_conversions_and_file),
        cmocka_unit_test(test_plan_and_read_every_result),
        cmocka_unit_test(test_compatibility_floor_policies),
        cmocka_unit_test(test_search_and_view_options),
        cmocka_unit_test(test_planner_argument_errors),
        cmocka_unit_test(test_handover_and_length_nearest),
        cmocka_unit_test(test_supersede_cancel_and_free_while_running),
        cmocka_unit_test(test_log_callback),
        cmocka_unit_test(test_predictor_on_engine_images),
#if defined(DRAGONPATH_LIVE)
        cmocka_unit_test(test_world_chunks_queries_and_obstacles),
        cmocka_unit_test(test_world_argument_errors),
        cmocka_unit_test(test_live_planner_sees_the_world_and_reports_a_blocked_curve),
#endif
    };
    return cmocka_run_group_tests(tests, setup_scene, teardown_scene);
}
