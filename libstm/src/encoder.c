/*
 * encoder.c - the streaming encoder (Section 4.5, "Sequential Processing").
 *
 * Frames are copied into a buffer of at most the segmenter's window; whenever it
 * fills, the segmenter plans the segment at its front, which is PCA-coded group by
 * group (Section 4.4, pca.c), serialised and deflated (payload_pca.c) and written as
 * one SEGM chunk (container_write.c) before the buffer moves on.  Memory is therefore
 * bounded by the window, not by the length of the sequence; only the index (32 bytes
 * per segment, 8 per frame) grows with it.
 */
#include "paper/adaptive.h"
#include "parallel.h"
#include "format/container.h"
#include "paper/payload_pca.h"
#include "segmenter.h"
#include "traj/traj.h"
#include "coding/zlib_codec.h"

#include <math.h>
#include <stdio.h>

enum encoder_state { ENC_NEW, ENC_MESH, ENC_OPEN, ENC_FINISHED, ENC_FAILED };

struct stm_encoder {
    stm__mem mem;
    stm__params params;
    enum encoder_state state;
    char detail[STM__DETAIL_SIZE];

    uint32_t num_vertices;
    stm__cells cells;
    stm__graph graph;
    uint32_t *all_vertices;        /* 0..V-1, the lists of the one-group case */

    stm__sink sink;
    stm__segmenter *segmenter;

    float *buffer;                 /* capacity frames of 3V floats */
    double *buffer_times;
    uint32_t capacity, buffered;

    stm__index_entry *index;
    uint32_t num_segments, index_capacity;
    double *times;                 /* every frame's time, for the index */
    uint64_t frames_pushed, times_capacity;

    stm__buf payload;              /* reused between segments */

    /* Codec 3 (traj.h): the triangles for the spatial prediction, and the absolute
     * error bound (STM_PARAM_MAX_ERROR_REL resolved on the first segment). */
    uint32_t codec;                /* payload codec id of every segment */
    uint32_t bits;                 /* quantization bits of codec 2 */
    stm__tri_mesh tri;
    uint32_t *traj_labels;         /* the chosen grouping of a long block */
    double max_error;
    int max_error_resolved;
};

stm_status stm_encoder_create(stm_encoder **out, const stm_allocator *allocator)
{
    stm__mem mem;
    stm_encoder *enc;
    if (!out)
        return STM_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    stm__mem_init(&mem, allocator);
    enc = (stm_encoder *)stm__alloc(&mem, sizeof(*enc));
    if (!enc)
        return STM_ERROR_OUT_OF_MEMORY;
    memset(enc, 0, sizeof(*enc));
    enc->mem = mem;
    stm__params_defaults(&enc->params);
    stm__sink_init(&enc->sink, &enc->mem);
    stm__buf_init(&enc->payload, &enc->mem);
    enc->state = ENC_NEW;
    *out = enc;
    return STM_OK;
}

void stm_encoder_free(stm_encoder *enc)
{
    stm__mem mem;
    if (!enc)
        return;
    mem = enc->mem;
    stm__sink_abort(&enc->sink);
    if (enc->segmenter)
        enc->segmenter->ops->destroy(enc->segmenter);
    stm__cells_free(&mem, &enc->cells);
    stm__graph_free(&mem, &enc->graph);
    stm__tri_mesh_free(&mem, &enc->tri);
    stm__free(&mem, enc->traj_labels);
    stm__free(&mem, enc->all_vertices);
    stm__free(&mem, enc->buffer);
    stm__free(&mem, enc->buffer_times);
    stm__free(&mem, enc->index);
    stm__free(&mem, enc->times);
    stm__buf_free(&enc->payload);
    stm__free(&mem, enc);
}

const char *stm_encoder_error_detail(const stm_encoder *enc)
{
    return enc ? enc->detail : "";
}

uint64_t stm_encoder_bytes_written(const stm_encoder *enc)
{
    return enc ? enc->sink.written : 0;
}

uint64_t stm_encoder_frames_pushed(const stm_encoder *enc)
{
    return enc ? enc->frames_pushed : 0;
}

/* Puts the encoder in the failed state: the partial output is removed. */
static stm_status fail(stm_encoder *enc, stm_status st)
{
    enc->state = ENC_FAILED;
    stm__sink_abort(&enc->sink);
    return st;
}

static stm_status check_usable(stm_encoder *enc)
{
    if (enc->state == ENC_FAILED)
        return STM_ERROR_BAD_STATE; /* keep the detail of the original failure */
    if (enc->state == ENC_FINISHED)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE, "the encoder is finished");
    return STM_OK;
}

