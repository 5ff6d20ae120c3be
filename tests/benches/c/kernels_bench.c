/*
 * The C kernels of `ked generate --lang c`, timed on the four global blocks a time step
 * needs (mass_global, gyroscopic_global, dynamic_stiffness_global, load_global) of one
 * element, with the inputs of the Rust bench `cargo bench -p ked-tests --bench kernels`
 * (tests/benches/kernels.rs), so that the two can be set side by side:
 *
 *     cargo run --release --bin ked -- generate --lang c --out /tmp/ked-c
 *     cc -O2 -std=c99 -I/tmp/ked-c tests/benches/c/kernels_bench.c /tmp/ked-c/ked_kernels.c -o /tmp/ked-c/bench
 *     /tmp/ked-c/bench
 *
 * Prints, per element, the median over 21 batches of the time of one call of the four
 * blocks. The inputs are read through volatile variables and every output is summed into
 * a checksum that is printed, so nothing is folded or optimised away.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "ked_kernels.h"

#define BATCHES 21
#define CALLS 20000

/* A steel link of 0.3 m turning at 30 rad/s, as in tests/benches/kernels.rs. */
static volatile double in_l = 0.3, in_m = 2.0, in_ea = 4.2e7, in_ei = 1.4e3, in_thetadot = 30.0, in_thetaddot = -450.0;
static volatile double in_x1dot = 0.8, in_y1dot = -1.1, in_x1ddot = 12.0, in_y1ddot = -7.5;
static volatile double in_c = 0.7648421872844884, in_s = 0.644217687237691;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

#define BENCH(element, N)                                                                                         \
    do {                                                                                                          \
        double mass[N * N], damping[N * N], stiffness[N * N], load[N], times[BATCHES], sum = 0.0;                 \
        int b, k, i;                                                                                              \
        for (b = 0; b < BATCHES; b++) {                                                                           \
            double t0 = now();                                                                                    \
            for (k = 0; k < CALLS; k++) {                                                                         \
                double l = in_l, m = in_m, ea = in_ea, ei = in_ei, w = in_thetadot, a = in_thetaddot;             \
                double c = in_c, s = in_s;                                                                        \
                ked_##element##_mass_global(l, m, c, s, mass);                                                    \
                ked_##element##_gyroscopic_global(l, m, w, c, s, damping);                                        \
                ked_##element##_dynamic_stiffness_global(l, m, ea, ei, w, a, c, s, stiffness);                    \
                ked_##element##_load_global(l, m, w, a, in_x1dot, in_y1dot, in_x1ddot, in_y1ddot, c, s, load);     \
                sum += mass[k % (N * N)] + damping[(k + 1) % (N * N)] + stiffness[(k + 2) % (N * N)] + load[k % N]; \
            }                                                                                                     \
            times[b] = (now() - t0) / CALLS;                                                                      \
        }                                                                                                         \
        for (i = 0; i < N * N; i++) sum += mass[i] + damping[i] + stiffness[i];                                   \
        qsort(times, BATCHES, sizeof times[0], by_value);                                                         \
        printf("%-8s %3d DOFs  four global blocks: median %7.1f ns (min %7.1f, max %7.1f)  checksum %.6e\n",      \
               #element, N, 1e9 * times[BATCHES / 2], 1e9 * times[0], 1e9 * times[BATCHES - 1], sum);            \
    } while (0)

int main(void)
{
    BENCH(cubic, KED_CUBIC_DOFS);
    BENCH(quintic, KED_QUINTIC_DOFS);
    BENCH(septic, KED_SEPTIC_DOFS);
    return 0;
}
