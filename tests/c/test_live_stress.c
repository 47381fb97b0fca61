/* Stress of a live world: one thread sends chunk updates (the C test scene's lawn, wall and
 * pond, the lawn in 64 tiles of 16 m as a spatial map delivers it; re-sent with vertex noise,
 * the wall taken away and brought back), one moves obstacles
 * and queries points, two plan on the world through live planners and check their results.
 * DP_LIVE_STRESS_UPDATES sets the number of updates (default 10000). Every call must succeed
 * or fail cleanly; everything is freed at the end (valgrind and ASan check leaks). */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "common.h"

static DpWorld *g_world;
static DpPlanner *g_planners[2];
static long g_updates = 10000;
static atomic_int g_done;
static atomic_long g_failures;

static const uint32_t k_quad[] = {0, 2, 1, 0, 3, 2};
static const float k_wall[] = {-8, 0, -31, 8, 0, -31, 8, 12, -31, -8, 12, -31};
static const float k_pond[] = {-30, 0.05f, -70, -20, 0.05f, -70, -20, 0.05f, -60, -30, 0.05f, -60};
static const uint8_t k_building[] = {4, 4}, k_water[] = {2, 2};

static void fail_if(int bad, const char *what) {
    if (bad) {
        fprintf(stderr, "live stress: %s\n", what);
        atomic_fetch_add(&g_failures, 1);
    }
}

/* Lawn tile k of 64 (16 m squares over -64..64): 4 vertices, noise added. */
static void lawn_tile(int k, float *v, unsigned *seed);

static float noise(unsigned *seed) { return ((float)(rand_r(seed) % 2001) - 1000.0f) * 2e-5f; } /* ±2 cm */

static void lawn_tile(int k, float *v, unsigned *seed) {
    float x0 = -64.0f + 16.0f * (float)(k % 8), z0 = -64.0f + 16.0f * (float)(k / 8);
    const float c[12] = {x0, 0, z0, x0 + 16, 0, z0, x0 + 16, 0, z0 + 16, x0, 0, z0 + 16};
    for (int j = 0; j < 12; j++) v[j] = c[j] + (seed ? noise(seed) : 0.0f);
}

/* Chunk ids: 100 + k for lawn tiles, 2 the wall, 3 the pond. */
static DpStatus send(int k, unsigned *seed) {
    float v[12];
    if (k < 64) {
        lawn_tile(k, v, seed);
        return dp_world_update_chunk(g_world, 100 + (uint64_t)k, v, 4, k_quad, 2, NULL, NULL);
    }
    const float *src = k == 64 ? k_wall : k_pond;
    for (int j = 0; j < 12; j++) v[j] = src[j] + (seed ? noise(seed) : 0.0f);
    return dp_world_update_chunk(g_world, k == 64 ? 2 : 3, v, 4, k_quad, 2, k == 64 ? k_building : k_water, NULL);
}

static void *updater(void *arg) {
    (void)arg;
    unsigned seed = 17;
    int wall = 1;
    for (long i = 0; i < g_updates; i++) {
        int k = rand_r(&seed) % 66;
        if (k == 64 && wall && rand_r(&seed) % 4 == 0) {
            fail_if(dp_world_remove_chunk(g_world, 2, NULL) != DP_STATUS_OK, "remove the wall");
            wall = 0;
            continue;
        }
        fail_if(send(k, &seed) != DP_STATUS_OK, "update a chunk");
        if (k == 64) wall = 1;
    }
    /* End on the exact geometry. */
    for (int k = 0; k < 66; k++) fail_if(send(k, NULL) != DP_STATUS_OK, "final chunk");
    atomic_store(&g_done, 1);
    return NULL;
}

static void *mover(void *arg) {
    (void)arg;
    unsigned seed = 23;
    long n = 0;
    while (!atomic_load(&g_done)) {
        DpObstacle ob;
        memset(&ob, 0, sizeof ob);
        ob.struct_size = sizeof ob;
        ob.kind = DP_OBSTACLE_KIND_CAPSULE;
        ob.a = (DpVec3){(float)(rand_r(&seed) % 60) - 30.0f, 0, (float)(rand_r(&seed) % 60) - 50.0f};
        ob.b = ob.a;
        ob.b.y = 1.8f;
        ob.radius_m = 0.3f;
        uint64_t id = (uint64_t)(rand_r(&seed) % 8);
        if (rand_r(&seed) % 10 == 0) {
            DpStatus s = dp_world_remove_obstacle(g_world, id);
            fail_if(s != DP_STATUS_OK && s != DP_STATUS_ERR_INVALID_ARGUMENT, "remove an obstacle");
        } else {
            fail_if(dp_world_set_obstacle(g_world, id, &ob) != DP_STATUS_OK, "set an obstacle");
        }
        DpPointInfo pi;
        fail_if(dp_world_query_point(g_world, ob.a, 2.0f, &pi) != DP_STATUS_OK, "query a point");
        if ((++n & 63) == 0) {
            DpScene *s = NULL;
            fail_if(dp_world_scene(g_world, &s) != DP_STATUS_OK, "take a snapshot");
            DpSegmentHit h;
            fail_if(dp_scene_first_hit(s, (DpVec3){0, 5, 0}, (DpVec3){0, 5, -60}, &h) != DP_STATUS_OK, "first hit");
            dp_scene_free(s);
        }
        /* Several moves per 60 Hz frame, as a dozen pedestrians would make. */
        struct timespec ts = {0, 1000000};
        nanosleep(&ts, NULL);
    }
    return NULL;
}

