/* The engine's symmetric pair loop (crates/formation-core/src/sim/mutual.rs) written out in
 * AVX2 intrinsics, with the inverse square root and the reactions swapped in and out, to
 * find what bounds it on this CPU: cycles per vector of four pairs, one thread.
 *
 *   gcc -O2 -o pairloop pairloop.c && ./pairloop [N]      (N robots, default 4096)
 *
 * A row is robot k against partners k+1..N: r² = dx² + dy², 1/r, the cubic-log weight
 * w = ξ (r² − d0³/r) / r, zero beyond the cutoff, w·(dx, dy) added to the row's sums and,
 * with reactions, taken from each partner's (a load and a store of fx, fy and the least r²
 * a partner vector), as the engine does. Variants of 1/r:
 *   exact      vsqrtpd then vdivpd (the engine's avx2 kernel, correctly rounded);
 *   rsqrt      f32 vrsqrtps widened, refined by the binomial series to full precision with
 *              FMAs (the AVX-512 kernel's method on AVX2), the input clamped to f32's range;
 *   rsqrt-nc   the same without the clamp;
 *   alternate  exact and rsqrt on alternate vectors (the divider and the FMA units each
 *              taking half);
 *   none       1/r = r² (no inverse root at all): what the rest of the loop costs.
 * "rows2" runs two rows against each partner vector (half the loads and stores a pair).
 * The cycle figures assume the clock given as argv[2] (GHz, default 3.2: flops.c measures
 * it). Best of 3 timings, so a busy neighbour can only make a figure look slower.
 */
#define _POSIX_C_SOURCE 199309L
#include <immintrin.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

#define AVX __attribute__((target("avx2,fma"), always_inline)) static inline

AVX __m256d inv_exact(__m256d x) { return _mm256_div_pd(_mm256_set1_pd(1.0), _mm256_sqrt_pd(x)); }

AVX __m256d refine(__m256d x, __m256d y0) {
    /* e = 1 − x y0², 1/√x = y0 (1 + e/2 + 3e²/8 + 5e³/16 + 35e⁴/128): |e| < 2⁻¹⁰. */
    __m256d e = _mm256_fnmadd_pd(_mm256_mul_pd(x, y0), y0, _mm256_set1_pd(1.0));
    __m256d e2 = _mm256_mul_pd(e, e);
    __m256d lo = _mm256_fmadd_pd(e, _mm256_set1_pd(3.0 / 8), _mm256_set1_pd(0.5));
    __m256d hi = _mm256_fmadd_pd(e, _mm256_set1_pd(35.0 / 128), _mm256_set1_pd(5.0 / 16));
    return _mm256_fmadd_pd(_mm256_mul_pd(y0, e), _mm256_fmadd_pd(e2, hi, lo), y0);
}

AVX __m256d inv_rsqrt(__m256d x) {
    __m256d c = _mm256_min_pd(_mm256_max_pd(x, _mm256_set1_pd(1e-36)), _mm256_set1_pd(1e36));
    return refine(x, _mm256_cvtps_pd(_mm_rsqrt_ps(_mm256_cvtpd_ps(c))));
}

AVX __m256d inv_rsqrt_nc(__m256d x) { return refine(x, _mm256_cvtps_pd(_mm_rsqrt_ps(_mm256_cvtpd_ps(x)))); }

AVX __m256d inv_none(__m256d x) { return x; }

typedef struct {
    const double *xs, *ys;
    double *rx, *ry, *rn;
} Cols;

/* One vector of partners at j for the row at (x0, y0); `k` picks the variant's 1/r for the
 * alternating one. */