stm_status stm_encoder_set_param(stm_encoder *enc, stm_param param, double value)
{
    const stm__param_info *info;
    stm_status st;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->frames_pushed > 0 || enc->state == ENC_OPEN)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE,
                         "parameters cannot change once the output is open");
    info = stm__param_lookup(param);
    if (!info)
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "unknown parameter %d",
                         (int)param);
    if (!(value >= info->min_value && value <= info->max_value) ||
        (info->integral && value != floor(value)))
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                         "%s = %g is invalid: it must be %s in [%g, %g]", info->name, value,
                         info->integral ? "an integer" : "a number", info->min_value,
                         info->max_value);
    if (param == STM_PARAM_QUANT_BITS && value != 0 && value < 8)
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                         "quant_bits = %g is invalid: 0 (float32) or 8..24", value);
    enc->params.value[stm__param_index(param)] = value;
    return STM_OK;
}

stm_status stm_encoder_get_param(const stm_encoder *enc, stm_param param, double *value)
{
    int i;
    if (!enc || !value || (i = stm__param_index(param)) < 0)
        return STM_ERROR_INVALID_ARGUMENT;
    *value = enc->params.value[i];
    return STM_OK;
}

stm_status stm_encoder_set_mesh(stm_encoder *enc, uint32_t num_vertices, size_t num_cells,
                                const uint8_t *cell_types, const uint32_t *cell_offsets,
                                const uint32_t *connectivity)
{
    stm_status st;
    uint32_t v;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->state != ENC_NEW)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE, "the mesh is already set");
    if (num_vertices > (1u << 30))
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                         "%u vertices: at most 2^30 are supported", (unsigned)num_vertices);
    st = stm__cells_copy(&enc->mem, &enc->cells, num_vertices, num_cells, cell_types,
                         cell_offsets, connectivity, enc->detail);
    if (st != STM_OK)
        return st;
    st = stm__graph_build(&enc->mem, &enc->graph, num_vertices, enc->cells.num_cells,
                          enc->cells.types, enc->cells.offsets, enc->cells.points);
    enc->all_vertices = (uint32_t *)stm__alloc_array(&enc->mem, num_vertices,
                                                     sizeof(uint32_t));
    if (st != STM_OK || !enc->all_vertices) {
        stm__cells_free(&enc->mem, &enc->cells);
        stm__graph_free(&enc->mem, &enc->graph);
        stm__free(&enc->mem, enc->all_vertices);
        enc->all_vertices = NULL;
        return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (mesh)");
    }
    for (v = 0; v < num_vertices; v++)
        enc->all_vertices[v] = v;
    enc->num_vertices = num_vertices;
    enc->state = ENC_MESH;
    return STM_OK;
}

stm_status stm_encoder_set_triangles(stm_encoder *enc, uint32_t num_vertices,
                                     size_t num_triangles, const uint32_t *triangles)
{
    uint8_t *types;
    uint32_t *offsets;
    size_t t;
    stm_status st;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if (num_triangles > 0 && !triangles)
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "triangles is NULL");
    if (num_triangles >= UINT32_MAX / 3)
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "too many triangles");
    types = (uint8_t *)stm__alloc(&enc->mem, num_triangles + 1);
    offsets = (uint32_t *)stm__alloc_array(&enc->mem, num_triangles + 1, sizeof(uint32_t));
    if (!types || !offsets) {
        stm__free(&enc->mem, types);
        stm__free(&enc->mem, offsets);
        return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (mesh)");
    }
    for (t = 0; t <= num_triangles; t++) {
        types[t] = STM_CELL_TRIANGLE;
        offsets[t] = (uint32_t)(3 * t);
    }
    st = stm_encoder_set_mesh(enc, num_vertices, num_triangles, types, offsets, triangles);
    stm__free(&enc->mem, types);
    stm__free(&enc->mem, offsets);
    return st;
}

