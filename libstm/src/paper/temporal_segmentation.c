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
 *    the others, O(|V_g| |tau_init|), straight from the buffered frames; the eigenvalues of the small matrix (LAPACK
 *    dsyevd, O(|tau_init|^3)) give the count.  The Gram matrix is kept in ring order:
 *    a symmetric permutation does not change eigenvalues.
 *  - Groups are independent (Section 4.3, "Parallel computing") and run as tasks on
 *    up to `threads` threads.  A group stops at the earliest change any group has
 *    found so far (shared under a mutex), which saves work; the boundary is the
 *    minimum over the groups of their first change, and a group that stops early
 *    only leaves out ends past that minimum, so the result does not depend on the
 *    thread count or on the order in which the tasks run.
 */
#include "paper/adaptive.h"
#include "parallel.h"

#include <pthread.h>

typedef struct tseg_ctx {
    const stm__mem *mem;
    const stm__frames_view *view;
    const uint32_t *const *members;
    const uint32_t *num_members;
    uint32_t window;
    double omega;
    uint32_t *end;       /* per group: first window end whose count changed, or tau */
    uint32_t limit;      /* the earliest change found so far: no group needs to look at
                            or past it (under `lock` when tasks run in parallel) */
    int sequential;
    pthread_mutex_t lock;
    char (*details)[STM__DETAIL_SIZE];
} tseg_ctx;

/* The group's centroid at frame t (3 doubles). */
static void centroid(const stm__frames_view *view, const uint32_t *list, uint32_t n,
                     uint32_t t, double *c)
{
    const float *f = view->frames + (size_t)t * view->stride;
    double s[3] = {0, 0, 0};
    uint32_t i;
    for (i = 0; i < n; i++) {
        const float *p = f + 3 * (size_t)list[i];
        s[0] += p[0];
        s[1] += p[1];
        s[2] += p[2];
    }
    c[0] = s[0] / n;
    c[1] = s[1] / n;
    c[2] = s[2] / n;
}

/* Inner product of the group's rows at frames t1 and t2, each centred by its frame's
 * centroid, read straight from the frames (no copy of the rows is kept, so the memory
 * of a group's task is O(tau_init^2) whatever its size). */
static double centred_dot(const stm__frames_view *view, const uint32_t *list, uint32_t n,
                          uint32_t t1, const double *c1, uint32_t t2, const double *c2)
{
    const float *f1 = view->frames + (size_t)t1 * view->stride;
    const float *f2 = view->frames + (size_t)t2 * view->stride;
    double acc = 0.0;
    uint32_t i;
    for (i = 0; i < n; i++) {
        const float *p = f1 + 3 * (size_t)list[i], *q = f2 + 3 * (size_t)list[i];
        acc += ((double)p[0] - c1[0]) * ((double)q[0] - c2[0]) +
               ((double)p[1] - c1[1]) * ((double)q[1] - c2[1]) +
               ((double)p[2] - c1[2]) * ((double)q[2] - c2[2]);
    }
    return acc;
}

/* The earliest change found so far, and recording a new one. */
static uint32_t get_limit(tseg_ctx *ctx)
{
    uint32_t l;
    if (ctx->sequential)
        return ctx->limit;
    pthread_mutex_lock(&ctx->lock);
    l = ctx->limit;
    pthread_mutex_unlock(&ctx->lock);
    return l;
}

static void lower_limit(tseg_ctx *ctx, uint32_t e)
{
    if (!ctx->sequential)
        pthread_mutex_lock(&ctx->lock);
    if (e < ctx->limit)
        ctx->limit = e;
    if (!ctx->sequential)
        pthread_mutex_unlock(&ctx->lock);
}

static stm_status tseg_group(void *vctx, uint32_t g)
{
    tseg_ctx *ctx = (tseg_ctx *)vctx;
    const stm__frames_view *view = ctx->view;
    const uint32_t *list = ctx->members[g];
    uint32_t n = ctx->num_members[g], L = ctx->window, tau = view->tau, e, i, j, k0, k;
    double *cen = (double *)stm__alloc_array(ctx->mem, (size_t)L * 3, sizeof(double));
    uint32_t *frame_of = (uint32_t *)stm__alloc_array(ctx->mem, L, sizeof(uint32_t));
    double *P = (double *)stm__alloc_array(ctx->mem, (size_t)L * L, sizeof(double));
    double *work = (double *)stm__alloc_array(ctx->mem, (size_t)L * L, sizeof(double));
    char *detail = ctx->details[g];
    stm_status st = STM_OK;

    ctx->end[g] = tau;
    if (!cen || !frame_of || !P || !work) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                       "out of memory (temporal segmentation)");
        goto done;
    }
    if (n == 0)
        goto done;
    /* The initial window [0, L); ring slot i holds frame frame_of[i]. */
    for (i = 0; i < L; i++) {
        frame_of[i] = i;
        centroid(view, list, n, i, cen + 3 * i);
        for (j = 0; j <= i; j++)
            P[(size_t)i * L + j] = P[(size_t)j * L + i] =
                centred_dot(view, list, n, i, cen + 3 * i, j, cen + 3 * j);
    }
    memcpy(work, P, (size_t)L * L * sizeof(double));
    st = stm__gram_components(ctx->mem, work, L, ctx->omega, &k0, detail);
    /* Slide: the window ending at e replaces frame e - L (ring slot e % L). */
    for (e = L; st == STM_OK && e < get_limit(ctx); e++) {
        uint32_t slot = e % L;
        frame_of[slot] = e;
        centroid(view, list, n, e, cen + 3 * slot);
        for (j = 0; j < L; j++)
            P[(size_t)slot * L + j] = P[(size_t)j * L + slot] =
                centred_dot(view, list, n, e, cen + 3 * slot, frame_of[j], cen + 3 * j);
        memcpy(work, P, (size_t)L * L * sizeof(double));
        st = stm__gram_components(ctx->mem, work, L, ctx->omega, &k, detail);
        if (st == STM_OK && k != k0) {
            ctx->end[g] = e;
            lower_limit(ctx, e);
            break;
        }
    }
done:
    stm__free(ctx->mem, cen);
    stm__free(ctx->mem, frame_of);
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
    if (!ctx.sequential && pthread_mutex_init(&ctx.lock, NULL) != 0)
        ctx.sequential = 1;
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
    if (!ctx.sequential)
        pthread_mutex_destroy(&ctx.lock);
    stm__free(mem, ctx.end);
    stm__free(mem, ctx.details);
    return st;
}
