/*
 * traj_codec.c - payload codec 3, the trajectory codec, behind the codec interface
 * (codec.h): the encoder's policy (which vertex groups to try, how each rate control
 * is searched) and the decoder's segment cache.  The parts it calls are in traj.h.
 */
#include "codec.h"
#include "groups.h"
#include "parallel.h"
#include "coding/zlib_codec.h"
#include "traj/traj.h"
#include "traj/traj_encode.h"

#include <math.h>

/* The most vertex groups the codec tries in long blocks (docs/codec.md), and the KG
 * target (percent) with which the groupings of the STED and error-bounded searches
 * are compared. */
#define TRAJ_MAX_GROUPS 16
#define PROXY_KG 0.1
/* The visual default's chosen grouping searches in the temporal subspace of the rank
 * the one-group encoding would keep at a step this much finer than its KG target's
 * (samba: the step that meets its STED is 4-5 times finer than KG 0.5 %'s). */
#define VISUAL_RANK_FINER 4.0
/* Where the proxy decides, the runner-up of the trials also runs the real search when
 * its proxy size is within this fraction of the winner's: the proxy ranks near-ties
 * poorly.  Measured on the shared sets (visual default, STED 0.01 and 1e-3 of the
 * diagonal, each with and without reordering): the runner-up won at 0.13 % (bone at
 * STED 0.01: one group 10 % smaller than two at the target), 0.79 % (horse-gallop
 * reordered at the visual default, 16 groups against 8: 7 %) and 1.56 % (vellum-cloth
 * reordered, one group against two: 3 %); it lost at 0.13-1.41 % (bone, chicken: cheap
 * searches) and 1.8-1.9 % (cow at STED 0.01, whose second search of 16 groups doubles
 * the encode); beyond, never tried, 3.0-17 %. */
#define RUNNER_UP_MARGIN 0.017

/* ==== encoder ==== */

typedef struct traj_encoder {
    stm__payload_encoder base;
    stm__tri_mesh tri;              /* the triangles of the spatial prediction */
    uint32_t *labels;               /* the chosen grouping of a long block */
    uint32_t *trial_labels;
    uint32_t *second_labels;        /* the runner-up grouping of the trials */
    double keep_factor;             /* STM_PARAM_EXPERIMENTAL_KEEP_FACTOR (0: auto) */
    double basis_factor;            /* STM_PARAM_EXPERIMENTAL_BASIS_STEP_FACTOR (0: auto) */
    uint32_t max_groups;            /* STM_PARAM_EXPERIMENTAL_MAX_GROUPS */
    stm__buf payload, trial;
    stm__group_desc *desc;
    uint32_t desc_capacity;
} traj_encoder;

/* Room for G group descriptions. */
static stm_status reserve_desc(traj_encoder *enc, uint32_t G, char *detail)
{
    const stm__mem *mem = enc->base.env->mem;
    stm__group_desc *grown;
    if (G <= enc->desc_capacity)
        return STM_OK;
    grown = (stm__group_desc *)stm__alloc_array(mem, G, sizeof(stm__group_desc));
    if (!grown)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (segment)");
    stm__free(mem, enc->desc);
    enc->desc = grown;
    enc->desc_capacity = G;
    return STM_OK;
}

/* One encoding of the view with G groups given by labels (NULL: one group) into out;
 * *cost is its size with the zlib labels the SEGM chunk will carry. */
static stm_status trial(traj_encoder *enc, const stm__frames_view *view,
                        const stm__traj_settings *set, uint32_t G, const uint32_t *labels,
                        stm__buf *out, uint32_t *k, size_t *cost, char *detail)
{
    const stm__encoder_env *env = enc->base.env;
    const stm__mem *mem = env->mem;
    const uint32_t *one_list[1], **own = one_list;
    uint32_t one_count[1], *num_own = one_count, *lists = NULL, *start = NULL, v, g;
    stm_status st;
    one_list[0] = env->all_vertices;
    one_count[0] = env->num_vertices;
    *cost = 0;
    if (G > 1) {
        /* Group lists in increasing vertex order, and the size of the labels. */
        uint16_t *lab16 = (uint16_t *)stm__alloc_array(mem, env->num_vertices,
                                                       sizeof(uint16_t));
        stm__buf z;
        lists = (uint32_t *)stm__alloc_array(mem, env->num_vertices, sizeof(uint32_t));
        start = (uint32_t *)stm__alloc_array(mem, (size_t)G + 1, sizeof(uint32_t));
        own = (const uint32_t **)stm__alloc_array(mem, G, sizeof(uint32_t *));
        num_own = (uint32_t *)stm__alloc_array(mem, G, sizeof(uint32_t));
        if (!lab16 || !lists || !start || !own || !num_own) {
            stm__free(mem, lab16);
            st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (groups)");
            goto done;
        }
        stm__group_lists(env->num_vertices, G, labels, NULL, start, lists);
        for (g = 0; g < G; g++) {
            own[g] = lists + start[g];
            num_own[g] = start[g + 1] - start[g];
        }
        for (v = 0; v < env->num_vertices; v++)
            lab16[v] = (uint16_t)labels[v];
        stm__buf_init(&z, mem);
        st = stm__deflate_all(mem, &z, (const uint8_t *)lab16, (size_t)env->num_vertices * 2,
                              (int)stm__param_u32(env->params, STM_PARAM_ZLIB_LEVEL));
        *cost = z.size;
        stm__buf_free(&z);
        stm__free(mem, lab16);
        if (st != STM_OK) {
            stm__fail(detail, st, "out of memory (labels)");
            goto done;
        }
    }
    out->size = 0;
    st = stm__traj_encode_segment(mem, view, env->graph, &enc->tri, G, own, num_own, set,
                                  env->threads, out, k, detail);
    *cost += out->size;
done:
    if (G > 1) {
        stm__free(mem, lists);
        stm__free(mem, start);
        stm__free(mem, (void *)own);
        stm__free(mem, num_own);
    }
    return st;
}