/* Common part of the two open calls, after the sink is set up. */
static stm_status start_output(stm_encoder *enc)
{
    stm_status st;
    size_t frame_floats = 3 * (size_t)enc->num_vertices;
    uint32_t mode = stm__param_u32(&enc->params, STM_PARAM_MODE);
    /* The payload codec (STM_PARAM_CODEC): 1 = the paper's float32, or codec 2 when
     * quantization bits are set (as before codec 3 existed); 2 = quantized, 16 bits
     * unless set; 3 = the libstm codec. */
    enc->codec = stm__param_u32(&enc->params, STM_PARAM_CODEC);
    enc->bits = stm__param_u32(&enc->params, STM_PARAM_QUANT_BITS);
    if (enc->codec == 1 && enc->bits > 0)
        enc->codec = STM__CODEC_PCA_QUANT;
    else if (enc->codec == 2 && enc->bits == 0)
        enc->bits = 16;
    if (enc->codec != STM__CODEC_PCA_QUANT)
        enc->bits = 0;
    if (enc->codec == STM__CODEC_TRAJ) {
        st = stm__tri_mesh_build(&enc->mem, &enc->cells, enc->num_vertices, &enc->tri);
        enc->traj_labels = (uint32_t *)stm__alloc_array(&enc->mem, enc->num_vertices,
                                                        sizeof(uint32_t));
        if (st == STM_OK && !enc->traj_labels)
            st = STM_ERROR_OUT_OF_MEMORY;
        if (st != STM_OK)
            return fail(enc, stm__fail(enc->detail, st, "out of memory (triangles)"));
        enc->max_error = stm__param_get(&enc->params, STM_PARAM_MAX_ERROR);
        enc->max_error_resolved =
            enc->max_error > 0 || stm__param_get(&enc->params, STM_PARAM_MAX_ERROR_REL) == 0;
    }
    if (mode == 1)
        st = stm__segmenter_adaptive_create(&enc->mem, &enc->params, &enc->graph,
                                            &enc->segmenter);
    else if (mode == 2)
        st = stm__segmenter_long_create(&enc->mem, &enc->params, &enc->graph,
                                        &enc->segmenter);
    else
        st = stm__segmenter_fixed_create(&enc->mem, &enc->params, &enc->graph,
                                         &enc->segmenter);
    if (st != STM_OK)
        return fail(enc, stm__fail(enc->detail, st, "out of memory (segmenter)"));
    enc->capacity = enc->segmenter->ops->max_buffered(enc->segmenter);
    enc->buffer = (float *)stm__alloc_array(&enc->mem, frame_floats,
                                            (size_t)enc->capacity * sizeof(float));
    enc->buffer_times = (double *)stm__alloc_array(&enc->mem, enc->capacity, sizeof(double));
    if (!enc->buffer || !enc->buffer_times)
        return fail(enc, stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                                   "out of memory: a block of %u frames of %u vertices",
                                   enc->capacity, enc->num_vertices));
    enc->state = ENC_OPEN;
    st = stm__write_header(&enc->sink, enc->num_vertices, &enc->cells, &enc->params,
                           enc->detail);
    if (st == STM_OK)
        st = stm__write_conn(&enc->sink, &enc->mem, &enc->cells,
                             (int)stm__param_u32(&enc->params, STM_PARAM_ZLIB_LEVEL),
                             enc->codec == STM__CODEC_TRAJ, enc->detail);
    return st == STM_OK ? STM_OK : fail(enc, st);
}

static stm_status check_can_open(stm_encoder *enc)
{
    stm_status st = check_usable(enc);
    if (st != STM_OK)
        return st;
    if (enc->state == ENC_NEW)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE,
                         "set the mesh before opening the output");
    if (enc->state != ENC_MESH)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE, "an output is already open");
    return STM_OK;
}

stm_status stm_encoder_open_file(stm_encoder *enc, const char *path)
{
    stm_status st;
    if (!enc || !path)
        return enc ? stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "path is NULL")
                   : STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_can_open(enc)) != STM_OK)
        return st;
    st = stm__sink_open_file(&enc->sink, path, enc->detail);
    if (st != STM_OK)
        return st;
    return start_output(enc);
}

stm_status stm_encoder_open_callback(stm_encoder *enc, stm_write_fn write, void *opaque)
{
    stm_status st;
    if (!enc || !write)
        return enc ? stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "write is NULL")
                   : STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_can_open(enc)) != STM_OK)
        return st;
    stm__sink_open_callback(&enc->sink, write, opaque);
    return start_output(enc);
}

/* The PCA of every group of a segment (Section 4.4), as independent tasks. */
typedef struct group_task {
    stm_encoder *enc;
    const stm__segment_plan *plan;
    const stm__frames_view *view;
    stm__pca_group *groups;
    stm__quant_group *quant;
    stm__group_desc *desc;
    char (*details)[STM__DETAIL_SIZE];
} group_task;

