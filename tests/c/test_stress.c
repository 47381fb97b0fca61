/* Stress: 4 threads hammer request/poll/cancel/take on 2 planners sharing one scene for a
 * bounded time. Every result must be a valid plan or a clean cancellation; everything is freed
 * at the end (valgrind checks leaks). DP_STRESS_SECONDS sets the duration (default 3). */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "common.h"

#define THREADS 4

static DpPlanner *g_planners[2];
static double g_seconds = 3.0;

typedef struct {
    int id;
    long requests, done, cancelled, failures;
} Worker;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void *run(void *arg) {
    Worker *w = arg;
    DpPlanner *pl = g_planners[w->id % 2];
    unsigned seed = (unsigned)w->id * 7919u + 1u;
    double end = now() + g_seconds;
    while (now() < end) {
        DpReplanRequest r = dp_test_request();
        r.pose.eye.x = (float)(rand_r(&seed) % 20) - 10.0f;
        uint64_t t = 0;
        if (dp_planner_request_replan(pl, &r, &t) != DP_STATUS_OK) { w->failures++; continue; }
        w->requests++;
        uint32_t st = 0;
        switch (rand_r(&seed) % 3) {
        case 0: dp_planner_cancel(pl, t); break;
        case 1: dp_planner_poll(pl, t, &st); break;
        default: break;
        }
        if (dp_planner_wait(pl, t, 60000, &st) != DP_STATUS_OK) {
            /* Another thread's requests may have pushed this ticket out of the kept window. */
            continue;
        }
        DpResult *res = NULL;
        DpStatus s = dp_planner_take_result(pl, t, &res);
        if (st == DP_JOB_STATE_DONE && s == DP_STATUS_OK) {
            DpWaypoint wp[2];
            size_t n = 0;
            if (dp_result_waypoints(res, wp, 2, &n) != DP_STATUS_OK || n != 2) w->failures++;
            float len = 0;
            if (dp_result_length(res, &len) != DP_STATUS_OK || !(len >= 0.0f)) w->failures++;
            dp_result_free(res);
            w->done++;
        } else if (st == DP_JOB_STATE_CANCELLED && s == DP_STATUS_ERR_CANCELLED) {
            w->cancelled++;
        } else if (st == DP_JOB_STATE_PENDING || st == DP_JOB_STATE_RUNNING) {
            /* Still going after the wait: only possible if the timeout passed. */
            w->failures++;
        } else if (s != DP_STATUS_ERR_UNKNOWN_TICKET) {
            fprintf(stderr, "thread %d ticket %llu: state %u status %u\n", w->id, (unsigned long long)t, st, s);
            w->failures++;
        }
    }
    return NULL;
}

int main(void) {
    const char *env = getenv("DP_STRESS_SECONDS");
    if (env) g_seconds = atof(env);
    DpScene *scene = NULL;
    if (dp_test_bake(&scene) != DP_STATUS_OK) return 1;
    uint32_t sit = 0, swim = 0;
    dp_scene_find_action(scene, "sit", &sit);
    dp_scene_find_action(scene, "swim", &swim);
    uint32_t story[2] = {sit, swim};
    for (int i = 0; i < 2; i++) {
        if (dp_planner_create(scene, NULL, &g_planners[i]) != DP_STATUS_OK) return 1;
        if (dp_planner_set_story(g_planners[i], story, 2, NULL, NULL) != DP_STATUS_OK) return 1;
    }
    /* The planners keep the scene alive. */
    dp_scene_free(scene);
    pthread_t th[THREADS];
    Worker w[THREADS];
    for (int i = 0; i < THREADS; i++) {
        w[i] = (Worker){.id = i};
        pthread_create(&th[i], NULL, run, &w[i]);
    }
    long req = 0, done = 0, cancelled = 0, failures = 0;
    for (int i = 0; i < THREADS; i++) {
        pthread_join(th[i], NULL);
        req += w[i].requests;
        done += w[i].done;
        cancelled += w[i].cancelled;
        failures += w[i].failures;
    }
    dp_planner_free(g_planners[0]);
    dp_planner_free(g_planners[1]);
    printf("stress: %ld requests, %ld plans, %ld cancelled, %ld failures in %.1f s\n", req, done, cancelled, failures, g_seconds);
    printf("%ld passed, %ld failed\n", done + cancelled, failures);
    return failures == 0 && done > 0 ? 0 : 1;
}