static void swap_bufs(stm__buf *a, stm__buf *b)
{
    stm__buf tmp = *a;
    *a = *b;
    *b = tmp;
}

/* A plan with groups (the adaptive mode) is coded as planned. */
static stm_status encode_planned(traj_encoder *enc, const stm__segment_plan *plan,
                                 const stm__frames_view *view, const stm__traj_settings *set,
                                 stm__encoded_segment *out, char *detail)
{
    const stm__encoder_env *env = enc->base.env;
    uint32_t G = plan->num_groups, g;
    uint32_t *kk = (uint32_t *)stm__calloc_array(env->mem, G, sizeof(uint32_t));
    stm_status st;
    if (!kk)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (segment)");
    enc->payload.size = 0;
    st = stm__traj_encode_segment(env->mem, view, env->graph, &enc->tri, G, plan->own,
                                  plan->num_own, set, env->threads, &enc->payload, kk,
                                  detail);
    for (g = 0; g < G && st == STM_OK; g++) {
        enc->desc[g].num_vertices = plan->num_own[g];
        enc->desc[g].components = kk[g];
    }
    stm__free(env->mem, kk);
    out->num_groups = G;
    out->labels = plan->labels;
    return st;
}

/* The second best of the trials (try_groupings): its group count (0: none), its
 * labels in enc->second_labels when G > 1, its trial size. */
typedef struct runner_up {
    uint32_t G;
    size_t cost;
} runner_up;

/* The k-means groupings of a long block: 4 groups, then 8 and 16 while each wins over
 * the best so far, else 2.  (Measured in docs/codec.md: the best count was 1 to 16.)
 * On return enc->payload and enc->labels hold the best encoding of those tried with
 * trial_set, starting from the one-group result already in enc->payload. */
static stm_status try_groupings(traj_encoder *enc, const stm__frames_view *view,
                                const stm__traj_settings *trial_set, uint32_t *best_G,
                                uint32_t *best_k, size_t *best_cost, runner_up *second,
                                char *detail)
{
    const stm__encoder_env *env = enc->base.env;
    uint32_t want = 4, trial_G, k[TRAJ_MAX_GROUPS];
    size_t cost;
    int grew = 0;
    stm_status st = STM_OK;
    while (want >= 2 && want <= enc->max_groups) {
        st = stm__traj_kmeans(env->mem, view, want, enc->trial_labels, &trial_G);
        if (st != STM_OK)
            return stm__fail(detail, st, "out of memory (k-means)");
        if (trial_G > 1) {
            st = trial(enc, view, trial_set, trial_G, enc->trial_labels, &enc->trial, k,
                       &cost, detail);
            if (st != STM_OK)
                return st;
        } else {
            cost = SIZE_MAX;
        }
        if (cost < *best_cost) {
            /* The winner so far becomes the runner-up. */
            second->G = *best_G;
            second->cost = *best_cost;
            if (*best_G > 1)
                memcpy(enc->second_labels, enc->labels,
                       env->num_vertices * sizeof(uint32_t));
            swap_bufs(&enc->payload, &enc->trial);
            *best_cost = cost;
            *best_G = trial_G;
            memcpy(best_k, k, trial_G * sizeof(uint32_t));
            memcpy(enc->labels, enc->trial_labels, env->num_vertices * sizeof(uint32_t));
            if (want == 2)
                break;
            grew = 1;
            want *= 2;
        } else {
            if (cost < second->cost) {
                second->G = trial_G;
                second->cost = cost;
                memcpy(enc->second_labels, enc->trial_labels,
                       env->num_vertices * sizeof(uint32_t));
            }
            if (grew || want == 2)
                break;
            want = 2;
        }
    }
    return st;
}

/* The real search (set) on G groups given by labels (ignored for one group) into
 * enc->payload when it is smaller than *best_cost, updating *best_cost and best_k and
 * setting *won (if not NULL).  Groupings search in the one-group encoding's temporal
 * subspace (basis, rank); one group runs the full PCA.  For STED also with fewer
 * components at finer steps (keep factors 64 and 1024: the white noise of the
 * coefficients is what STED punishes; vellum-cloth at STED 0.01: 1.61 bpvf with 4,
 * 0.87 with 1024); the smallest result is kept. */
static stm_status real_search(traj_encoder *enc, const stm__frames_view *view,
                              stm__traj_settings *set, uint32_t G, const uint32_t *labels,
                              const double *basis, uint32_t rank, size_t *best_cost,
                              uint32_t *best_k, int *won, char *detail)
{
    static const double keeps[] = {4, 64, 1024};
    unsigned n = set->target_sted > 0 && enc->keep_factor == 0 ? 3 : 1, i;
    uint32_t kk[TRAJ_MAX_GROUPS];
    size_t cost;
    stm_status st = STM_OK;
    set->prior = G > 1 ? basis : NULL;
    set->prior_rank = G > 1 ? rank : 0;
    for (i = 0; i < n && st == STM_OK; i++) {
        if (!set->probe) /* the visual default keeps its own */
            set->keep_factor = enc->keep_factor > 0 ? enc->keep_factor : keeps[i];
        st = trial(enc, view, set, G, G > 1 ? labels : NULL, &enc->trial, kk, &cost, detail);
        if (st == STM_OK && cost < *best_cost) {
            swap_bufs(&enc->payload, &enc->trial);
            *best_cost = cost;
            memcpy(best_k, kk, G * sizeof(uint32_t));
            if (won)
                *won = 1;
        }
    }
    return st;
}

