/* mini_cmocka.h must fail: of these four tests two fail, so the exit status is 2, and the
 * tests after a failing one still run. */
#include <stddef.h>
#include "windows/mini_cmocka.h"

static int ran_last;

static void passes(void **state) {
    (void)state;
    assert_int_equal(2 + 2, 4);
    assert_string_equal("a", "a");
    assert_null(NULL);
}
static void int_differs(void **state) {
    (void)state;
    assert_int_equal(1, 2);
    assert_true(0 && "not reached: the first failure ends the test");
}
static void false_is_false(void **state) {
    (void)state;
    assert_true(1 == 0);
}
static void last(void **state) {
    (void)state;
    ran_last = 1;
    assert_true(ran_last);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(passes),
        cmocka_unit_test(int_differs),
        cmocka_unit_test(false_is_false),
        cmocka_unit_test(last),
    };
    int failed = cmocka_run_group_tests(tests, NULL, NULL);
    return ran_last ? failed : 100;
}