/* One plan and its check: 1 if it was done. A failed plan (the wall or the pond missing at
 * that moment) is a clean outcome. */
static long plan_once(DpPlanner *pl) {
    DpReplanRequest r = dp_test_request();
    uint64_t t = 0;
    if (dp_planner_request_replan(pl, &r, &t) != DP_STATUS_OK) {
        fail_if(1, "request");
        return 0;
    }
    uint32_t st = 0;
    fail_if(dp_planner_wait(pl, t, 120000, &st) != DP_STATUS_OK, "wait");
    DpResult *res = NULL;
    DpStatus s = dp_planner_take_result(pl, t, &res);
    if (st == DP_JOB_STATE_DONE && s == DP_STATUS_OK) {
        DpBlockCheck c;
        fail_if(dp_planner_check_result(pl, res, 0.0f, &c) != DP_STATUS_OK, "check a result");
        dp_result_free(res);
        return 1;
    }
    if (st == DP_JOB_STATE_PENDING || st == DP_JOB_STATE_RUNNING) fail_if(1, "a plan did not finish in 2 minutes");
    return 0;
}

static void *planner(void *arg) {
    DpPlanner *pl = g_planners[*(int *)arg];
    long plans = 0;
    while (!atomic_load(&g_done)) plans += plan_once(pl);
    /* And one on the final, exact world: that plans were done must not depend on how they
     * interleaved with the updates (under valgrind on a busy machine, once none finished
     * while the updates ran). */
    plans += plan_once(pl);
    *(int *)arg = (int)plans;
    return NULL;
}

int main(void) {
    const char *env = getenv("DP_LIVE_STRESS_UPDATES");
    if (env) g_updates = atol(env);
    DpWorldParams wp;
    if (dp_world_params_default(&wp) != DP_STATUS_OK) return 1;
    wp.bounds_min = (DpVec3){-64, -1, -80};
    wp.bounds_max = (DpVec3){64, 40, 64};
    wp.min_voxel_m = 1.0f;
    wp.max_leaf_m = 16.0f;
    wp.clearance_m = 0.5f;
    wp.ceiling_y_m = 60.0f;
    wp.default_label = 1;
    if (dp_world_create(&wp, &g_world) != DP_STATUS_OK) return 1;
    for (int k = 0; k < 66; k++) fail_if(send(k, NULL) != DP_STATUS_OK, "first chunk");
    DpScene *s = NULL;
    uint32_t sit = 0, swim = 0;
    if (dp_world_scene(g_world, &s) != DP_STATUS_OK) return 1;
    dp_scene_find_action(s, "sit", &sit);
    dp_scene_find_action(s, "swim", &swim);
    dp_scene_free(s);
    uint32_t story[2] = {sit, swim};
    for (int i = 0; i < 2; i++) {
        if (dp_planner_create_live(g_world, NULL, &g_planners[i]) != DP_STATUS_OK) return 1;
        if (dp_planner_set_story(g_planners[i], story, 2, NULL, NULL) != DP_STATUS_OK) return 1;
    }
    pthread_t th[4];
    int ids[2] = {0, 1};
    pthread_create(&th[0], NULL, updater, NULL);
    pthread_create(&th[1], NULL, mover, NULL);
    pthread_create(&th[2], NULL, planner, &ids[0]);
    pthread_create(&th[3], NULL, planner, &ids[1]);
    for (int i = 0; i < 4; i++) pthread_join(th[i], NULL);
    uint64_t sv = 0;
    dp_world_versions(g_world, &sv, NULL);
    /* The planners keep the world alive: free it first. */
    dp_world_free(g_world);
    dp_planner_free(g_planners[0]);
    dp_planner_free(g_planners[1]);
    long failures = atomic_load(&g_failures);
    printf("live stress: %ld updates (scene version %llu), %d + %d plans, %ld failures\n", g_updates,
           (unsigned long long)sv, ids[0], ids[1], failures);
    return failures == 0 && ids[0] + ids[1] > 0 && sv >= 67 ? 0 : 1;
}