/* A one-group plan of the long-block mode: one group first; then k-means groupings,
 * keeping the smallest result.  The STED and error-bounded searches are slow, so the
 * grouping is chosen with a KG target of PROXY_KG instead, and only the chosen
 * grouping runs the real search, with the runner-up when the proxy leaves them within
 * RUNNER_UP_MARGIN. */
static stm_status encode_grouped(traj_encoder *enc, const stm__frames_view *view,
                                 stm__traj_settings set, stm__encoded_segment *out,
                                 char *detail)
{
    const stm__encoder_env *env = enc->base.env;
    const stm__mem *mem = env->mem;
    uint32_t g, best_k[TRAJ_MAX_GROUPS], best_G = 1;
    stm__traj_settings trial_set = set;
    size_t best_cost;
    double *basis = NULL;
    uint32_t rank = 0, coarse_rank = 0;
    stm__traj_group_fit one;
    runner_up second = {0, SIZE_MAX};
    int grouping, proxy;
    stm_status st;
    grouping = stm__param_u32(env->params, STM_PARAM_MODE) == STM_MODE_LONG &&
               env->num_vertices >= 256 && enc->max_groups > 1;
    proxy = grouping && (set.target_sted > 0 || set.max_error > 0 || set.probe);
    if (proxy && !set.probe) {
        trial_set.target_sted = 0;
        trial_set.max_error = 0;
        trial_set.step = 0;
        trial_set.target_kg = PROXY_KG;
    }
    /* The visual default's groupings are compared at its KG target, without the
     * estimate; the chosen one then searches the step with it. */
    trial_set.probe = NULL;
    /* ... and with the KG targets' basis step factor (1, traj_encode.h): at c = 3 a KG
     * target's sizes of one group and of a grouping came within rounding of each
     * other on bone, and which won changed with a translation of the input. */
    if (proxy && enc->basis_factor == 0)
        trial_set.basis_factor = 1.0;
    /* The one-group encoding also gives the temporal subspace in which the groupings'
     * PCAs are then computed (cheaply). */
    trial_set.export_basis = &basis;
    trial_set.export_rank = &rank;
    memset(&one, 0, sizeof(one));
    if (set.probe) {
        /* The one-group PCA serves the search again when no grouping wins. */
        trial_set.one_fit = &one;
        set.one_fit = &one;
        /* The visual default's step is finer than its KG target's: the chosen
         * grouping's search gets a temporal subspace large enough for it, the trials
         * the one of the KG target (its first columns). */
        trial_set.export_finer = VISUAL_RANK_FINER;
        trial_set.export_rank_coarse = &coarse_rank;
    }
    st = trial(enc, view, grouping ? &trial_set : &set, 1, NULL, &enc->payload, best_k,
               &best_cost, detail);
    trial_set.export_basis = NULL;
    trial_set.export_rank = NULL;
    trial_set.export_finer = 0;
    trial_set.export_rank_coarse = NULL;
    if (!set.probe || coarse_rank == 0 || coarse_rank > rank)
        coarse_rank = rank;
    trial_set.prior = basis;
    trial_set.prior_rank = coarse_rank;
    if (st == STM_OK && grouping && rank > 0)
        st = try_groupings(enc, view, &trial_set, &best_G, best_k, &best_cost, &second,
                           detail);
    if (st == STM_OK && grouping && rank > 0 && proxy) {
        /* The real search on the chosen grouping, then on the runner-up when the proxy
         * could not tell them apart. */
        const double proxy_cost = (double)best_cost;
        best_cost = SIZE_MAX;
        st = real_search(enc, view, &set, best_G, enc->labels, basis, rank, &best_cost, best_k,
                         NULL, detail);
        if (st == STM_OK && second.G > 0 &&
            (double)second.cost <= proxy_cost * (1.0 + RUNNER_UP_MARGIN)) {
            int won = 0;
            st = real_search(enc, view, &set, second.G, enc->second_labels, basis, rank,
                             &best_cost, best_k, &won, detail);
            if (st == STM_OK && won) {
                best_G = second.G;
                if (best_G > 1)
                    memcpy(enc->labels, enc->second_labels,
                           env->num_vertices * sizeof(uint32_t));
            }
        }
    }
    stm__free(mem, basis);
    stm__traj_fit_free(mem, &one);
    if (st != STM_OK)
        return st;
    out->num_groups = best_G;
    out->labels = best_G > 1 ? enc->labels : NULL;
    for (g = 0; g < best_G; g++) {
        enc->desc[g].num_vertices = 0;
        enc->desc[g].components = best_k[g];
    }
    if (best_G == 1)
        enc->desc[0].num_vertices = env->num_vertices;
    else
        for (g = 0; g < env->num_vertices; g++)
            enc->desc[enc->labels[g]].num_vertices++;
    return STM_OK;
}

