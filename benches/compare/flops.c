/* Cycles per float64 square root and division on this machine, and the core clock.
 *
 *   gcc -O2 -march=native -fno-math-errno -o flops flops.c && ./flops
 *
 * Prints one `key value` line each (run.py reads them):
 *   ghz              core clock under load, from a chain of dependent integer adds
 *                    (one cycle each on every x86 core since the Pentium Pro);
 *   sqrt_pd, div_pd  cycles per f64 lane for 256-bit vsqrtpd / vdivpd, 8 independent
 *                    chains (throughput, not latency), when AVX is available;
 *   sqrt_pd128, div_pd128  the same for 128-bit sqrtpd / divpd (SSE2, the x86-64
 *                    baseline that rustc targets by default);
 *   sqrt_sd, div_sd  the same for scalar sqrtsd / divsd;
 *   fma_pd512        cycles per 512-bit vfmadd (throughput: 0.5 with two FMA ports), when
 *                    AVX-512F is available: the unit of the AVX-512 pair kernel's floor.
 * Each figure is the best of 51 short runs, so a busy neighbour can only make it look slower,
 * never faster.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <time.h>
#include <immintrin.h>

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

#define REPS 51

/* Seconds per dependent add: 100 adds an iteration, the loop's own uops run alongside. */
static double add_chain(long iters) {
    double best = 1e30;
    for (int r = 0; r < REPS; r++) {
        uint64_t a = 1, b = 3;
        double t0 = now();
        for (long i = 0; i < iters; i++) {
#define A10 "add %1, %0\n\t" "add %1, %0\n\t" "add %1, %0\n\t" "add %1, %0\n\t" "add %1, %0\n\t" \
            "add %1, %0\n\t" "add %1, %0\n\t" "add %1, %0\n\t" "add %1, %0\n\t" "add %1, %0\n\t"
            __asm__ volatile(A10 A10 A10 A10 A10 A10 A10 A10 A10 A10 : "+r"(a) : "r"(b));
        }
        double t = (now() - t0) / (iters * 100.0);
        if (a == 42) puts("");
        if (t < best) best = t;
    }
    return best;
}

/* Throughput over an L1-resident array of 1024 values in [1, 10^4) (the range of r²
 * in the benchmark): s_k += op(a[i]) into 8 accumulators, so the adds never limit. */
#define LEN 1024
static double data[LEN];

#define SCALAR_BENCH(name, OP)                                                         \
    static double name(long sweeps) {                                                  \
        double best = 1e30;                                                            \
        for (int r = 0; r < REPS; r++) {                                               \
            volatile double cc = 3.375;                                                \
            double c = cc; (void)c;                                                    \
            double s[8] = {0};                                                         \
            double t0 = now();                                                         \
            for (long w = 0; w < sweeps; w++) {                                        \
                for (int i = 0; i < LEN; i += 8) {                                     \
                    for (int k = 0; k < 8; k++) {                                      \
                        double v = data[i + k];                                        \
                        __asm__ volatile("" : "+x"(v)); /* keep it scalar */           \
                        s[k] += OP(v);                                                 \
                    }                                                                  \
                }                                                                      \
            }                                                                          \
            double t = (now() - t0) / (sweeps * (double)LEN);                          \
            volatile double sink = s[0] + s[1] + s[2] + s[3] + s[4] + s[5] + s[6] + s[7]; \
            (void)sink;                                                                \
            if (t < best) best = t;                                                    \
        }                                                                              \
        return best;                                                                   \
    }

#define SQRT_OP(x) __builtin_sqrt(x)
#define DIV_OP(x) (c / (x))
SCALAR_BENCH(scalar_sqrt, SQRT_OP)
SCALAR_BENCH(scalar_div, DIV_OP)

