/* Checks bumpkit's MikkTSpace corner angle (bumpkit/csrc/mikktspace/corner_angle.h)
 * against the reference's (float)acos((double)cos) on every float in [-1, 1]
 * (about 2.1e9 values, each through the one-lane and the two-lane path; a few
 * minutes on one core):
 *
 *     cc -O2 -ffp-contract=off -Ibumpkit/csrc/mikktspace tools/peers/check_corner_angle.c \
 *         -o build/check_corner_angle -lm && build/check_corner_angle
 *
 * Prints the number of floats where the two differ (0 expected); exit status 1 on
 * any difference. */
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "corner_angle.h"

int main(void)
{
    uint64_t checked = 0, differ = 0;
    const uint32_t ranges[2][2] = {{0x00000000u, 0x3F800000u}, {0x80000000u, 0xBF800000u}};
    for (int r = 0; r < 2; r++) {
        for (uint32_t b = ranges[r][0];; b++) {
            float cs;
            memcpy(&cs, &b, sizeof cs);
            float want = (float)acos((double)cs), pair[2] = {cs, -cs}, got2[2];
            float got = mikk_corner_angle(cs);
            mikk_corner_angles(pair, got2, 2); /* the two-lane path, with cs and -cs */
            if (memcmp(&got2[0], &got, sizeof got) != 0) {
                if (differ < 10)
                    printf("differ: cos %a: one lane %a, two lanes %a\n", cs, got, got2[0]);
                differ++;
            }
            float want_neg = (float)acos((double)-cs);
            if (memcmp(&got2[1], &want_neg, sizeof got) != 0) {
                if (differ < 10)
                    printf("differ: cos %a: acos %a, two lanes %a\n", -cs, want_neg, got2[1]);
                differ++;
            }
            uint32_t wb, gb;
            memcpy(&wb, &want, sizeof wb);
            memcpy(&gb, &got, sizeof gb);
            if (wb != gb) {
                if (differ < 10)
                    printf("differ: cos %a: acos %a, corner angle %a\n", cs, want, got);
                differ++;
            }
            checked++;
            if (b == ranges[r][1])
                break;
        }
    }
    printf("%" PRIu64 " floats checked, %" PRIu64 " differ\n", checked, differ);
    return differ != 0;
}
