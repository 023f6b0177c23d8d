/*
 * segment_adaptive.c - Section 4.5, "Sequential Processing" (Fig. 1-2): the paper's
 * spatio-temporal segmentation as a segmenter of the streaming encoder.  Each call
 * plans the segment at the front of the buffer:
 *
 *   step 1  initial temporal cut over the first gamma_init frames (temporal_cut.c);
 *   step 2  no distinct behaviour: the gamma_init frames go to the coder whole, as one
 *           group (case I);
 *   step 3  otherwise the vertices are clustered over the |tau_init| frames of the cut
 *           (vertex_clustering.c) and the clusters grouped (cluster_grouping.c);
 *   step 4  temporal segmentation of the groups within gamma_max frames
 *           (temporal_segmentation.c);
 *   step 5  a boundary before gamma_max: the groups of the segment go to the coder,
 *           each fitted on itself plus its eta-ring (eta_ring.c), and the next segment
 *           starts again from step 1 (case II);
 *   step 6  no boundary within gamma_max: the segment is coded (case III) and the next
 *           one reuses the grouping and window and starts from step 4 (case IV, again
 *           and again while no boundary is found).
 *
 * Choices (docs/segmentation.md):
 *  - The encoder buffers max(gamma_init, gamma_max) frames, not gamma_init +
 *    gamma_max: the cut looks at the first gamma_init frames of the block and the
 *    temporal segmentation, whose windows end within gamma_max (see
 *    temporal_segmentation.c), at the first gamma_max.
 *  - |tau_init| is clamped to gamma_max (a window cannot be longer than a segment).
 *  - At the end of the sequence a block shorter than gamma_init (or than w + 4 frames,
 *    too short to split) is planned with what there is: a cut on the frames left, or
 *    case I when they are too few; a temporal segmentation that meets the last frame
 *    without a change is case III (case IV when it reused a grouping).
 *  - A grouping that comes out with one group is coded as one group without labels.
 */
#include "paper/adaptive.h"
#include "groups.h"
#include "segmenter.h"

typedef struct adaptive_segmenter {
    stm__segmenter base;
    const stm__graph *graph;
    uint32_t num_vertices;
    uint32_t w, gamma_init, gamma_max, max_groups, eta, threads;
    double omega, rho, lambda;

    /* The current grouping (num_groups > 0 once one is made); reuse: the next segment
     * keeps it (case IV). */
    int reuse;
    uint32_t window;          /* |tau_init| of the cut that made the grouping */
    uint32_t num_groups;
    uint32_t *labels;         /* V */
    uint32_t *cluster;        /* V, scratch */
    uint32_t *own_storage;    /* V: vertices sorted by group */
    uint32_t *own_start;      /* G + 1: group g is own_storage[own_start[g] ..] */
    uint32_t **own;           /* per group, into own_storage */
    uint32_t *num_own;
    uint32_t **fit;           /* per group, allocated by stm__eta_rings */
    uint32_t *num_fit;
    uint32_t groups_capacity;

    stm__cut_result last_cut;
    stm__grouping_stats last_grouping;
} adaptive_segmenter;

static uint32_t adaptive_max_buffered(const stm__segmenter *s)
{
    const adaptive_segmenter *a = (const adaptive_segmenter *)s;
    return a->gamma_init > a->gamma_max ? a->gamma_init : a->gamma_max;
}

static void drop_grouping(adaptive_segmenter *a)
{
    if (a->fit)
        stm__eta_rings_free(a->base.mem, a->fit, a->num_groups);
    a->reuse = 0;
    a->num_groups = 0;
}

/* Steps 3 and the lists of step 5: cluster, group, and build own and fit lists. */
static stm_status make_grouping(adaptive_segmenter *a, const stm__frames_view *cut_view,
                                char *detail)
{
    const stm__mem *mem = a->base.mem;
    uint32_t V = a->num_vertices, num_clusters = 0, G = 0, g;
    stm_status st;
    drop_grouping(a);
    st = stm__vertex_clustering(mem, cut_view, a->graph, a->rho, a->cluster, &num_clusters,
                                detail);
    if (st == STM_OK)
        st = stm__cluster_grouping(mem, cut_view, a->cluster, num_clusters, a->max_groups,
                                   a->omega, a->labels, &G, &a->last_grouping, detail);
    if (st != STM_OK)
        return st;
    if (G > a->groups_capacity) {
        /* max_groups bounds G; the arrays are allocated for it at creation. */
        return stm__fail(detail, STM_ERROR_NUMERIC, "internal error: %u groups", G);
    }
    /* Own lists: the vertices of each group, sorted. */
    stm__group_lists(V, G, a->labels, NULL, a->own_start, a->own_storage);
    for (g = 0; g < G; g++) {
        a->own[g] = a->own_storage + a->own_start[g];
        a->num_own[g] = a->own_start[g + 1] - a->own_start[g];
    }
    a->num_groups = G;
    if (G > 1) {
        st = stm__eta_rings(mem, a->graph, a->labels, G, a->eta, a->fit, a->num_fit);
        if (st != STM_OK) {
            a->num_groups = 0;
            return stm__fail(detail, st, "out of memory (eta-rings)");
        }
    }
    return STM_OK;
}