static stm_status traj_encode_segment(stm__payload_encoder *e, const stm__segment_plan *plan,
                                      const stm__frames_view *view, stm__encoded_segment *out,
                                      char *detail)
{
    traj_encoder *enc = (traj_encoder *)e;
    const stm__encoder_env *env = e->env;
    stm__traj_settings set;
    stm_status st;
    if (e->bound > 0 && !(e->bound - e->bound_margin > 0))
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                         "the error bound %g leaves nothing once the float32 rounding of the "
                         "coordinates (%g) is taken from it", e->bound, e->bound_margin);
    st = reserve_desc(enc, plan->num_groups > TRAJ_MAX_GROUPS ? plan->num_groups
                                                              : TRAJ_MAX_GROUPS, detail);
    if (st != STM_OK)
        return st;
    memset(&set, 0, sizeof(set));
    set.step = stm__param_get(env->params, STM_PARAM_STEP);
    set.target_kg = e->target_kg > 0 ? e->target_kg
                                     : stm__param_get(env->params, STM_PARAM_TARGET_KG);
    set.target_sted = e->target_sted > 0 ? e->target_sted
                                         : stm__param_get(env->params, STM_PARAM_TARGET_STED);
    set.max_error = e->bound > 0 ? e->bound - e->bound_margin : 0;
    set.keep_factor = enc->keep_factor > 0 ? enc->keep_factor : e->keep_factor;
    set.cells = env->cells;
    if (set.step == 0 && set.target_sted == 0 && set.max_error == 0 && e->probe) {
        set.probe = e->probe;
        set.probe_ctx = e->probe_ctx;
        set.probe_stride = e->probe_stride > 0 ? e->probe_stride : 1;
    }
    /* The basis step factor (traj_encode.h): coarser bases where STED decides, in
     * every attempt (a retry of the visual default may search a KG target alone). */
    set.basis_factor = enc->basis_factor > 0 ? enc->basis_factor
                       : e->sted_decides && set.step == 0 && set.max_error == 0
                           ? STM__TRAJ_BASIS_FACTOR_STED
                           : 1.0;
    if (plan->num_groups > 1)
        st = encode_planned(enc, plan, view, &set, out, detail);
    else
        st = encode_grouped(enc, view, set, out, detail);
    if (st != STM_OK)
        return st;
    out->payload = enc->payload.data;
    out->payload_size = enc->payload.size;
    out->payload_raw_size = enc->payload.size; /* stored as is, not deflated */
    out->groups = enc->desc;
    out->quant_bits = 0;
    return STM_OK;
}

static void traj_encoder_free(stm__payload_encoder *e)
{
    traj_encoder *enc = (traj_encoder *)e;
    const stm__mem *mem;
    if (!enc)
        return;
    mem = e->env->mem;
    stm__tri_mesh_free(mem, &enc->tri);
    stm__free(mem, enc->labels);
    stm__free(mem, enc->trial_labels);
    stm__free(mem, enc->second_labels);
    stm__buf_free(&enc->payload);
    stm__buf_free(&enc->trial);
    stm__free(mem, enc->desc);
    stm__free(mem, enc);
}

static stm_status traj_encoder_create(const stm__codec_ops *ops, const stm__encoder_env *env,
                                      stm__payload_encoder **out, char *detail)
{
    const stm__mem *mem = env->mem;
    traj_encoder *enc = (traj_encoder *)stm__alloc(mem, sizeof(*enc));
    stm_status st;
    *out = NULL;
    if (!enc)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec)");
    memset(enc, 0, sizeof(*enc));
    enc->base.ops = ops;
    enc->base.env = env;
    stm__buf_init(&enc->payload, mem);
    stm__buf_init(&enc->trial, mem);
    st = stm__tri_mesh_build(mem, env->cells, env->num_vertices, &enc->tri);
    enc->labels = (uint32_t *)stm__alloc_array(mem, env->num_vertices, sizeof(uint32_t));
    enc->trial_labels = (uint32_t *)stm__alloc_array(mem, env->num_vertices, sizeof(uint32_t));
    enc->second_labels = (uint32_t *)stm__alloc_array(mem, env->num_vertices, sizeof(uint32_t));
    if (st == STM_OK && (!enc->labels || !enc->trial_labels || !enc->second_labels))
        st = STM_ERROR_OUT_OF_MEMORY;
    if (st != STM_OK) {
        traj_encoder_free(&enc->base);
        return stm__fail(detail, st, "out of memory (triangles)");
    }
    enc->keep_factor = stm__param_get(env->params, STM_PARAM_EXPERIMENTAL_KEEP_FACTOR);
    enc->basis_factor = stm__param_get(env->params, STM_PARAM_EXPERIMENTAL_BASIS_STEP_FACTOR);
    enc->max_groups = stm__param_u32(env->params, STM_PARAM_EXPERIMENTAL_MAX_GROUPS);
    *out = &enc->base;
    return STM_OK;
}

/* ==== decoder ==== */

typedef struct traj_decoder {
    stm__payload_decoder base;
    /* The kept segment: its groups, the vertices of each, the correction block and
     * its decoded chunk. */
    uint32_t num_groups;             /* 0 when none is kept */
    uint32_t tau;
    stm__traj_group *groups;
    stm__group_scatter scatter;      /* with more than one group */
    stm__traj_corr_index corr;
    stm__buf corr_bytes;             /* the correction block, owned */
    stm__traj_corr_chunk corr_chunk; /* the decoded chunk's nonzero corrections */
    int64_t corr_cached;             /* chunk in corr_chunk, -1 if none */
    /* The mesh structures of the prediction, built on first use; the traversal of
     * every vertex (one-group segments) is kept across segments. */
    int mesh_ready;
    stm__graph graph;
    stm__tri_mesh tri;
    stm__traversal trav_all;
    int trav_all_ready;
    /* Traversal workspaces (traj.h), one per thread that decodes groups, made on first
     * use and kept: a segment's groups then cost their own size, not G meshes. */
    stm__traversal_ws *ws;
    uint32_t num_ws;
} traj_decoder;

static void traj_drop(traj_decoder *d)
{
    const stm__mem *mem = d->base.env->mem;
    uint32_t g;
    if (d->groups)
        for (g = 0; g < d->num_groups; g++)
            stm__traj_group_free(mem, &d->groups[g]);
    stm__free(mem, d->groups);
    stm__group_scatter_free(mem, &d->scatter);
    d->groups = NULL;
    d->num_groups = 0;
    stm__traj_corr_index_free(mem, &d->corr);
    d->corr_cached = -1;
}

