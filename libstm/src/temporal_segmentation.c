/*
 * temporal_segmentation.c - Section 4.3, Algorithm 2 ("Temporal Segmentation"): for
 * every vertex group, the number of principal components at omega inside a window of
 * |tau_init| frames that slides one frame at a time; the segment ends where any
 * group's count first differs from its count in the initial window (Fig. 5).
 *
 * Fixes and choices (docs/segmentation.md):
 *  - Algorithm 2's `break` leaves only the inner loop, so read literally the outer loop
 *    always runs to gamma_max and b = gamma_max.  Implemented is what the text says:
 *    stop at the first window in which any group's count changes.
 *  - Choice: the window of step i is read as the |tau_init| frames *ending* at i, so
 *    that the loop "i = |tau_init| + 1 -> gamma_max" slides one frame at a time from
 *    the initial window and never looks past gamma_max (read as starting at i, the
 *    windows jump a whole window ahead first and reach gamma_max + |tau_init| - 1).
 *    The segment is then every frame of the windows whose counts did not change:
 *    frames [0, i) when the window ending at i is the first to differ.
 *  - The count of a window is that of the PCA of Eq. 5: per-frame, per-axis centred
 *    rows of the group's own vertices, k the least with omega of the energy.
 *  - Incremental window: the window's tau_init x tau_init Gram matrix of centred frames
 *    is kept, and a step computes only the inner products of the entering frame with
 *    the others, O(|V_g| |tau_init|); the eigenvalues of the small matrix (LAPACK
 *    dsyevd, O(|tau_init|^3)) give the count.  The Gram matrix is kept in ring order:
 *    a symmetric permutation does not change eigenvalues.
 *  - Groups are independent (Section 4.3, "Parallel computing") and run as tasks on
 *    up to `threads` threads.  Each task is computed the same way on any thread, so
 *    the boundary does not depend on the thread count; run sequentially, a group
 *    stops at the boundary found so far, which saves work but not the result.
 */
#include "adaptive.h"

typedef struct tseg_ctx {
    const stm__mem *mem;
    const stm__frames_view *view;
    const uint32_t *const *members;
    const uint32_t *num_members;
    uint32_t window;
    double omega;
    uint32_t *end;       /* per group: first window end whose count changed, or tau */
    uint32_t limit;      /* sequential runs: no need to look at or past this end */
    int sequential;
    char (*details)[STM__DETAIL_SIZE];
} tseg_ctx;

/* Centred rows of frame t for the group (3n doubles). */
static void centred_frame(const stm__frames_view *view, const uint32_t *list, uint32_t n,
                          uint32_t t, double *y)
{
    const float *f = view->frames + (size_t)t * view->stride;
    double s[3] = {0, 0, 0};
    uint32_t i;
    for (i = 0; i < n; i++) {
        const float *p = f + 3 * (size_t)list[i];
        y[3 * i] = p[0];
        y[3 * i + 1] = p[1];
        y[3 * i + 2] = p[2];
        s[0] += p[0];
        s[1] += p[1];
        s[2] += p[2];
    }
    s[0] /= n;
    s[1] /= n;
    s[2] /= n;
    for (i = 0; i < n; i++) {
        y[3 * i] -= s[0];
        y[3 * i + 1] -= s[1];
        y[3 * i + 2] -= s[2];
    }
}

static double dot(const double *a, const double *b, size_t n)
{
    double acc = 0.0;
    size_t i;
    for (i = 0; i < n; i++)
        acc += a[i] * b[i];
    return acc;
}

