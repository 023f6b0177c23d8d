/*
 * temporal_cut.c - Section 4.1, the initial temporal cut: the boundary b of Eq. 1-2
 * that best separates the motion of the first b windows of the block from the rest,
 * measured by the maximum mean discrepancy of a Gaussian kernel (Eq. 3) over
 * windowed vertex trajectories, searched bi-directionally over every b.
 *
 * Fixes and choices (docs/segmentation.md):
 *  - Eq. 2 prints -(H1 - H2 + H3).  The maximum mean discrepancy is H1 - 2 H2 + H3;
 *    minimising its negative is maximising it.  H1 and H3 are the *unbiased*
 *    estimates (no i = j terms): with the diagonal (K = 1) included, small
 *    subsequences score high by construction and the maximiser drifts to the ends.
 *  - Choice: a "trajectory" v_{b -> b+w} is the w frame-to-frame displacements of all
 *    vertices starting at frame b (3V w values), not the positions: a steady motion
 *    (constant velocity) then gives identical windows, so "one steady motion" is
 *    recognisable, and where the mesh sits or how far it has travelled does not
 *    matter.
 *  - Choice: lambda (not given by the paper) defaults to 1 / median of the pairwise
 *    squared window distances (the median heuristic), which makes the kernel
 *    scale-free.  A positive STM_PARAM_LAMBDA is used as is (units 1/length^2).
 *  - Case I as printed (b = gamma_init) cannot happen since b <= gamma_init - w, and
 *    with a data-adaptive lambda the raw discrepancy is about the same for every block.
 *    Choice: a permutation test.  The statistic is the maximum over b of the MMD
 *    weighted by b (m - b) / m^2 (m windows), which keeps the noisy splits with very
 *    few windows on one side from dominating; its value for the block is compared
 *    with its values under random permutations of the windows
 *    (STM__CUT_PERMUTATIONS, a fixed seed, so the result is deterministic), and
 *    behaviours are "distinct" when the permutation p-value is at most
 *    STM__CUT_ALPHA.  The boundary itself is the unweighted maximiser of Eq. 2.  Windows that differ by less than
 *    STM__CUT_STEADY of the motion's own size are one steady motion (not distinct)
 *    without any test.
 *  - b counts windows in the first subsequence (both sides keep at least two, as the
 *    unbiased estimate needs); |tau_init| = b + w (Section 4.1).
 */
#include "paper/adaptive.h"

#include <math.h>
#include <stdlib.h>

#define STM__CUT_PERMUTATIONS 99
#define STM__CUT_ALPHA 0.05
#define STM__CUT_STEADY 1e-6
#define STM__CUT_SEED 0x9e3779b97f4a7c15ull
/* Coordinates per chunk when accumulating the frame distances. */
#define STM__CUT_CHUNK 12288