static stm_status fit_group(void *ctx, uint32_t g)
{
    const group_task *t = (const group_task *)ctx;
    stm_encoder *enc = t->enc;
    const stm__segment_plan *plan = t->plan;
    uint32_t bits = enc->bits;
    double omega = stm__param_get(&enc->params, STM_PARAM_OMEGA);
    const uint32_t *own = plan->own ? plan->own[g] : enc->all_vertices;
    uint32_t num_own = plan->own ? plan->num_own[g] : enc->num_vertices;
    const uint32_t *fit = plan->fit ? plan->fit[g] : own;
    uint32_t num_fit = plan->fit ? plan->num_fit[g] : num_own;
    char *detail = t->details[g];
    stm_status st = stm__pca_fit(&enc->mem, t->view, own, num_own, fit, num_fit, omega,
                                 &t->groups[g], detail);
    if (st == STM_OK && bits > 0) {
        /* Codec 2: quantize the basis, fit the coefficients to the quantized basis
         * (what the decoder will have), then quantize them. */
        st = stm__quantize_basis(&enc->mem, &t->groups[g], bits, &t->quant[g]);
        if (st == STM_OK)
            st = stm__pca_refit_coeff(&enc->mem, t->view, own, &t->groups[g], detail);
        if (st == STM_OK)
            stm__quantize_coeff(&t->groups[g], bits, &t->quant[g]);
        else if (st == STM_ERROR_OUT_OF_MEMORY)
            stm__fail(detail, st, "out of memory (quantization)");
    }
    if (st == STM_OK) {
        t->desc[g].num_vertices = num_own;
        t->desc[g].components = t->groups[g].k;
    }
    return st;
}

/* Bounding-box diagonal of the frames of a view. */
static double view_diagonal(const stm__frames_view *view)
{
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    double d2 = 0;
    uint32_t t, v, a;
    for (t = 0; t < view->tau; t++)
        for (v = 0; v < view->num_vertices; v++)
            for (a = 0; a < 3; a++) {
                double x = view->frames[(size_t)t * view->stride + 3 * (size_t)v + a];
                if (x < lo[a])
                    lo[a] = x;
                if (x > hi[a])
                    hi[a] = x;
            }
    for (a = 0; a < 3; a++)
        d2 += (hi[a] - lo[a]) * (hi[a] - lo[a]);
    return sqrt(d2);
}

/* The most vertex groups codec 3 tries in long blocks (docs/codec.md), and the KG
 * target (percent) with which the groupings of the STED and error-bounded searches
 * are compared. */
#define TRAJ_MAX_GROUPS 16
#define PROXY_KG 0.1

/* One codec 3 encoding of the view with G groups given by labels (NULL: one group)
 * into out; *cost is its size with the zlib labels the SEGM chunk will carry. */
static stm_status traj_trial(stm_encoder *enc, const stm__frames_view *view,
                             const stm__traj_settings *set, uint32_t G, const uint32_t *labels,
                             stm__buf *out, uint32_t *k, size_t *cost)
{
    const uint32_t *one_list[1], **own = one_list;
    uint32_t one_count[1], *num_own = one_count, *lists = NULL, *fill = NULL, v, g;
    stm_status st;
    one_list[0] = enc->all_vertices;
    one_count[0] = enc->num_vertices;
    *cost = 0;
    if (G > 1) {
        /* Group lists in increasing vertex order, and the size of the labels. */
        uint16_t *lab16 = (uint16_t *)stm__alloc_array(&enc->mem, enc->num_vertices,
                                                       sizeof(uint16_t));
        stm__buf z;
        lists = (uint32_t *)stm__alloc_array(&enc->mem, enc->num_vertices, sizeof(uint32_t));
        fill = (uint32_t *)stm__calloc_array(&enc->mem, G + 1, sizeof(uint32_t));
        own = (const uint32_t **)stm__alloc_array(&enc->mem, G, sizeof(uint32_t *));
        num_own = (uint32_t *)stm__calloc_array(&enc->mem, G, sizeof(uint32_t));
        if (!lab16 || !lists || !fill || !own || !num_own) {
            stm__free(&enc->mem, lab16);
            st = stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (groups)");
            goto done;
        }
        for (v = 0; v < enc->num_vertices; v++) {
            num_own[labels[v]]++;
            lab16[v] = (uint16_t)labels[v];
        }
        for (g = 0; g < G; g++) {
            fill[g + 1] = fill[g] + num_own[g];
            own[g] = lists + fill[g];
        }
        for (v = 0; v < enc->num_vertices; v++)
            lists[fill[labels[v]]++] = v;
        stm__buf_init(&z, &enc->mem);
        st = stm__deflate_all(&enc->mem, &z, (const uint8_t *)lab16,
                              (size_t)enc->num_vertices * 2,
                              (int)stm__param_u32(&enc->params, STM_PARAM_ZLIB_LEVEL));
        *cost = z.size;
        stm__buf_free(&z);
        stm__free(&enc->mem, lab16);
        if (st != STM_OK) {
            stm__fail(enc->detail, st, "out of memory (labels)");
            goto done;
        }
    }
    out->size = 0;
    st = stm__traj_encode_segment(&enc->mem, view, &enc->graph, &enc->tri, G, own, num_own, set,
                                  stm__param_u32(&enc->params, STM_PARAM_THREADS), out, k,
                                  enc->detail);
    *cost += out->size;
done:
    if (G > 1) {
        stm__free(&enc->mem, lists);
        stm__free(&enc->mem, fill);
        stm__free(&enc->mem, (void *)own);
        stm__free(&enc->mem, num_own);
    }
    return st;
}