/* The mesh structures of the prediction, built on first use. */
static stm_status ensure_mesh(traj_decoder *d)
{
    const stm__decoder_env *env = d->base.env;
    const stm__mem *mem = env->mem;
    stm_status st;
    if (!d->mesh_ready) {
        st = stm__graph_build(mem, &d->graph, env->num_vertices, env->cells->num_cells,
                              env->cells->types, env->cells->offsets, env->cells->points);
        if (st != STM_OK)
            return st;
        st = stm__tri_mesh_build(mem, env->cells, env->num_vertices, &d->tri);
        if (st != STM_OK) {
            stm__graph_free(mem, &d->graph);
            return st;
        }
        d->mesh_ready = 1;
    }
    return STM_OK;
}

/* The traversal of a group (verts NULL: every vertex, kept across segments), building
 * the mesh structures on first use.  With verts, only `own` is written (the mesh
 * structures must exist: ensure_mesh), so that groups may run on several threads. */
static stm_status traversal_of(traj_decoder *d, stm__traversal_ws *ws, const uint32_t *verts,
                               uint32_t n, stm__traversal *own, const stm__traversal **out)
{
    const stm__mem *mem = d->base.env->mem;
    stm_status st = ensure_mesh(d);
    if (st != STM_OK)
        return st;
    if (!verts) {
        if (!d->trav_all_ready) {
            uint32_t *all = (uint32_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(uint32_t));
            uint32_t v;
            if (!all)
                return STM_ERROR_OUT_OF_MEMORY;
            for (v = 0; v < n; v++)
                all[v] = v;
            st = stm__traversal_build(mem, &d->graph, &d->tri, all, n, &d->trav_all);
            stm__free(mem, all);
            if (st != STM_OK)
                return st;
            d->trav_all_ready = 1;
        }
        *out = &d->trav_all;
        return STM_OK;
    }
    st = stm__traversal_build_ws(mem, ws, &d->graph, &d->tri, verts, n, own);
    *out = own;
    return st;
}

/* At least `count` traversal workspaces (the mesh structures must exist). */
static stm_status ensure_workspaces(traj_decoder *d, uint32_t count)
{
    const stm__mem *mem = d->base.env->mem;
    stm__traversal_ws *grown;
    if (d->num_ws >= count)
        return STM_OK;
    grown = (stm__traversal_ws *)stm__calloc_array(mem, count, sizeof(*grown));
    if (!grown)
        return STM_ERROR_OUT_OF_MEMORY;
    if (d->num_ws)
        memcpy(grown, d->ws, d->num_ws * sizeof(*grown));
    stm__free(mem, d->ws);
    d->ws = grown;
    for (; d->num_ws < count; d->num_ws++) {
        stm_status st = stm__traversal_ws_init(mem, &d->ws[d->num_ws], d->base.env->num_vertices,
                                               d->tri.num_tris);
        if (st != STM_OK)
            return st;
    }
    return STM_OK;
}

/* Checks a segment's header against the codec's limits before anything is allocated
 * (docs/format.md). */
static stm_status check_segment(const traj_decoder *d, const stm__segment *seg, char *detail)
{
    uint32_t g;
    if (seg->quant_bits != 0 || seg->payload_raw_size != seg->payload_size)
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "segment %u: codec 3 payloads are stored, not deflated", seg->index);
    for (g = 0; g < seg->num_groups; g++) {
        uint32_t nv = seg->groups[g].num_vertices, k = seg->groups[g].components;
        if (k > nv || k > 3 * seg->num_frames)
            return stm__fail(detail, STM_ERROR_CORRUPT,
                             "segment %u: group %u has %u components for %u vertices and %u "
                             "frames", seg->index, g, k, nv, seg->num_frames);
    }
    /* The writer pads the payload so that its vertices are at most
     * STM__TRAJ_INTS_PER_BYTE per byte: more are not believed before the per-vertex
     * arrays are allocated. */
    if ((uint64_t)d->base.env->num_vertices >
        STM__TRAJ_INTS_PER_BYTE * (uint64_t)seg->payload_size + 4096)
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "segment %u: the payload is too short for %u vertices", seg->index,
                         d->base.env->num_vertices);
    return STM_OK;
}

/* Group g of the segment from the cursor (at the group's first byte) into
 * d->groups[g].  Writes only d->groups[g] once the mesh structures exist (G > 1), so
 * that groups may be decoded on several threads. */
static stm_status decode_group(traj_decoder *d, const stm__segment *seg, uint32_t g,
                               stm__traversal_ws *ws, stm__cursor *c, char *detail)
{
    const stm__mem *mem = d->base.env->mem;
    const uint32_t G = seg->num_groups, nv = seg->groups[g].num_vertices;
    stm__traversal own;
    const stm__traversal *trav;
    stm__traj_codes codes;
    stm_status st;
    memset(&own, 0, sizeof(own));
    st = traversal_of(d, ws, G > 1 ? d->scatter.vertices + d->scatter.start[g] : NULL, nv,
                      &own, &trav);
    if (st != STM_OK)
        return stm__fail(detail, st, "out of memory (traversal)");
    st = stm__traj_read_group(mem, c, nv, seg->num_frames, seg->groups[g].components, trav,
                              d->base.env->format_minor, &codes, detail);
    if (G > 1)
        stm__traversal_free(mem, &own);
    if (st != STM_OK)
        return st;
    st = stm__traj_codes_dequantize(mem, &codes, &d->groups[g]);
    stm__traj_codes_free(mem, &codes);
    if (st != STM_OK)
        stm__fail(detail, st, "out of memory (segment %u)", seg->index);
    return st;
}