/* 128-bit sqrtpd / divpd: the x86-64 baseline (SSE2), what rustc emits by default. */
#define XMM_BENCH(name, OP)                                                            \
    static double name(long sweeps) {                                                  \
        double best = 1e30;                                                            \
        for (int r = 0; r < REPS; r++) {                                               \
            volatile double cc = 3.375;                                                \
            __m128d c = _mm_set1_pd(cc); (void)c;                                      \
            __m128d s0 = _mm_setzero_pd(), s1 = s0, s2 = s0, s3 = s0;                  \
            __m128d s4 = s0, s5 = s0, s6 = s0, s7 = s0;                                \
            double t0 = now();                                                         \
            for (long w = 0; w < sweeps; w++) {                                        \
                for (int i = 0; i < LEN; i += 16) {                                    \
                    s0 = _mm_add_pd(s0, OP(_mm_loadu_pd(data + i)));                   \
                    s1 = _mm_add_pd(s1, OP(_mm_loadu_pd(data + i + 2)));               \
                    s2 = _mm_add_pd(s2, OP(_mm_loadu_pd(data + i + 4)));               \
                    s3 = _mm_add_pd(s3, OP(_mm_loadu_pd(data + i + 6)));               \
                    s4 = _mm_add_pd(s4, OP(_mm_loadu_pd(data + i + 8)));               \
                    s5 = _mm_add_pd(s5, OP(_mm_loadu_pd(data + i + 10)));              \
                    s6 = _mm_add_pd(s6, OP(_mm_loadu_pd(data + i + 12)));              \
                    s7 = _mm_add_pd(s7, OP(_mm_loadu_pd(data + i + 14)));              \
                }                                                                      \
            }                                                                          \
            double t = (now() - t0) / (sweeps * (double)LEN);                          \
            __m128d s = _mm_add_pd(_mm_add_pd(_mm_add_pd(s0, s1), _mm_add_pd(s2, s3)), \
                                   _mm_add_pd(_mm_add_pd(s4, s5), _mm_add_pd(s6, s7))); \
            double out[2];                                                             \
            _mm_storeu_pd(out, s);                                                     \
            volatile double sink = out[0] + out[1];                                    \
            (void)sink;                                                                \
            if (t < best) best = t;                                                    \
        }                                                                              \
        return best;                                                                   \
    }
#define XSQRT_OP(v) _mm_sqrt_pd(v)
#define XDIV_OP(v) _mm_div_pd(c, v)
XMM_BENCH(xmm_sqrt, XSQRT_OP)
XMM_BENCH(xmm_div, XDIV_OP)

#ifdef __AVX__
#define VECTOR_BENCH(name, OP)                                                         \
    static double name(long sweeps) {                                                  \
        double best = 1e30;                                                            \
        for (int r = 0; r < REPS; r++) {                                               \
            volatile double cc = 3.375;                                                \
            __m256d c = _mm256_set1_pd(cc); (void)c;                                   \
            __m256d s0 = _mm256_setzero_pd(), s1 = s0, s2 = s0, s3 = s0;               \
            __m256d s4 = s0, s5 = s0, s6 = s0, s7 = s0;                                \
            double t0 = now();                                                         \
            for (long w = 0; w < sweeps; w++) {                                        \
                for (int i = 0; i < LEN; i += 32) {                                    \
                    s0 = _mm256_add_pd(s0, OP(_mm256_loadu_pd(data + i)));             \
                    s1 = _mm256_add_pd(s1, OP(_mm256_loadu_pd(data + i + 4)));         \
                    s2 = _mm256_add_pd(s2, OP(_mm256_loadu_pd(data + i + 8)));         \
                    s3 = _mm256_add_pd(s3, OP(_mm256_loadu_pd(data + i + 12)));        \
                    s4 = _mm256_add_pd(s4, OP(_mm256_loadu_pd(data + i + 16)));        \
                    s5 = _mm256_add_pd(s5, OP(_mm256_loadu_pd(data + i + 20)));        \
                    s6 = _mm256_add_pd(s6, OP(_mm256_loadu_pd(data + i + 24)));        \
                    s7 = _mm256_add_pd(s7, OP(_mm256_loadu_pd(data + i + 28)));        \
                }                                                                      \
            }                                                                          \
            double t = (now() - t0) / (sweeps * (double)LEN);                          \
            __m256d s = _mm256_add_pd(_mm256_add_pd(_mm256_add_pd(s0, s1), _mm256_add_pd(s2, s3)), \
                                      _mm256_add_pd(_mm256_add_pd(s4, s5), _mm256_add_pd(s6, s7))); \
            double out[4];                                                             \
            _mm256_storeu_pd(out, s);                                                  \
            volatile double sink = out[0] + out[3];                                    \
            (void)sink;                                                                \
            if (t < best) best = t;                                                    \
        }                                                                              \
        return best;                                                                   \
    }