static stm_status adaptive_plan(stm__segmenter *s, const stm__frames_view *buffered,
                                int final, stm__segment_plan *plan, char *detail)
{
    adaptive_segmenter *a = (adaptive_segmenter *)s;
    stm__frames_view view = *buffered;
    uint32_t cap = adaptive_max_buffered(s), tau = 0;
    int changed = 0;
    stm_status st;

    memset(plan, 0, sizeof(*plan));
    plan->num_groups = 1;
    if (buffered->tau == 0 || (buffered->tau < cap && !final))
        return STM_OK; /* more frames needed */

    if (!a->reuse) {
        /* Step 1: the initial temporal cut over the first gamma_init frames. */
        view.tau = buffered->tau < a->gamma_init ? buffered->tau : a->gamma_init;
        st = stm__temporal_cut(s->mem, &view, a->w, a->lambda, &a->last_cut, detail);
        if (st != STM_OK)
            return st;
        if (!a->last_cut.distinct) {
            /* Step 2, case I: the block goes to the coder whole. */
            drop_grouping(a);
            plan->num_frames = view.tau;
            plan->seg_case = 1;
            return STM_OK;
        }
        /* Step 3: vertex clustering over the frames of the cut. */
        a->window = a->last_cut.tau_init < a->gamma_max ? a->last_cut.tau_init : a->gamma_max;
        view.tau = a->window;
        st = make_grouping(a, &view, detail);
        if (st != STM_OK)
            return st;
    }
    /* Step 4: temporal segmentation within gamma_max frames. */
    view.tau = buffered->tau < a->gamma_max ? buffered->tau : a->gamma_max;
    st = stm__temporal_segmentation(s->mem, &view, a->num_groups,
                                    (const uint32_t *const *)a->own, a->num_own, a->window,
                                    a->omega, a->threads, &tau, &changed, detail);
    if (st != STM_OK)
        return st;
    plan->num_frames = tau;
    plan->seg_case = a->reuse ? 4 : (changed ? 2 : 3);
    plan->num_groups = a->num_groups;
    if (a->num_groups > 1) {
        plan->labels = a->labels;
        plan->own = (const uint32_t *const *)a->own;
        plan->num_own = a->num_own;
        plan->fit = (const uint32_t *const *)a->fit;
        plan->num_fit = a->num_fit;
    }
    /* Steps 5-6: a boundary means a fresh segmentation next; none, case IV next. */
    a->reuse = !changed;
    return STM_OK;
}

static void adaptive_destroy(stm__segmenter *s)
{
    adaptive_segmenter *a = (adaptive_segmenter *)s;
    const stm__mem *mem;
    if (!s)
        return;
    mem = s->mem;
    drop_grouping(a);
    stm__free(mem, a->labels);
    stm__free(mem, a->cluster);
    stm__free(mem, a->own_storage);
    stm__free(mem, a->own_start);
    stm__free(mem, a->own);
    stm__free(mem, a->num_own);
    stm__free(mem, a->fit);
    stm__free(mem, a->num_fit);
    stm__free(mem, a);
}

static const stm__segmenter_ops adaptive_ops = {adaptive_max_buffered, adaptive_plan,
                                                adaptive_destroy};

stm_status stm__segmenter_adaptive_create(const stm__mem *mem, const stm__params *params,
                                          const stm__graph *graph, stm__segmenter **out)
{
    adaptive_segmenter *a = (adaptive_segmenter *)stm__alloc(mem, sizeof(*a));
    uint32_t V = graph->num_vertices, G;
    *out = NULL;
    if (!a)
        return STM_ERROR_OUT_OF_MEMORY;
    memset(a, 0, sizeof(*a));
    a->base.ops = &adaptive_ops;
    a->base.mem = mem;
    a->graph = graph;
    a->num_vertices = V;
    a->w = stm__param_u32(params, STM_PARAM_W);
    a->gamma_init = stm__param_u32(params, STM_PARAM_GAMMA_INIT);
    a->gamma_max = stm__param_u32(params, STM_PARAM_GAMMA_MAX);
    a->max_groups = stm__param_u32(params, STM_PARAM_GROUPS);
    a->eta = stm__param_u32(params, STM_PARAM_ETA);
    a->threads = stm__param_u32(params, STM_PARAM_THREADS);
    a->omega = stm__param_get(params, STM_PARAM_OMEGA);
    a->rho = stm__param_get(params, STM_PARAM_RHO);
    a->lambda = stm__param_get(params, STM_PARAM_LAMBDA);
    G = a->max_groups;
    a->groups_capacity = G;
    a->labels = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    a->cluster = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    a->own_storage = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    a->own_start = (uint32_t *)stm__alloc_array(mem, (size_t)G + 1, sizeof(uint32_t));
    a->own = (uint32_t **)stm__calloc_array(mem, G, sizeof(uint32_t *));
    a->num_own = (uint32_t *)stm__calloc_array(mem, G, sizeof(uint32_t));
    a->fit = (uint32_t **)stm__calloc_array(mem, G, sizeof(uint32_t *));
    a->num_fit = (uint32_t *)stm__calloc_array(mem, G, sizeof(uint32_t));
    if (!a->labels || !a->cluster || !a->own_storage || !a->own_start || !a->own ||
        !a->num_own || !a->fit || !a->num_fit) {
        adaptive_destroy(&a->base);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    *out = &a->base;
    return STM_OK;
}