/* 1 if the caller reads a vertex of group g (stm_decoder_set_vertex_subset). */
static int group_wanted(const traj_decoder *d, const stm__segment *seg, uint32_t g)
{
    const uint8_t *needed = d->base.env->needed;
    const uint32_t *verts;
    uint32_t i, n;
    if (!needed || seg->num_groups == 1)
        return 1; /* a subset is never empty */
    verts = d->scatter.vertices + d->scatter.start[g];
    n = d->scatter.start[g + 1] - d->scatter.start[g];
    for (i = 0; i < n; i++)
        if (needed[verts[i]])
            return 1;
    return 0;
}

/* Skips one group's bytes (docs/format.md, codec 3 payload: u32 k, f32 step, f32
 * mean step, u8[4] mean orders, f32[k] basis steps, u8[k] orders, u8[k] predictors,
 * u64 stream size, the stream); 0 if they are not all there.  Only finds where each
 * group starts: decode_group checks what the bytes say. */
static int skip_group(stm__cursor *c, uint32_t k)
{
    uint64_t size;
    if (!stm__take(c, 4 + 12 + 6 * (size_t)k))
        return 0;
    size = stm__take_u64(c);
    if (c->bad || size > c->left)
        return 0;
    stm__take(c, (size_t)size);
    return !c->bad;
}

/* The groups in order from the cursor, the unwanted ones skipped (their bytes are
 * still checked to be there; a group that cannot be skipped is decoded, which says
 * what is wrong with it). */
static stm_status decode_groups_serial(traj_decoder *d, const stm__segment *seg,
                                       const uint8_t *wanted, stm__cursor *c, char *detail)
{
    const uint32_t G = seg->num_groups;
    uint32_t g;
    stm_status st = STM_OK;
    for (g = 0; g < G && st == STM_OK; g++) {
        stm__traversal_ws *ws = NULL; /* one group: the cached traversal of all */
        if (!wanted[g]) {
            stm__cursor probe = *c;
            if (skip_group(&probe, seg->groups[g].components)) {
                *c = probe;
                continue;
            }
        }
        if (G > 1) {
            st = ensure_mesh(d);
            if (st == STM_OK)
                st = ensure_workspaces(d, 1);
            if (st != STM_OK) {
                stm__fail(detail, st, "out of memory (traversal)");
                break;
            }
            ws = &d->ws[0];
        }
        st = decode_group(d, seg, g, ws, c, detail);
    }
    return st;
}

typedef struct group_job {
    traj_decoder *d;
    const stm__segment *seg;
    uint32_t tasks;       /* task i decodes groups i, i + tasks, ... with workspace i */
    stm__cursor *at;      /* each group's bytes */
    const uint8_t *wanted; /* per group: 0 = left empty (stm_decoder_set_vertex_subset) */
    stm_status *status;   /* per group */
    char *details;        /* STM__DETAIL_SIZE per group */
} group_job;

static stm_status group_task(void *ctx, uint32_t i)
{
    group_job *job = (group_job *)ctx;
    uint32_t g;
    for (g = i; g < job->seg->num_groups; g += job->tasks) {
        stm__cursor c = job->at[g];
        if (!job->wanted[g])
            continue;
        char *detail = job->details + (size_t)g * STM__DETAIL_SIZE;
        stm_status st = decode_group(job->d, job->seg, g, &job->d->ws[i], &c, detail);
        if (st == STM_OK && c.left != 0) /* shorter than its own stream size said */
            st = stm__fail(detail, STM_ERROR_CORRUPT, "segment %u: group %u is inconsistent",
                           job->seg->index, g);
        job->status[g] = st;
        if (st != STM_OK)
            return st; /* the later groups of this task are not needed */
    }
    return STM_OK;
}

/* The groups of a segment on env->threads threads: each group is a range-coded stream
 * of its own, preceded by its byte count, so a scan of the headers finds where each
 * starts.  The first failing group (in group order) is reported; where the scan fails
 * the groups are decoded in order, which reports the damage as the serial decoder
 * does.  The groups are dealt to the tasks in a fixed pattern, so which workspace a
 * group uses never changes what it decodes to. */
static stm_status decode_groups_parallel(traj_decoder *d, const stm__segment *seg,
                                         const uint8_t *wanted, stm__cursor *c, char *detail)
{
    const stm__mem *mem = d->base.env->mem;
    const uint32_t G = seg->num_groups;
    stm__cursor scan = *c;
    group_job job;
    uint32_t g;
    stm_status st;
    job.tasks = d->base.env->threads < G ? d->base.env->threads : G;
    job.at = (stm__cursor *)stm__alloc_array(mem, G, sizeof(stm__cursor));
    job.status = (stm_status *)stm__calloc_array(mem, G, sizeof(stm_status));
    job.details = (char *)stm__calloc_array(mem, G, STM__DETAIL_SIZE);
    if (!job.at || !job.status || !job.details) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
        goto done;
    }
    for (g = 0; g < G; g++) {
        const uint8_t *start = scan.p;
        if (!skip_group(&scan, seg->groups[g].components))
            break;
        job.at[g].p = start;
        job.at[g].left = (size_t)(scan.p - start);
        job.at[g].bad = 0;
    }
    if (g < G || ensure_mesh(d) != STM_OK || ensure_workspaces(d, job.tasks) != STM_OK) {
        /* Damaged (or no memory for more workspaces): the serial path says what. */
        st = decode_groups_serial(d, seg, wanted, c, detail);
        goto done;
    }
    job.d = d;
    job.seg = seg;
    job.wanted = wanted;
    for (g = 0; g < G; g++)
        job.status[g] = STM_OK;
    st = stm__parallel_for(job.tasks, job.tasks, group_task, &job);
    for (g = 0; g < G && job.status[g] == STM_OK; g++)
        ;
    if (g < G) { /* the first failing group, whichever task met it first */
        st = job.status[g];
        memcpy(detail, job.details + (size_t)g * STM__DETAIL_SIZE, STM__DETAIL_SIZE);
    } else if (st == STM_OK) {
        *c = scan;
    }
