// What this VM's cores do per second, to tell a slow machine from a slow build
// (docs/performance.md, twelfth session):
//   - a chain of dependent integer adds: one per cycle, so the rate is the clock in GHz (a
//     little under it: the loop's own increment and branch share the cycles);
//   - eight independent chains of 256-bit fused multiply-adds: the FMA units' throughput (two
//     per cycle on a core with two 256-bit FMA pipes, as AMD Zen 3 and Intel since Haswell);
//   - eight independent 8-lane 32-bit gathers (vpgatherdd ymm) from a 2 KiB table in L1, the
//     indices changed every round: what a table-driven vector kernel (a ziggurat) would pay per
//     lookup (fourteenth session: about 13 cycles per gather on the AMD EPYC VM);
//   - eight independent chains of 256-bit square roots and of 256-bit divisions (vsqrtps,
//     vdivps): the divider's throughput, which Box-Muller's radius and logarithm use.
// Run it alone: another process on the same core halves both.
//
//     gcc -O2 -mavx2 -mfma -o /tmp/cpu_probe tools/cpu_probe.c && /tmp/cpu_probe
#include <immintrin.h>
#include <stdio.h>
#include <time.h>

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

int main(void) {
    const long adds = 400000000;
    long x = 0;
    double t0 = now();
    for (long i = 0; i < adds; i++) {
        __asm__ volatile("add $1,%0\n\tadd $1,%0\n\tadd $1,%0\n\tadd $1,%0" : "+r"(x));
    }
    double t = now() - t0;
    printf("dependent adds: %.2f G/s (about the clock in GHz)\n", 4.0 * adds / t / 1e9);

    const long rounds = 100000000;
    const __m256d m = _mm256_set1_pd(0.999999), c = _mm256_set1_pd(1e-7);
    // Eight different starting values: equal chains would be merged into one by the compiler.
    __m256d a0 = _mm256_set1_pd(1.0), a1 = _mm256_set1_pd(1.1), a2 = _mm256_set1_pd(1.2),
            a3 = _mm256_set1_pd(1.3), a4 = _mm256_set1_pd(1.4), a5 = _mm256_set1_pd(1.5),
            a6 = _mm256_set1_pd(1.6), a7 = _mm256_set1_pd(1.7);
    t0 = now();
    for (long i = 0; i < rounds; i++) {
        a0 = _mm256_fmadd_pd(a0, m, c);
        a1 = _mm256_fmadd_pd(a1, m, c);
        a2 = _mm256_fmadd_pd(a2, m, c);
        a3 = _mm256_fmadd_pd(a3, m, c);
        a4 = _mm256_fmadd_pd(a4, m, c);
        a5 = _mm256_fmadd_pd(a5, m, c);
        a6 = _mm256_fmadd_pd(a6, m, c);
        a7 = _mm256_fmadd_pd(a7, m, c);
        // Keeps the eight chains in registers, one FMA each per round.
        __asm__ volatile("" ::"x"(a0), "x"(a1), "x"(a2), "x"(a3), "x"(a4), "x"(a5), "x"(a6),
                         "x"(a7));
    }
    t = now() - t0;
    printf("256-bit FMAs:   %.2f G/s\n", 8.0 * rounds / t / 1e9);

    static int table[512];
    for (int j = 0; j < 512; j++) table[j] = j * 7 + 1;
    const __m256i mask = _mm256_set1_epi32(511), step = _mm256_set1_epi32(97);
    __m256i g[8];
    for (int k = 0; k < 8; k++)
        g[k] = _mm256_setr_epi32(k, 3 * k + 1, 5 * k + 2, 100 + k, 200 + 2 * k, 300 + k, 400 + k,
                                 511 - k);
    const long gathers = 20000000;
    t0 = now();
    for (long i = 0; i < gathers; i++) {
        for (int k = 0; k < 8; k++) {
            // The next indices depend on the gathered values only through an and, so the
            // eight chains overlap; the add of 97 changes the lanes' entries every round.
            __m256i v = _mm256_i32gather_epi32(table, g[k], 4);
            g[k] = _mm256_and_si256(_mm256_add_epi32(v, step), mask);
        }
        __asm__ volatile("" ::"x"(g[0]), "x"(g[1]), "x"(g[2]), "x"(g[3]), "x"(g[4]), "x"(g[5]),
                         "x"(g[6]), "x"(g[7]));
    }
    t = now() - t0;
    printf("8-lane gathers: %.3f G/s (%.2f ns each)\n", 8.0 * gathers / t / 1e9,
           t / (8.0 * gathers) * 1e9);

    __m256 q[8];
    for (int k = 0; k < 8; k++) q[k] = _mm256_set1_ps(1.5f + k);
    const __m256 one = _mm256_set1_ps(1.0f), two = _mm256_set1_ps(2.0f);
    const long roots = 20000000;
    t0 = now();
    for (long i = 0; i < roots; i++) {
        // sqrt(q + 1) stays in [1, ∞) and converges: no denormals, no overflow.
        for (int k = 0; k < 8; k++) q[k] = _mm256_sqrt_ps(_mm256_add_ps(q[k], one));
        __asm__ volatile("" ::"x"(q[0]), "x"(q[1]), "x"(q[2]), "x"(q[3]), "x"(q[4]), "x"(q[5]),
                         "x"(q[6]), "x"(q[7]));
    }
    t = now() - t0;
    printf("256-bit sqrts:  %.3f G/s (each chain also has an add)\n", 8.0 * roots / t / 1e9);
    t0 = now();
    for (long i = 0; i < roots; i++) {
        // 2 / (q + 1) for q near the fixed point 1: bounded, no denormals.
        for (int k = 0; k < 8; k++) q[k] = _mm256_div_ps(two, _mm256_add_ps(q[k], one));
        __asm__ volatile("" ::"x"(q[0]), "x"(q[1]), "x"(q[2]), "x"(q[3]), "x"(q[4]), "x"(q[5]),
                         "x"(q[6]), "x"(q[7]));
    }
    t = now() - t0;
    printf("256-bit divs:   %.3f G/s (each chain also has an add)\n", 8.0 * roots / t / 1e9);

    int gs[8];
    _mm256_storeu_si256((__m256i *)gs, _mm256_add_epi32(_mm256_add_epi32(g[0], g[1]), g[7]));
    float qs[8];
    _mm256_storeu_ps(qs, _mm256_add_ps(q[0], q[7]));
    printf("(gather and divider checksums: %d %g)\n", gs[0], qs[0]);

    double sum[4], s = 0;
    _mm256_storeu_pd(sum, _mm256_add_pd(_mm256_add_pd(_mm256_add_pd(a0, a1), _mm256_add_pd(a2, a3)),
                                      _mm256_add_pd(_mm256_add_pd(a4, a5), _mm256_add_pd(a6, a7))));
    for (int j = 0; j < 4; j++) s += sum[j];
    printf("(checksums, so nothing is optimised away: %g %ld)\n", s, x);
    return 0;
}
