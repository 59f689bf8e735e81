// What this VM's cores do per second, to tell a slow machine from a slow build
// (docs/performance.md, twelfth session):
//   - a chain of dependent integer adds: one per cycle, so the rate is the clock in GHz (a
//     little under it: the loop's own increment and branch share the cycles);
//   - eight independent chains of 256-bit fused multiply-adds: the FMA units' throughput (two
//     per cycle on a core with two 256-bit FMA pipes, as AMD Zen 3 and Intel since Haswell).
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

    double sum[4], s = 0;
    _mm256_storeu_pd(sum, _mm256_add_pd(_mm256_add_pd(_mm256_add_pd(a0, a1), _mm256_add_pd(a2, a3)),
                                      _mm256_add_pd(_mm256_add_pd(a4, a5), _mm256_add_pd(a6, a7))));
    for (int j = 0; j < 4; j++) s += sum[j];
    printf("(checksums, so nothing is optimised away: %g %ld)\n", s, x);
    return 0;
}