done:
    stm__free(mem, job.at);
    stm__free(mem, job.status);
    stm__free(mem, job.details);
    return st;
}

/* Parses and dequantizes every group of the segment (traj.h, docs/format.md), and
 * indexes its correction block. */
static stm_status traj_decode_segment(stm__payload_decoder *base, const stm__segment *seg,
                                      char *detail)
{
    traj_decoder *d = (traj_decoder *)base;
    const stm__mem *mem = base->env->mem;
    uint32_t V = base->env->num_vertices;
    uint32_t G = seg->num_groups, g, flags, tau = seg->num_frames;
    uint8_t *wanted;
    stm__cursor c;
    stm_status st;
    traj_drop(d);
    if ((st = check_segment(d, seg, detail)) != STM_OK)
        return st;
    d->groups = (stm__traj_group *)stm__calloc_array(mem, G, sizeof(stm__traj_group));
    if (!d->groups ||
        (G > 1 && stm__group_scatter_init(mem, &d->scatter, V, G, seg->labels) != STM_OK)) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
        goto done;
    }
    d->num_groups = G;
    d->tau = tau;
    c.p = seg->payload;
    c.left = (size_t)seg->payload_size;
    c.bad = 0;
    flags = stm__take_u32(&c);
    if (c.bad || flags > 1) {
        st = stm__fail(detail, STM_ERROR_CORRUPT, "segment %u: invalid codec 3 flags",
                       seg->index);
        goto done;
    }
    wanted = (uint8_t *)stm__alloc(mem, G);
    if (!wanted) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
        goto done;
    }
    for (g = 0; g < G; g++) {
        wanted[g] = (uint8_t)group_wanted(d, seg, g);
        if (base->env->group_counts) /* NULL in the encoder's own check */
            base->env->group_counts[wanted[g] ? 0 : 1]++;
    }
    if (base->env->threads > 1 && G > 1)
        st = decode_groups_parallel(d, seg, wanted, &c, detail);
    else
        st = decode_groups_serial(d, seg, wanted, &c, detail);
    stm__free(mem, wanted);
    if (st == STM_OK && flags & 1) {
        /* Keep the correction bytes: the segment's body is reused by the next read. */
        d->corr_bytes.size = 0;
        if (c.left < 12) {
            st = stm__fail(detail, STM_ERROR_CORRUPT,
                           "segment %u: the correction block is cut short", seg->index);
            goto done;
        }
        if (!stm__buf_append(&d->corr_bytes, c.p, c.left)) {
            st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
            goto done;
        }
        c.p = d->corr_bytes.data;
        st = stm__traj_read_corr_index(mem, &c, tau, &d->corr, detail);
    }
    if (st == STM_OK && c.left != 0)
        st = stm__fail(detail, STM_ERROR_CORRUPT,
                       "segment %u: %zu bytes after the codec 3 payload", seg->index, c.left);
done:
    if (st != STM_OK)
        traj_drop(d);
    return st;
}

/* Frame t of the kept segment before its corrections. */
static void reconstruct(const traj_decoder *d, uint32_t t, float *f)
{
    uint32_t G = d->num_groups, g;
    for (g = 0; g < G; g++)
        if (d->groups[g].mean) /* else skipped (stm_decoder_set_vertex_subset) */
            stm__traj_reconstruct(&d->groups[g], t,
                                  G > 1 ? d->scatter.vertices + d->scatter.start[g] : NULL, f);
}

/* The corrections of frame t (the error-bounded mode), decoding their chunk when it is
 * not the cached one. */
static stm_status correct_frame(traj_decoder *d, uint32_t t, float *f, char *detail)
{
    if (d->corr.present) {
        uint32_t chunk = t / d->corr.chunk_frames, local, e;
        const stm__traj_corr_chunk *cc = &d->corr_chunk;
        if (d->corr_cached != (int64_t)chunk) {
            stm_status st = stm__traj_decode_corr_chunk(d->base.env->mem, &d->corr, chunk,
                                                        d->tau, d->base.env->num_vertices,
                                                        &d->corr_chunk, detail);
            d->corr_cached = -1;
            if (st != STM_OK)
                return st;
            d->corr_cached = chunk;
        }
        local = t - chunk * d->corr.chunk_frames;
        if (d->base.env->needed) { /* only where the frame was reconstructed */
            const uint8_t *needed = d->base.env->needed;
            for (e = cc->frame_start[local]; e < cc->frame_start[local + 1]; e++)
                if (needed[cc->index[e] / 3])
                    f[cc->index[e]] =
                        stm__traj_apply_corr(f[cc->index[e]], cc->value[e], d->corr.step);
        } else {
            for (e = cc->frame_start[local]; e < cc->frame_start[local + 1]; e++)
                f[cc->index[e]] =
                    stm__traj_apply_corr(f[cc->index[e]], cc->value[e], d->corr.step);
        }
    }
    return STM_OK;
}

typedef struct frames_job {
    const traj_decoder *d;
    uint32_t t0;
    float *xyz;
    size_t frame_floats;
} frames_job;

static stm_status frame_task(void *ctx, uint32_t i)
{
    const frames_job *job = (const frames_job *)ctx;
    reconstruct(job->d, job->t0 + i, job->xyz + i * job->frame_floats);
    return STM_OK;
}

/* Vertices per task when one frame is shared between threads: enough to outweigh a
 * task's hand-out, a multiple of every vector block. */
#define SLICE_VERTICES 8192u