/* xorshift64*: a small deterministic generator local to one call. */
static uint32_t next_random(uint64_t *state)
{
    uint64_t x = *state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    *state = x;
    return (uint32_t)((x * 0x2545f4914f6cdd1dull) >> 32);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Max over c in [2, m-2] of the unbiased MMD^2 of splitting the windows, in the order
 * perm, into [0, c) and [c, m), each split's MMD weighted by c (m - c) / m^2 when
 * `weighted`.  K is m x m, row-major; pre is (m+1)^2 scratch. */
static double max_mmd(const double *K, const uint32_t *perm, uint32_t m, int weighted,
                      double *pre, uint32_t *best_c)
{
    uint32_t i, j, c;
    size_t ld = (size_t)m + 1;
    double best = -HUGE_VAL, total;
    for (j = 0; j <= m; j++)
        pre[j] = 0.0;
    for (i = 0; i < m; i++) {
        double row = 0.0;
        pre[(i + 1) * ld] = 0.0;
        for (j = 0; j < m; j++) {
            row += K[(size_t)perm[i] * m + perm[j]];
            pre[(i + 1) * ld + j + 1] = pre[i * ld + j + 1] + row;
        }
    }
    total = pre[m * ld + m];
    for (c = 2; c + 2 <= m; c++) {
        double n1 = c, n2 = m - c;
        double s11 = pre[c * ld + c];
        double s12 = pre[c * ld + m] - s11;
        double s22 = total - s11 - 2.0 * s12;
        /* K(i, i) = 1: the unbiased estimate leaves the diagonal out. */
        double h1 = (s11 - n1) / (n1 * (n1 - 1.0));
        double h3 = (s22 - n2) / (n2 * (n2 - 1.0));
        double h2 = s12 / (n1 * n2);
        double mmd = h1 - 2.0 * h2 + h3;
        if (weighted)
            mmd *= n1 * n2 / ((double)m * m);
        if (mmd > best) {
            best = mmd;
            if (best_c)
                *best_c = c;
        }
    }
    return best;
}

stm_status stm__temporal_cut(const stm__mem *mem, const stm__frames_view *view, uint32_t w,
                             double lambda, stm__cut_result *out, char *detail)
{
    uint32_t n = view->tau, nd, m, i, j, s, best_c = 0;
    size_t len = 3 * (size_t)view->num_vertices, x, first, chunk;
    double *disp = NULL, *D = NULL, *W = NULL, *K = NULL, *pre = NULL, *sorted = NULL;
    double *norms = NULL;
    uint32_t *perm = NULL;
    double energy = 0.0, wmax = 0.0, observed;
    uint64_t rng = STM__CUT_SEED;
    uint32_t beaten = 0, p;
    stm_status st = STM_OK;

    memset(out, 0, sizeof(*out));
    out->tau_init = n;
    out->p_value = 1.0;
    if (w < 1 || n < w + 4 || len == 0)
        return STM_OK; /* too short to split: one behaviour */
    nd = n - 1;       /* displacements */
    m = nd - w + 1;   /* windows */

    chunk = len < STM__CUT_CHUNK ? len : STM__CUT_CHUNK;
    disp = (double *)stm__alloc_array(mem, (size_t)nd, chunk * sizeof(double));
    D = (double *)stm__calloc_array(mem, (size_t)nd * nd, sizeof(double));
    norms = (double *)stm__calloc_array(mem, (size_t)nd, sizeof(double));
    W = (double *)stm__alloc_array(mem, (size_t)m * m, sizeof(double));
    K = (double *)stm__alloc_array(mem, (size_t)m * m, sizeof(double));
    pre = (double *)stm__alloc_array(mem, ((size_t)m + 1) * (m + 1), sizeof(double));
    sorted = (double *)stm__alloc_array(mem, (size_t)m * m, sizeof(double));
    perm = (uint32_t *)stm__alloc_array(mem, m, sizeof(uint32_t));
    if (!disp || !D || !norms || !W || !K || !pre || !sorted || !perm) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (temporal cut)");
        goto done;
    }
    /* Squared distances between displacement frames, accumulated over chunks of
     * coordinates (memory: nd x chunk doubles, whatever V) and computed directly (not
     * from a Gram matrix) so that equal motions give an exact 0. */
    for (first = 0; first < len; first += chunk) {
        size_t cnt = len - first < chunk ? len - first : chunk;
        for (i = 0; i < nd; i++) {
            const float *a = view->frames + (size_t)i * view->stride + first;
            const float *b = a + view->stride;
            double *d = disp + (size_t)i * chunk;
            double e = 0.0;
            for (x = 0; x < cnt; x++) {
                d[x] = (double)b[x] - (double)a[x];
                e += d[x] * d[x];
            }
            norms[i] += e;
        }
        for (i = 0; i < nd; i++) {
            const double *a = disp + (size_t)i * chunk;
            for (j = i + 1; j < nd; j++) {
                const double *b = disp + (size_t)j * chunk;
                double acc = 0.0;
                for (x = 0; x < cnt; x++) {
                    double t = a[x] - b[x];
                    acc += t * t;
                }
                D[(size_t)i * nd + j] += acc;
            }
        }
    }
    for (i = 0; i < nd; i++) {
        /* Energy of the windows (each displacement counted once per window holding
         * it), the scale of the steady-motion test. */
        for (s = 0; s < w; s++)
            if (i >= s && i - s < m)
                energy += norms[i];
        for (j = i + 1; j < nd; j++)
            D[(size_t)j * nd + i] = D[(size_t)i * nd + j];
    }
    energy /= m;
    for (i = 0; i < m; i++)
        for (j = 0; j < m; j++) {
            double acc = 0.0;
            for (s = 0; s < w; s++)
                acc += D[(size_t)(i + s) * nd + (j + s)];
            W[(size_t)i * m + j] = acc;
            if (acc > wmax)
                wmax = acc;
        }
    if (!(wmax > STM__CUT_STEADY * energy))
        goto done; /* one steady motion (or none): case I */
    if (!(lambda > 0.0)) {
        size_t count = 0;
        double med;
        for (i = 0; i < m; i++)
            for (j = i + 1; j < m; j++)
                sorted[count++] = W[(size_t)i * m + j];
        qsort(sorted, count, sizeof(double), cmp_double);
        med = count % 2 ? sorted[count / 2]
                        : 0.5 * (sorted[count / 2 - 1] + sorted[count / 2]);
        if (!(med > 0.0)) { /* more than half the pairs equal: use the mean of the rest */
            double sum = 0.0;
            size_t pos = 0;
            for (x = 0; x < count; x++)
                if (sorted[x] > 0.0) {
                    sum += sorted[x];
                    pos++;
                }
            med = sum / (double)pos;
        }
        lambda = 1.0 / med;
    }
    out->lambda = lambda;
    for (i = 0; i < m; i++)
        for (j = 0; j < m; j++)
            K[(size_t)i * m + j] = exp(-lambda * W[(size_t)i * m + j]); /* Eq. 3 */
    for (i = 0; i < m; i++)
        perm[i] = i;
    out->mmd = max_mmd(K, perm, m, 0, pre, &best_c);
    observed = max_mmd(K, perm, m, 1, pre, NULL);
    for (p = 0; p < STM__CUT_PERMUTATIONS; p++) {
        for (i = m - 1; i > 0; i--) { /* Fisher-Yates */
            uint32_t r = next_random(&rng) % (i + 1), t = perm[i];
            perm[i] = perm[r];
            perm[r] = t;
        }
        if (max_mmd(K, perm, m, 1, pre, NULL) >= observed)
            beaten++;
    }
    out->b = best_c;
    out->p_value = (1.0 + beaten) / (1.0 + STM__CUT_PERMUTATIONS);
    out->distinct = out->p_value <= STM__CUT_ALPHA;
    if (out->distinct)
        out->tau_init = best_c + w;
done:
    stm__free(mem, disp);
    stm__free(mem, norms);
    stm__free(mem, D);
    stm__free(mem, W);
    stm__free(mem, K);
    stm__free(mem, pre);
    stm__free(mem, sorted);
    stm__free(mem, perm);
    return st;
}