/* Codec 3 (traj.h): the payload of a segment into enc->payload, and its grouping:
 * *G and *labels (NULL for one group) and desc (room for TRAJ_MAX_GROUPS).  A plan
 * with groups (the adaptive mode) is coded as planned; a one-group plan of the
 * long-block mode tries k-means groupings and keeps the smallest result. */
static stm_status encode_traj(stm_encoder *enc, const stm__segment_plan *plan,
                              const stm__frames_view *view, stm__group_desc *desc, uint32_t *G,
                              const uint32_t **labels)
{
    uint32_t g, k[TRAJ_MAX_GROUPS], best_k[TRAJ_MAX_GROUPS], best_G = 1, trial_G;
    uint32_t *trial_labels = NULL;
    stm__traj_settings set, trial_set;
    int grouping, proxy;
    stm__buf trial;
    size_t cost, best_cost;
    stm_status st;
    if (!enc->max_error_resolved) {
        /* STM_PARAM_MAX_ERROR_REL: relative to the first segment's bounding box. */
        enc->max_error = stm__param_get(&enc->params, STM_PARAM_MAX_ERROR_REL) *
                         view_diagonal(view);
        enc->max_error_resolved = 1;
        if (!(enc->max_error > 0))
            return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                             "max_error_rel: the first segment's bounding box is a point, so "
                             "a relative bound is 0; give max_error instead");
    }
    memset(&set, 0, sizeof(set));
    set.step = stm__param_get(&enc->params, STM_PARAM_STEP);
    set.target_kg = stm__param_get(&enc->params, STM_PARAM_TARGET_KG);
    set.target_sted = stm__param_get(&enc->params, STM_PARAM_TARGET_STED);
    set.max_error = enc->max_error;
    set.cells = &enc->cells;
    if (plan->num_groups > 1) {
        uint32_t *kk = (uint32_t *)stm__calloc_array(&enc->mem, plan->num_groups,
                                                     sizeof(uint32_t));
        if (!kk)
            return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (segment)");
        enc->payload.size = 0;
        st = stm__traj_encode_segment(&enc->mem, view, &enc->graph, &enc->tri, plan->num_groups,
                                      plan->own, plan->num_own, &set,
                                      stm__param_u32(&enc->params, STM_PARAM_THREADS),
                                      &enc->payload, kk, enc->detail);
        for (g = 0; g < plan->num_groups && st == STM_OK; g++) {
            desc[g].num_vertices = plan->num_own[g];
            desc[g].components = kk[g];
        }
        stm__free(&enc->mem, kk);
        *G = plan->num_groups;
        *labels = plan->labels;
        return st;
    }
    /* One group first; then k-means groupings: 4, then 8 and 16 while each wins,
     * else 2.  (Measured in docs/codec.md: the best count was 1 to 16.)  The STED
     * and error-bounded searches are slow, so the grouping is chosen with a KG
     * target of PROXY_KG instead, and only the chosen grouping runs the real search. */
    grouping = stm__param_u32(&enc->params, STM_PARAM_MODE) == 2 && enc->num_vertices >= 256;
    trial_set = set;
    proxy = grouping && (set.target_sted > 0 || set.max_error > 0);
    if (proxy) {
        trial_set.target_sted = 0;
        trial_set.max_error = 0;
        trial_set.step = 0;
        trial_set.target_kg = PROXY_KG;
    }
    {
        /* The one-group encoding also gives the temporal subspace in which the
         * groupings' PCAs are then computed (cheaply). */
        double *basis = NULL;
        uint32_t rank = 0;
        trial_set.export_basis = &basis;
        trial_set.export_rank = &rank;
        st = traj_trial(enc, view, grouping ? &trial_set : &set, 1, NULL, &enc->payload, best_k,
                        &best_cost);
        trial_set.export_basis = NULL;
        trial_set.export_rank = NULL;
        trial_set.prior = basis;
        trial_set.prior_rank = rank;
        set.prior = basis;
        set.prior_rank = rank;
        if (st != STM_OK) {
            stm__free(&enc->mem, basis);
            return st;
        }
    }
    *G = 1;
    *labels = NULL;
    if (!grouping || set.prior_rank == 0) {
        desc[0].num_vertices = enc->num_vertices;
        desc[0].components = best_k[0];
        stm__free(&enc->mem, (void *)trial_set.prior);
        return STM_OK;
    }
    stm__buf_init(&trial, &enc->mem);
    trial_labels = (uint32_t *)stm__alloc_array(&enc->mem, enc->num_vertices, sizeof(uint32_t));
    if (!trial_labels || !enc->traj_labels) {
        stm__buf_free(&trial);
        stm__free(&enc->mem, trial_labels);
        stm__free(&enc->mem, (void *)trial_set.prior);
        return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (groups)");
    }
    {
        uint32_t want = 4;
        int grew = 0;
        while (want >= 2 && want <= TRAJ_MAX_GROUPS) {
            st = stm__traj_kmeans(&enc->mem, view, want, trial_labels, &trial_G);
            if (st != STM_OK) {
                stm__fail(enc->detail, st, "out of memory (k-means)");
                break;
            }
            if (trial_G > 1) {
                st = traj_trial(enc, view, &trial_set, trial_G, trial_labels, &trial, k,
                                &cost);
                if (st != STM_OK)
                    break;
            } else {
                cost = SIZE_MAX;
            }
            if (cost < best_cost) {
                stm__buf tmp = enc->payload;
                enc->payload = trial;
                trial = tmp;
                best_cost = cost;
                best_G = trial_G;
                memcpy(best_k, k, trial_G * sizeof(uint32_t));
                memcpy(enc->traj_labels, trial_labels, enc->num_vertices * sizeof(uint32_t));
                if (want == 2)
                    break;
                grew = 1;
                want *= 2;
            } else {
                if (grew || want == 2)
                    break;
                want = 2;
            }
        }
    }
    if (st == STM_OK && proxy) {
        /* The real search on the chosen grouping (one group: the full PCA).  For STED
         * also with fewer components at finer steps (keep factors 64 and 1024: the
         * white noise of the coefficients is what STED punishes; vellum-cloth at STED
         * 0.01: 1.61 bpvf with 4, 0.87 with 1024); the smallest result is kept. */
        static const double keeps[] = {4, 64, 1024};
        unsigned n = set.target_sted > 0 ? 3 : 1, i;
        uint32_t kk[TRAJ_MAX_GROUPS];
        if (best_G == 1) {
            set.prior = NULL;
            set.prior_rank = 0;
        }
        best_cost = SIZE_MAX;
        for (i = 0; i < n && st == STM_OK; i++) {
            set.keep_factor = keeps[i];
            st = traj_trial(enc, view, &set, best_G, best_G > 1 ? enc->traj_labels : NULL,
                            &trial, kk, &cost);
            if (st == STM_OK && cost < best_cost) {
                stm__buf tmp = enc->payload;
                enc->payload = trial;
                trial = tmp;
                best_cost = cost;
                memcpy(best_k, kk, best_G * sizeof(uint32_t));
            }
        }
    }
    stm__buf_free(&trial);
    stm__free(&enc->mem, trial_labels);
    stm__free(&enc->mem, (void *)trial_set.prior);
    if (st != STM_OK)
        return st;
    *G = best_G;
    *labels = best_G > 1 ? enc->traj_labels : NULL;
    for (g = 0; g < best_G; g++) {
        desc[g].num_vertices = 0;
        desc[g].components = best_k[g];
    }
    if (best_G == 1)
        desc[0].num_vertices = enc->num_vertices;
    else
        for (g = 0; g < enc->num_vertices; g++)
            desc[enc->traj_labels[g]].num_vertices++;
    return STM_OK;
}

