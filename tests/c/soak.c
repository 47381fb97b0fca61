/* Soak: what an engine does for an hour. A 60 Hz loop on one thread: a user walks a 40 m
 * circle at 1.4 m/s, a replan is requested every 6th frame with the current pose, the planner
 * is polled every frame, finished results are taken and freed; pedestrians (obstacles) move
 * every frame and the spatial map sends a chunk update every 2 s.
 *
 * DP_SOAK_SECONDS (default 3600) and DP_SOAK_SAMPLE_SECONDS (default 60) set the length and the
 * sampling. Every sample prints resident memory, open file descriptors and threads; at the end
 * the last sample must be within 5 % + 4 MiB of the first one taken after the first minute
 * (the warm-up), with the same descriptors and threads. Linux only (/proc). Not in CI:
 * `tools/soak.sh` builds and runs it. */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "common.h"

static const uint32_t k_quad[] = {0, 2, 1, 0, 3, 2};

static double now_s(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static long count_dir(const char *path) {
    DIR *d = opendir(path);
    if (!d) return -1;
    long n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) n += e->d_name[0] != '.';
    closedir(d);
    return n;
}

static long rss_kib(void) {
    FILE *f = fopen("/proc/self/statm", "r");
    long size = 0, res = 0;
    if (!f) return -1;
    if (fscanf(f, "%ld %ld", &size, &res) != 2) res = -1;
    fclose(f);
    return res * (sysconf(_SC_PAGESIZE) / 1024);
}

/* Lawn tile k of 64 (16 m squares over -64..64) with ±2 cm of noise. */
static DpStatus send_tile(DpWorld *w, int k, unsigned *seed) {
    float x0 = -64.0f + 16.0f * (float)(k % 8), z0 = -64.0f + 16.0f * (float)(k / 8);
    float v[12] = {x0, 0, z0, x0 + 16, 0, z0, x0 + 16, 0, z0 + 16, x0, 0, z0 + 16};
    for (int j = 0; j < 12; j++) v[j] += seed ? ((float)(rand_r(seed) % 2001) - 1000.0f) * 2e-5f : 0.0f;
    return dp_world_update_chunk(w, 100 + (uint64_t)k, v, 4, k_quad, 2, NULL, NULL);
}

