/* Bakes the C tests' scene (tests/c/common.h) with the host library and saves it to argv[1], for
 * the run-only Windows build, which cannot bake, to load. */
#include "common.h"

int main(int argc, char **argv) {
    DpScene *s = NULL;
    if (argc != 2 || dp_test_bake(&s) != DP_STATUS_OK || dp_scene_save(s, argv[1]) != DP_STATUS_OK) {
        fprintf(stderr, "usage: bake_fixture OUT.dpscene (bake or save failed)\n");
        return 1;
    }
    dp_scene_free(s);
    return 0;
}