/* Encodes and writes the segment a plan describes (Section 4.4).  The groups are fitted
 * on up to STM_PARAM_THREADS threads; each group's numbers do not depend on the thread
 * that computes them. */
static stm_status encode_segment(stm_encoder *enc, const stm__segment_plan *plan)
{
    stm__frames_view view;
    stm__pca_group *groups;
    stm__quant_group *quant;
    stm__segment seg;
    stm__group_desc *desc;
    group_task task;
    uint32_t g, bits = enc->bits;
    uint32_t G = plan->num_groups;
    const uint32_t *labels = plan->labels;
    int level = (int)stm__param_u32(&enc->params, STM_PARAM_ZLIB_LEVEL);
    uint64_t offset = enc->sink.written, raw_size = 0;
    stm_status st = STM_OK;

    view.frames = enc->buffer;
    view.stride = 3 * (size_t)enc->num_vertices;
    view.tau = plan->num_frames;
    view.num_vertices = enc->num_vertices;

    groups = (stm__pca_group *)stm__calloc_array(&enc->mem, G, sizeof(*groups));
    quant = (stm__quant_group *)stm__calloc_array(&enc->mem, G, sizeof(*quant));
    desc = (stm__group_desc *)stm__alloc_array(&enc->mem, G > TRAJ_MAX_GROUPS ? G : TRAJ_MAX_GROUPS,
                                               sizeof(*desc));
    task.details = (char(*)[STM__DETAIL_SIZE])stm__calloc_array(&enc->mem, G,
                                                                STM__DETAIL_SIZE);
    if (!groups || !quant || !desc || !task.details) {
        st = stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (segment)");
        goto done;
    }
    enc->payload.size = 0;
    if (enc->codec == STM__CODEC_TRAJ) {
        st = encode_traj(enc, plan, &view, desc, &G, &labels);
        raw_size = enc->payload.size; /* codec 3 is stored as is, not deflated */
        if (st != STM_OK)
            goto done;
    } else {
        task.enc = enc;
        task.plan = plan;
        task.view = &view;
        task.groups = groups;
        task.quant = quant;
        task.desc = desc;
        st = stm__parallel_for(stm__param_u32(&enc->params, STM_PARAM_THREADS), G, fit_group,
                               &task);
        if (st != STM_OK) {
            stm__fail(enc->detail, st, "the PCA of a vertex group failed");
            for (g = 0; g < G; g++)
                if (task.details[g][0]) {
                    memcpy(enc->detail, task.details[g], STM__DETAIL_SIZE);
                    break;
                }
        }
        if (st != STM_OK)
            goto done;
        st = stm__payload_encode(&enc->mem, enc->codec, bits, groups, quant, G, level,
                                 &enc->payload, &raw_size, enc->detail);
        if (st != STM_OK)
            goto done;
    }
    memset(&seg, 0, sizeof(seg));
    seg.index = enc->num_segments;
    seg.codec = enc->codec;
    seg.first_frame = enc->frames_pushed - enc->buffered;
    seg.num_frames = plan->num_frames;
    seg.seg_case = plan->seg_case;
    seg.num_groups = G;
    seg.quant_bits = bits;
    seg.groups = desc;
    seg.payload_raw_size = raw_size;
    if (enc->num_segments == enc->index_capacity) {
        uint32_t cap = enc->index_capacity ? 2 * enc->index_capacity : 64;
        stm__index_entry *grown =
            (stm__index_entry *)stm__alloc_array(&enc->mem, cap, sizeof(*grown));
        if (!grown) {
            st = stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (index)");
            goto done;
        }
        if (enc->num_segments)
            memcpy(grown, enc->index, enc->num_segments * sizeof(*grown));
        stm__free(&enc->mem, enc->index);
        enc->index = grown;
        enc->index_capacity = cap;
    }
    st = stm__write_segment(&enc->sink, &enc->mem, &seg, enc->buffer_times, enc->num_vertices,
                            labels, level, enc->payload.data, enc->payload.size, enc->detail);
    if (st != STM_OK)
        goto done;
    enc->index[enc->num_segments].offset = offset;
    enc->index[enc->num_segments].size = enc->sink.written - offset;
    enc->index[enc->num_segments].first_frame = seg.first_frame;
    enc->index[enc->num_segments].num_frames = seg.num_frames;
    enc->num_segments++;
done:
    if (groups)
        for (g = 0; g < plan->num_groups; g++)
            stm__pca_group_free(&enc->mem, &groups[g]);
    if (quant)
        for (g = 0; g < plan->num_groups; g++)
            stm__quant_group_free(&enc->mem, &quant[g]);
    stm__free(&enc->mem, groups);
    stm__free(&enc->mem, quant);
    stm__free(&enc->mem, desc);
    stm__free(&enc->mem, task.details);
    return st;
}