static stm_status tseg_group(void *vctx, uint32_t g)
{
    tseg_ctx *ctx = (tseg_ctx *)vctx;
    const stm__frames_view *view = ctx->view;
    const uint32_t *list = ctx->members[g];
    uint32_t n = ctx->num_members[g], L = ctx->window, tau = view->tau, e, i, j, k0, k;
    uint32_t limit = ctx->sequential ? ctx->limit : tau;
    size_t len = 3 * (size_t)n;
    double *rows = (double *)stm__alloc_array(ctx->mem, (size_t)L, len * sizeof(double));
    double *P = (double *)stm__alloc_array(ctx->mem, (size_t)L * L, sizeof(double));
    double *work = (double *)stm__alloc_array(ctx->mem, (size_t)L * L, sizeof(double));
    char *detail = ctx->details[g];
    stm_status st = STM_OK;

    ctx->end[g] = tau;
    if (!rows || !P || !work) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                       "out of memory (temporal segmentation)");
        goto done;
    }
    if (n == 0)
        goto done;
    /* The initial window [0, L). */
    for (i = 0; i < L; i++) {
        centred_frame(view, list, n, i, rows + i * len);
        for (j = 0; j <= i; j++)
            P[(size_t)i * L + j] = P[(size_t)j * L + i] =
                dot(rows + i * len, rows + j * len, len);
    }
    memcpy(work, P, (size_t)L * L * sizeof(double));
    st = stm__gram_components(ctx->mem, work, L, ctx->omega, &k0, detail);
    /* Slide: the window ending at e replaces frame e - L (ring slot e % L). */
    for (e = L; st == STM_OK && e < limit; e++) {
        uint32_t slot = e % L;
        double *y = rows + slot * len;
        centred_frame(view, list, n, e, y);
        for (j = 0; j < L; j++)
            P[(size_t)slot * L + j] = P[(size_t)j * L + slot] = dot(y, rows + j * len, len);
        memcpy(work, P, (size_t)L * L * sizeof(double));
        st = stm__gram_components(ctx->mem, work, L, ctx->omega, &k, detail);
        if (st == STM_OK && k != k0) {
            ctx->end[g] = e;
            break;
        }
    }
    if (ctx->sequential && ctx->end[g] < ctx->limit)
        ctx->limit = ctx->end[g];
done:
    stm__free(ctx->mem, rows);
    stm__free(ctx->mem, P);
    stm__free(ctx->mem, work);
    return st;
}

stm_status stm__temporal_segmentation(const stm__mem *mem, const stm__frames_view *view,
                                      uint32_t num_groups, const uint32_t *const *members,
                                      const uint32_t *num_members, uint32_t window,
                                      double omega, uint32_t threads, uint32_t *tau,
                                      int *changed, char *detail)
{
    tseg_ctx ctx;
    uint32_t g;
    stm_status st;
    *tau = view->tau;
    *changed = 0;
    if (window < 1 || window >= view->tau || num_groups == 0)
        return STM_OK; /* no window can slide: the segment is the whole view */
    ctx.mem = mem;
    ctx.view = view;
    ctx.members = members;
    ctx.num_members = num_members;
    ctx.window = window;
    ctx.omega = omega;
    ctx.limit = view->tau;
    ctx.sequential = threads <= 1 || num_groups == 1;
    ctx.end = (uint32_t *)stm__alloc_array(mem, num_groups, sizeof(uint32_t));
    ctx.details = (char(*)[STM__DETAIL_SIZE])stm__alloc_array(mem, num_groups,
                                                               STM__DETAIL_SIZE);
    if (!ctx.end || !ctx.details) {
        stm__free(mem, ctx.end);
        stm__free(mem, ctx.details);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                         "out of memory (temporal segmentation)");
    }
    for (g = 0; g < num_groups; g++)
        ctx.details[g][0] = '\0';
    st = stm__parallel_for(ctx.sequential ? 1 : threads, num_groups, tseg_group, &ctx);
    if (st == STM_OK) {
        for (g = 0; g < num_groups; g++)
            if (ctx.end[g] < *tau)
                *tau = ctx.end[g];
        *changed = *tau < view->tau;
    } else {
        for (g = 0; g < num_groups; g++)
            if (ctx.details[g][0]) {
                memcpy(detail, ctx.details[g], STM__DETAIL_SIZE);
                break;
            }
    }
    stm__free(mem, ctx.end);
    stm__free(mem, ctx.details);
    return st;
}