typedef struct slice_job {
    const traj_decoder *d;
    uint32_t t;
    float *frame;
    uint32_t *first_slice; /* per group, num_groups + 1: its first task */
} slice_job;

static stm_status slice_task(void *ctx, uint32_t i)
{
    const slice_job *job = (const slice_job *)ctx;
    const traj_decoder *d = job->d;
    const uint32_t G = d->num_groups;
    uint32_t g = 0, begin, end;
    while (job->first_slice[g + 1] <= i)
        g++;
    begin = (i - job->first_slice[g]) * SLICE_VERTICES;
    end = d->groups[g].num_vertices - begin < SLICE_VERTICES ? d->groups[g].num_vertices
                                                               : begin + SLICE_VERTICES;
    stm__traj_reconstruct_range(&d->groups[g], job->t, begin, end,
                                G > 1 ? d->scatter.vertices + d->scatter.start[g] : NULL,
                                job->frame);
    return STM_OK;
}

/* One frame on several threads, in slices of SLICE_VERTICES vertices of a group
 * (disjoint vertices: each slice writes its own coordinates); 0 if there is too
 * little work or no memory for the slice table (the caller then works alone). */
static int reconstruct_sliced(const traj_decoder *d, uint32_t t, float *f)
{
    const stm__mem *mem = d->base.env->mem;
    const uint32_t G = d->num_groups;
    slice_job job;
    uint32_t g;
    if (d->base.env->num_vertices < 4 * SLICE_VERTICES)
        return 0;
    job.first_slice = (uint32_t *)stm__alloc_array(mem, (size_t)G + 1, sizeof(uint32_t));
    if (!job.first_slice)
        return 0;
    job.first_slice[0] = 0;
    for (g = 0; g < G; g++)
        job.first_slice[g + 1] = job.first_slice[g] +
                                 (d->groups[g].num_vertices + SLICE_VERTICES - 1) / SLICE_VERTICES;
    job.d = d;
    job.t = t;
    job.frame = f;
    stm__parallel_for(d->base.env->threads, job.first_slice[G], slice_task, &job);
    stm__free(mem, job.first_slice);
    return 1;
}

static stm_status traj_read_frames(stm__payload_decoder *base, uint32_t t0, uint32_t count,
                                   float *xyz, char *detail)
{
    traj_decoder *d = (traj_decoder *)base;
    size_t frame_floats = 3 * (size_t)base->env->num_vertices;
    uint32_t i;
    if (base->env->threads > 1 && count == 1 && reconstruct_sliced(d, t0, xyz))
        return correct_frame(d, t0, xyz, detail);
    if (base->env->threads > 1 && count > 1) {
        /* Frames on several threads (each writes its own frame, from the kept
         * segment, read only); the corrections, which cache a decoded chunk, after. */
        frames_job job;
        job.d = d;
        job.t0 = t0;
        job.xyz = xyz;
        job.frame_floats = frame_floats;
        stm__parallel_for(base->env->threads, count, frame_task, &job);
        for (i = 0; i < count; i++) {
            stm_status st = correct_frame(d, t0 + i, xyz + i * frame_floats, detail);
            if (st != STM_OK)
                return st;
        }
        return STM_OK;
    }
    for (i = 0; i < count; i++) {
        stm_status st;
        reconstruct(d, t0 + i, xyz + i * frame_floats);
        st = correct_frame(d, t0 + i, xyz + i * frame_floats, detail);
        if (st != STM_OK)
            return st;
    }
    return STM_OK;
}

static void traj_decoder_free(stm__payload_decoder *base)
{
    traj_decoder *d = (traj_decoder *)base;
    const stm__mem *mem;
    if (!d)
        return;
    mem = base->env->mem;
    traj_drop(d);
    if (d->mesh_ready) {
        stm__graph_free(mem, &d->graph);
        stm__tri_mesh_free(mem, &d->tri);
    }
    if (d->trav_all_ready)
        stm__traversal_free(mem, &d->trav_all);
    while (d->num_ws > 0)
        stm__traversal_ws_free(mem, &d->ws[--d->num_ws]);
    stm__free(mem, d->ws);
    stm__buf_free(&d->corr_bytes);
    stm__traj_corr_chunk_free(mem, &d->corr_chunk);
    stm__free(mem, d);
}

static stm_status traj_decoder_create(const stm__codec_ops *ops, const stm__decoder_env *env,
                                      stm__payload_decoder **out, char *detail)
{
    traj_decoder *d = (traj_decoder *)stm__alloc(env->mem, sizeof(*d));
    *out = NULL;
    if (!d)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
    memset(d, 0, sizeof(*d));
    d->base.ops = ops;
    d->base.env = env;
    d->corr_cached = -1;
    stm__buf_init(&d->corr_bytes, env->mem);
    *out = &d->base;
    return STM_OK;
}

/* The writer pads a payload to at most STM__TRAJ_INTS_PER_BYTE vertices per byte
 * (docs/format.md), and the payload is inside the chunk. */
static uint64_t traj_max_vertices(uint64_t bytes)
{
    return STM__TRAJ_INTS_PER_BYTE * bytes + 4096;
}

/* Trajectory space: a group of nv vertices over tau frames has at most
 * min(3 tau, nv) components. */
static int traj_group_fits(uint32_t nv, uint32_t tau, uint32_t k)
{
    return (uint64_t)k <= 3 * (uint64_t)tau && k <= nv;
}

const stm__codec_ops stm__codec_trajectory = {
    STM_CODEC_TRAJECTORY, "trajectory", STM__TRAJ_MODEL1_MINOR, 1, 1, traj_group_fits, traj_max_vertices,
    traj_encoder_create, traj_encode_segment, traj_encoder_free,
    traj_decoder_create, traj_decode_segment, traj_read_frames, traj_decoder_free,
};