#define PAIR(INV, REACT)                                                                       \
    {                                                                                          \
        __m256d dx = _mm256_sub_pd(_mm256_loadu_pd(c.xs + j), x0);                             \
        __m256d dy = _mm256_sub_pd(_mm256_loadu_pd(c.ys + j), y0);                             \
        __m256d r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));             \
        __m256d inv = INV(r2);                                                                 \
        __m256d w = _mm256_mul_pd(_mm256_fnmadd_pd(d03, inv, r2), _mm256_mul_pd(xi, inv));    \
        w = _mm256_andnot_pd(_mm256_cmp_pd(r2, cut, _CMP_GT_OQ), w);                           \
        fx = _mm256_fmadd_pd(w, dx, fx);                                                       \
        fy = _mm256_fmadd_pd(w, dy, fy);                                                       \
        nr = _mm256_min_pd(r2, nr);                                                            \
        if (REACT) {                                                                           \
            _mm256_storeu_pd(c.rx + j, _mm256_fnmadd_pd(w, dx, _mm256_loadu_pd(c.rx + j)));    \
            _mm256_storeu_pd(c.ry + j, _mm256_fnmadd_pd(w, dy, _mm256_loadu_pd(c.ry + j)));    \
            _mm256_storeu_pd(c.rn + j, _mm256_min_pd(r2, _mm256_loadu_pd(c.rn + j)));          \
        }                                                                                      \
    }

#define SETUP                                                                                  \
    __m256d x0 = _mm256_set1_pd(px), y0 = _mm256_set1_pd(py), fx = _mm256_setzero_pd(),       \
            fy = fx, nr = _mm256_set1_pd(1e300);                                               \
    __m256d d03 = _mm256_set1_pd(1.0), xi = _mm256_set1_pd(0.5), cut = _mm256_set1_pd(1e6);
#define FINISH                                                                                 \
    double o[4];                                                                               \
    _mm256_storeu_pd(o, _mm256_add_pd(_mm256_add_pd(fx, fy), nr));                             \
    return o[0] + o[1] + o[2] + o[3];

#define ROW(NAME, INV, REACT)                                                                  \
    __attribute__((target("avx2,fma"))) static double NAME(Cols c, int n, double px, double py) { \
        SETUP for (int j = 0; j < n; j += 4) PAIR(INV, REACT) FINISH                           \
    }
ROW(row_exact, inv_exact, 1)
ROW(row_rsqrt, inv_rsqrt, 1)
ROW(row_rsqrt_nc, inv_rsqrt_nc, 1)
ROW(row_none, inv_none, 1)
ROW(row_exact_noreact, inv_exact, 0)
ROW(row_rsqrt_noreact, inv_rsqrt, 0)
ROW(row_none_noreact, inv_none, 0)

__attribute__((target("avx2,fma"))) static double row_alternate(Cols c, int n, double px, double py) {
    SETUP for (int j = 0; j + 8 <= n; j += 4) {
        PAIR(inv_exact, 1)
        j += 4;
        PAIR(inv_rsqrt, 1)
    }
    FINISH
}