int main(void) {
    const char *e = getenv("DP_SOAK_SECONDS");
    double seconds = e ? atof(e) : 3600.0;
    e = getenv("DP_SOAK_SAMPLE_SECONDS");
    double sample = e ? atof(e) : 60.0;
    DpWorldParams wp;
    DpWorld *world = NULL;
    DpPlanner *pl = NULL;
    if (dp_world_params_default(&wp) != DP_STATUS_OK) return 1;
    wp.bounds_min = (DpVec3){-64, -1, -80};
    wp.bounds_max = (DpVec3){64, 40, 64};
    wp.min_voxel_m = 1.0f;
    wp.max_leaf_m = 16.0f;
    wp.clearance_m = 0.5f;
    wp.ceiling_y_m = 60.0f;
    wp.default_label = 1;
    if (dp_world_create(&wp, &world) != DP_STATUS_OK) return 1;
    for (int k = 0; k < 64; k++)
        if (send_tile(world, k, NULL) != DP_STATUS_OK) return 1;
    static const float wall[] = {-8, 0, -31, 8, 0, -31, 8, 12, -31, -8, 12, -31};
    static const float pond[] = {-30, 0.05f, -70, -20, 0.05f, -70, -20, 0.05f, -60, -30, 0.05f, -60};
    static const uint8_t lb[] = {4, 4}, lw[] = {2, 2};
    if (dp_world_update_chunk(world, 2, wall, 4, k_quad, 2, lb, NULL) != DP_STATUS_OK) return 1;
    if (dp_world_update_chunk(world, 3, pond, 4, k_quad, 2, lw, NULL) != DP_STATUS_OK) return 1;
    DpScene *s = NULL;
    uint32_t sit = 0, swim = 0;
    if (dp_world_scene(world, &s) != DP_STATUS_OK) return 1;
    dp_scene_find_action(s, "sit", &sit);
    dp_scene_find_action(s, "swim", &swim);
    dp_scene_free(s);
    uint32_t story[2] = {sit, swim};
    if (dp_planner_create_live(world, NULL, &pl) != DP_STATUS_OK) return 1;
    if (dp_planner_set_story(pl, story, 2, NULL, NULL) != DP_STATUS_OK) return 1;

    unsigned seed = 7;
    long frame = 0, plans = 0, failed = 0, updates = 0, errors = 0;
    uint64_t ticket = 0;
    int pending = 0;
    DpResult *held = NULL;
    double t0 = now_s(), next_sample = t0 + sample;
    long base_rss = -1, base_fd = -1, base_thr = -1, last_rss = 0, last_fd = 0, last_thr = 0;
    printf("soak: %.0f s, a sample every %.0f s\n", seconds, sample);
    printf("  minute   rss_kib  fds  threads   plans  failed  updates\n");
    while (now_s() - t0 < seconds) {
        double t = (double)frame / 60.0;
        /* Walking a 40 m circle (radius 6.4 m) at 1.4 m/s, looking along the walk. */
        double a = t * 1.4 / 6.4;
        DpReplanRequest r = dp_test_request();
        r.pose.eye = (DpVec3){(float)(6.4 * cos(a)), 1.7f, (float)(6.4 * sin(a))};
        double yaw = -a; /* facing the tangent */
        r.pose.orientation = (DpQuat){0, (float)sin(yaw / 2), 0, (float)cos(yaw / 2)};
        if (!pending && frame % 6 == 0) {
            DpStatus st = dp_planner_request_replan(pl, &r, &ticket);
            if (st == DP_STATUS_OK) pending = 1; else errors++;
        }
        if (pending) {
            uint32_t state = 0;
            if (dp_planner_poll(pl, ticket, &state) != DP_STATUS_OK) errors++;
            if (state == DP_JOB_STATE_DONE) {
                DpResult *res = NULL;
                if (dp_planner_take_result(pl, ticket, &res) == DP_STATUS_OK) {
                    dp_result_free(held);
                    held = res;
                    plans++;
                } else {
                    errors++;
                }
                pending = 0;
            } else if (state == DP_JOB_STATE_FAILED || state == DP_JOB_STATE_CANCELLED) {
                failed++;
                pending = 0;
            }
        }
        /* Pedestrians. */
        DpObstacle ob;
        memset(&ob, 0, sizeof ob);
        ob.struct_size = sizeof ob;
        ob.kind = DP_OBSTACLE_KIND_CAPSULE;
        ob.a = (DpVec3){(float)(20.0 * cos(t * 0.1 + (double)(frame % 4))), 0, (float)(-20.0 + 10.0 * sin(t * 0.13))};
        ob.b = ob.a;
        ob.b.y = 1.8f;
        ob.radius_m = 0.3f;
        if (dp_world_set_obstacle(world, (uint64_t)(frame % 4), &ob) != DP_STATUS_OK) errors++;
        /* The spatial map. */
        if (frame % 120 == 0) {
            if (send_tile(world, rand_r(&seed) % 64, &seed) != DP_STATUS_OK) errors++;
            updates++;
        }
        frame++;
        double wake = t0 + (double)frame / 60.0, n = now_s();
        if (wake > n) {
            struct timespec ts = {(time_t)(wake - n), (long)(fmod(wake - n, 1.0) * 1e9)};
            nanosleep(&ts, NULL);
        }
        if (now_s() >= next_sample) {
            next_sample += sample;
            last_rss = rss_kib();
            last_fd = count_dir("/proc/self/fd");
            last_thr = count_dir("/proc/self/task");
            if (base_rss < 0 && now_s() - t0 >= 60.0) {
                base_rss = last_rss;
                base_fd = last_fd;
                base_thr = last_thr;
            }
            printf("  %6.1f  %8ld  %3ld  %7ld  %6ld  %6ld  %7ld\n", (now_s() - t0) / 60.0, last_rss, last_fd,
                   last_thr, plans, failed, updates);
            fflush(stdout);
        }
    }
    if (pending) {
        uint32_t st = 0;
        dp_planner_wait(pl, ticket, 60000, &st);
    }
    dp_result_free(held);
    dp_planner_free(pl);
    dp_world_free(world);
    int flat = base_rss < 0 || (last_rss <= base_rss + base_rss / 20 + 4096 && last_fd == base_fd && last_thr == base_thr);
    printf("soak: %ld frames, %ld plans, %ld failed plans, %ld updates, %ld call errors; memory %s (%ld → %ld KiB)\n",
           frame, plans, failed, updates, errors, flat ? "flat" : "GREW", base_rss, last_rss);
    return flat && errors == 0 && plans > 0 ? 0 : 1;
}