#define VSQRT_OP(v) _mm256_sqrt_pd(v)
#define VDIV_OP(v) _mm256_div_pd(c, v)
VECTOR_BENCH(vector_sqrt, VSQRT_OP)
VECTOR_BENCH(vector_div, VDIV_OP)
#endif

#ifdef __AVX512F__
/* Seconds per 512-bit FMA, throughput: 12 independent chains s_k = s_k * a + b in
 * registers, so neither latency nor loads limit. The AVX-512 pair kernel is FMA-class
 * instructions (mul, add, fma, min, compare, vrsqrt14pd) all on the same two ports. */
static double zmm_fma(long iters) {
    double best = 1e30;
    for (int r = 0; r < REPS; r++) {
        volatile double av = 0.999999, bv = 1e-7, one = 1.0;
        __m512d a = _mm512_set1_pd(av), b = _mm512_set1_pd(bv);
        /* Distinct starts, so that the compiler cannot merge the chains. */
#define START(k) _mm512_set1_pd(one + (k) * 1e-3)
        __m512d s0 = START(0), s1 = START(1), s2 = START(2), s3 = START(3), s4 = START(4);
        __m512d s5 = START(5), s6 = START(6), s7 = START(7), s8 = START(8), s9 = START(9);
        __m512d s10 = START(10), s11 = START(11);
        double t0 = now();
        for (long i = 0; i < iters; i++) {
            s0 = _mm512_fmadd_pd(s0, a, b); s1 = _mm512_fmadd_pd(s1, a, b);
            s2 = _mm512_fmadd_pd(s2, a, b); s3 = _mm512_fmadd_pd(s3, a, b);
            s4 = _mm512_fmadd_pd(s4, a, b); s5 = _mm512_fmadd_pd(s5, a, b);
            s6 = _mm512_fmadd_pd(s6, a, b); s7 = _mm512_fmadd_pd(s7, a, b);
            s8 = _mm512_fmadd_pd(s8, a, b); s9 = _mm512_fmadd_pd(s9, a, b);
            s10 = _mm512_fmadd_pd(s10, a, b); s11 = _mm512_fmadd_pd(s11, a, b);
        }
        double t = (now() - t0) / (iters * 12.0);
        __m512d s = _mm512_add_pd(_mm512_add_pd(_mm512_add_pd(s0, s1), _mm512_add_pd(s2, s3)),
                                  _mm512_add_pd(_mm512_add_pd(s4, s5), _mm512_add_pd(s6, s7)));
        s = _mm512_add_pd(s, _mm512_add_pd(_mm512_add_pd(s8, s9), _mm512_add_pd(s10, s11)));
        double out[8];
        _mm512_storeu_pd(out, s);
        volatile double sink = out[0];
        (void)sink;
        if (t < best) best = t;
    }
    return best;
}
#endif

int main(void) {
    /* Calibrate the add chain to about 2 ms: short runs are the likelier to go unpreempted. */
    long iters = 1000;
    while (add_chain(iters) * iters * 100.0 < 0.002 && iters < (1L << 30)) iters *= 2;
    double cycle = add_chain(iters);
    double ghz = 1e-9 / cycle;
    printf("ghz %.4f\n", ghz);
    uint64_t z = 88172645463325252ULL; /* xorshift: fixed values, the same every run */
    for (int i = 0; i < LEN; i++) {
        z ^= z << 13, z ^= z >> 7, z ^= z << 17;
        data[i] = 1.0 + 9999.0 * (double)(z >> 11) / 9007199254740992.0;
    }
    long sweeps = 500; /* 0.5 M operations, 0.5 to 3 ms */
    printf("sqrt_sd %.3f\n", scalar_sqrt(sweeps) / cycle);
    printf("div_sd %.3f\n", scalar_div(sweeps) / cycle);
    printf("sqrt_pd128 %.3f\n", xmm_sqrt(sweeps) / cycle);
    printf("div_pd128 %.3f\n", xmm_div(sweeps) / cycle);
#ifdef __AVX__
    printf("sqrt_pd %.3f\n", vector_sqrt(sweeps) / cycle);
    printf("div_pd %.3f\n", vector_div(sweeps) / cycle);
#endif
#ifdef __AVX512F__
    printf("fma_pd512 %.3f\n", zmm_fma(sweeps * 100) / cycle);
#endif
    return 0;
}