/* Plans and writes segments from the front of the buffer while the segmenter can. */
static stm_status drain(stm_encoder *enc, int final)
{
    while (enc->buffered > 0) {
        stm__segment_plan plan;
        stm__frames_view view;
        stm_status st;
        size_t frame_floats = 3 * (size_t)enc->num_vertices;
        view.frames = enc->buffer;
        view.stride = frame_floats;
        view.tau = enc->buffered;
        view.num_vertices = enc->num_vertices;
        st = enc->segmenter->ops->plan(enc->segmenter, &view, final, &plan, enc->detail);
        if (st != STM_OK)
            return st;
        if (plan.num_frames == 0)
            break;
        if (plan.num_frames > enc->buffered)
            return stm__fail(enc->detail, STM_ERROR_NUMERIC,
                             "internal error: the segmenter planned %u of %u frames",
                             plan.num_frames, enc->buffered);
        st = encode_segment(enc, &plan);
        if (st != STM_OK)
            return st;
        enc->buffered -= plan.num_frames;
        if (enc->buffered) {
            memmove(enc->buffer, enc->buffer + plan.num_frames * frame_floats,
                    enc->buffered * frame_floats * sizeof(float));
            memmove(enc->buffer_times, enc->buffer_times + plan.num_frames,
                    enc->buffered * sizeof(double));
        }
    }
    return STM_OK;
}