/* Two rows, (px, py) and a neighbour, against each partner vector. */
__attribute__((target("avx2,fma"))) static double row2_exact(Cols c, int n, double px, double py) {
    double s = 0;
    {
        SETUP __m256d x1 = _mm256_set1_pd(px + 0.5), y1 = _mm256_set1_pd(py + 0.25);
        __m256d gx = _mm256_setzero_pd(), gy = gx;
        for (int j = 0; j < n; j += 4) {
            __m256d X = _mm256_loadu_pd(c.xs + j), Y = _mm256_loadu_pd(c.ys + j);
            __m256d dx = _mm256_sub_pd(X, x0), dy = _mm256_sub_pd(Y, y0);
            __m256d ex = _mm256_sub_pd(X, x1), ey = _mm256_sub_pd(Y, y1);
            __m256d r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
            __m256d s2 = _mm256_add_pd(_mm256_mul_pd(ex, ex), _mm256_mul_pd(ey, ey));
            __m256d inv = inv_exact(r2), inw = inv_exact(s2);
            __m256d w = _mm256_mul_pd(_mm256_fnmadd_pd(d03, inv, r2), _mm256_mul_pd(xi, inv));
            __m256d v = _mm256_mul_pd(_mm256_fnmadd_pd(d03, inw, s2), _mm256_mul_pd(xi, inw));
            w = _mm256_andnot_pd(_mm256_cmp_pd(r2, cut, _CMP_GT_OQ), w);
            v = _mm256_andnot_pd(_mm256_cmp_pd(s2, cut, _CMP_GT_OQ), v);
            fx = _mm256_fmadd_pd(w, dx, fx);
            fy = _mm256_fmadd_pd(w, dy, fy);
            gx = _mm256_fmadd_pd(v, ex, gx);
            gy = _mm256_fmadd_pd(v, ey, gy);
            nr = _mm256_min_pd(_mm256_min_pd(r2, s2), nr);
            __m256d ox = _mm256_fnmadd_pd(w, dx, _mm256_loadu_pd(c.rx + j));
            __m256d oy = _mm256_fnmadd_pd(w, dy, _mm256_loadu_pd(c.ry + j));
            _mm256_storeu_pd(c.rx + j, _mm256_fnmadd_pd(v, ex, ox));
            _mm256_storeu_pd(c.ry + j, _mm256_fnmadd_pd(v, ey, oy));
            _mm256_storeu_pd(c.rn + j, _mm256_min_pd(_mm256_min_pd(r2, s2), _mm256_loadu_pd(c.rn + j)));
        }
        fx = _mm256_add_pd(fx, gx);
        fy = _mm256_add_pd(fy, gy);
        double o[4];
        _mm256_storeu_pd(o, _mm256_add_pd(_mm256_add_pd(fx, fy), nr));
        s = o[0] + o[1] + o[2] + o[3];
    }
    return s;
}

typedef double (*Row)(Cols, int, double, double);

int main(int argc, char **argv) {
    int n = argc > 1 ? atoi(argv[1]) : 4096;
    double ghz = argc > 2 ? atof(argv[2]) : 3.2;
    if (n < 16 || !__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) {
        fprintf(stderr, "needs N >= 16 and a CPU with AVX2 and FMA\n");
        return 2;
    }
    n &= ~3;
    /* Columns 1 KiB apart modulo 4 KiB (as the engine's Sums), so no store aliases a load. */
    double *buf = calloc(5 * (size_t)n + 5 * 136, sizeof(double));
    Cols c = {buf, buf + n + 136, buf + 2 * n + 272, buf + 3 * n + 408, buf + 4 * n + 544};
    for (int i = 0; i < n; i++) {
        ((double *)c.xs)[i] = i % 64;
        ((double *)c.ys)[i] = i / 64;
    }
    struct { const char *name; Row f; int rows; } v[] = {
        {"exact", row_exact, 1},           {"rsqrt", row_rsqrt, 1},
        {"rsqrt-nc", row_rsqrt_nc, 1},     {"alternate", row_alternate, 1},
        {"none", row_none, 1},             {"rows2 exact", row2_exact, 2},
        {"exact, no reactions", row_exact_noreact, 1},
        {"rsqrt, no reactions", row_rsqrt_noreact, 1},
        {"none, no reactions", row_none_noreact, 1},
    };
    printf("N = %d, cycles per vector of 4 pairs at %.2f GHz (best of 3)\n", n, ghz);
    double sink = 0;
    for (size_t f = 0; f < sizeof v / sizeof v[0]; f++) {
        double best = 1e300;
        for (int rep = 0; rep < 3; rep++) {
            double t = now();
            long vecs = 0;
            for (int k = 0; k + 4 < n; k++) {
                int s = (k + 4) & ~3; /* partners from an aligned vector after k */
                Cols at = {c.xs + s, c.ys + s, c.rx + s, c.ry + s, c.rn + s};
                sink += v[f].f(at, n - s, c.xs[k], c.ys[k]);
                vecs += (long)(n - s) / 4 * v[f].rows;
            }
            t = now() - t;
            if (t / vecs < best) best = t / vecs;
        }
        printf("  %-22s %6.2f ns  %5.1f cycles\n", v[f].name, best * 1e9, best * ghz * 1e9);
    }
    fprintf(stderr, "(checksum %g)\n", sink);
    free(buf);
    return 0;
}
