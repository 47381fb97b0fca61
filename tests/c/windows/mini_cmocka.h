/* The subset of cmocka's API that tests/c/test_api.c uses, for the MinGW build run under Wine
 * (Debian has no MinGW cmocka). Same semantics as cmocka for these: a failed assertion prints
 * file:line and the values, ends the current test (longjmp), and the group's exit status is the
 * number of failed tests. Setup/teardown run once around the group; a failed setup fails all. */
#ifndef DP_MINI_CMOCKA_H
#define DP_MINI_CMOCKA_H

#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

typedef void (*CMUnitTestFunction)(void **state);
typedef int (*CMFixtureFunction)(void **state);
struct CMUnitTest {
    const char *name;
    CMUnitTestFunction test_func;
};

static jmp_buf mini_cmocka_jmp;
static int mini_cmocka_failed_now;

static void mini_cmocka_fail(const char *file, int line, const char *what) {
    fprintf(stderr, "[  ERROR   ] %s:%d: %s\n", file, line, what);
    mini_cmocka_failed_now = 1;
    longjmp(mini_cmocka_jmp, 1);
}

static void mini_cmocka_int(intmax_t a, intmax_t b, int want_equal, const char *ea, const char *eb, const char *file,
                            int line) {
    if ((a == b) != want_equal) {
        char msg[512];
        snprintf(msg, sizeof msg, "%s (%jd) %s %s (%jd)", ea, a, want_equal ? "!=" : "==", eb, b);
        mini_cmocka_fail(file, line, msg);
    }
}

#define assert_true(c) ((c) ? (void)0 : mini_cmocka_fail(__FILE__, __LINE__, "assert_true(" #c ")"))
#define assert_false(c) (!(c) ? (void)0 : mini_cmocka_fail(__FILE__, __LINE__, "assert_false(" #c ")"))
#define assert_int_equal(a, b) mini_cmocka_int((intmax_t)(a), (intmax_t)(b), 1, #a, #b, __FILE__, __LINE__)
#define assert_ptr_equal(a, b) \
    ((const void *)(a) == (const void *)(b) ? (void)0 : mini_cmocka_fail(__FILE__, __LINE__, #a " != " #b))
#define assert_non_null(p) ((p) != NULL ? (void)0 : mini_cmocka_fail(__FILE__, __LINE__, #p " is NULL"))
#define assert_null(p) ((p) == NULL ? (void)0 : mini_cmocka_fail(__FILE__, __LINE__, #p " is not NULL"))
#define assert_string_equal(a, b) \
    (strcmp((a), (b)) == 0 ? (void)0 : mini_cmocka_fail(__FILE__, __LINE__, "\"" #a "\" != \"" #b "\""))
#define assert_memory_equal(a, b, n) \
    (memcmp((a), (b), (n)) == 0 ? (void)0 : mini_cmocka_fail(__FILE__, __LINE__, #a " and " #b " differ"))

#define cmocka_unit_test(f) {#f, f}
#define cmocka_run_group_tests(tests, setup, teardown) \
    mini_cmocka_run((tests), sizeof(tests) / sizeof((tests)[0]), (setup), (teardown))

static int mini_cmocka_run(const struct CMUnitTest *tests, size_t n, CMFixtureFunction setup,
                           CMFixtureFunction teardown) {
    void *state = NULL;
    volatile int failed = 0;
    printf("[==========] Running %u test(s).\n", (unsigned)n);
    if (setup && setup(&state) != 0) {
        fprintf(stderr, "[  FAILED  ] group setup\n");
        return (int)n;
    }
    for (volatile size_t i = 0; i < n; i++) {
        printf("[ RUN      ] %s\n", tests[i].name);
        fflush(stdout);
        mini_cmocka_failed_now = 0;
        if (setjmp(mini_cmocka_jmp) == 0) tests[i].test_func(&state);
        if (mini_cmocka_failed_now) {
            failed++;
            printf("[  FAILED  ] %s\n", tests[i].name);
        } else {
            printf("[       OK ] %s\n", tests[i].name);
        }
        fflush(stdout);
    }
    if (teardown) teardown(&state);
    printf("[==========] %u test(s) run.\n[  PASSED  ] %u test(s).\n", (unsigned)n, (unsigned)(n - (size_t)failed));
    if (failed) printf("[  FAILED  ] %d test(s).\n", failed);
    return failed;
}

#endif