static stm_status remember_time(stm_encoder *enc, double t)
{
    if (enc->frames_pushed == enc->times_capacity) {
        uint64_t cap = enc->times_capacity ? 2 * enc->times_capacity : 1024;
        double *grown = (double *)stm__alloc_array(&enc->mem, (size_t)cap, sizeof(double));
        if (!grown)
            return STM_ERROR_OUT_OF_MEMORY;
        if (enc->frames_pushed)
            memcpy(grown, enc->times, (size_t)enc->frames_pushed * sizeof(double));
        stm__free(&enc->mem, enc->times);
        enc->times = grown;
        enc->times_capacity = cap;
    }
    enc->times[enc->frames_pushed] = t;
    return STM_OK;
}

stm_status stm_encoder_push_frames(stm_encoder *enc, const float *xyz, size_t num_frames,
                                   const double *times)
{
    size_t f, i, frame_floats;
    stm_status st;
    double last;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->state != ENC_OPEN)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE,
                         "open the output before pushing frames");
    if (num_frames == 0)
        return STM_OK;
    if (!xyz)
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "xyz is NULL");
    frame_floats = 3 * (size_t)enc->num_vertices;
    /* Validate the whole batch first, so that a bad batch leaves nothing behind. */
    for (f = 0; f < num_frames; f++) {
        const float *p = xyz + f * frame_floats;
        for (i = 0; i < frame_floats; i++)
            if (!isfinite(p[i]))
                return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                                 "frame %llu, vertex %zu: coordinate %c is not finite",
                                 (unsigned long long)(enc->frames_pushed + f), i / 3,
                                 "xyz"[i % 3]);
    }
    last = enc->frames_pushed ? enc->times[enc->frames_pushed - 1] : -HUGE_VAL;
    if (times)
        for (f = 0; f < num_frames; f++) {
            if (!isfinite(times[f]) || !(times[f] > last))
                return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                                 "frame %llu: time %g is not finite or not after the "
                                 "previous frame's",
                                 (unsigned long long)(enc->frames_pushed + f), times[f]);
            last = times[f];
        }
    /* Default times are the frame numbers; after explicit times they may not
     * increase. */
    if (!times && enc->frames_pushed && !((double)enc->frames_pushed > last))
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                         "frame %llu: no times given, and the default time %llu is not after "
                         "the previous frame's time %g",
                         (unsigned long long)enc->frames_pushed,
                         (unsigned long long)enc->frames_pushed, last);
    for (f = 0; f < num_frames; f++) {
        double t = times ? times[f] : (double)enc->frames_pushed;
        if (remember_time(enc, t) != STM_OK)
            return fail(enc, stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                                       "out of memory (frame times)"));
        memcpy(enc->buffer + enc->buffered * frame_floats, xyz + f * frame_floats,
               frame_floats * sizeof(float));
        enc->buffer_times[enc->buffered] = t;
        enc->buffered++;
        enc->frames_pushed++;
        if (enc->buffered == enc->capacity) {
            st = drain(enc, 0);
            if (st != STM_OK)
                return fail(enc, st);
            if (enc->buffered == enc->capacity)
                return fail(enc, stm__fail(enc->detail, STM_ERROR_NUMERIC,
                                           "internal error: the segmenter planned nothing "
                                           "with a full buffer"));
        }
    }
    return STM_OK;
}

stm_status stm_encoder_finish(stm_encoder *enc)
{
    stm_status st;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->state != ENC_OPEN || enc->frames_pushed == 0)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE,
                         enc->state != ENC_OPEN ? "no output is open"
                                                : "no frame was pushed: nothing to finish");
    st = drain(enc, 1);
    if (st == STM_OK)
        st = stm__write_index(&enc->sink, &enc->mem, enc->index, enc->num_segments,
                              enc->times, enc->frames_pushed, enc->detail);
    if (st == STM_OK)
        st = stm__sink_commit(&enc->sink, enc->detail);
    if (st != STM_OK)
        return fail(enc, st);
    enc->state = ENC_FINISHED;
    stm__free(&enc->mem, enc->buffer);
    enc->buffer = NULL;
    return STM_OK;
}
