/*
 * pca_codec.c - payload codecs 1 (paper) and 2 (quantized) behind the codec interface
 * (codec.h): every vertex group of a segment is fitted by its own PCA (Section 4.4,
 * Eq. 5, pca.c), on worker threads when STM_PARAM_THREADS asks for them, and the
 * groups are serialised and deflated (Eq. 6-7, payload_pca.c).  The decoder inflates
 * a segment once and reconstructs any frame from its factors (Eq. 5).
 */
#include "codec.h"
#include "groups.h"
#include "paper/payload_pca.h"
#include "parallel.h"

#include <float.h>
#include <math.h>

/* ---- encoder ---- */

typedef struct pca_encoder {
    stm__payload_encoder base;
    uint32_t bits;          /* quantization bits: 0 for codec 1 */
    double omega;
    int level;              /* zlib level */
    stm__buf payload;
    stm__group_desc *desc;  /* the last segment's groups */
    uint32_t desc_capacity;
} pca_encoder;

/* The PCA of every group of a segment (Section 4.4), as independent tasks. */
typedef struct group_task {
    const pca_encoder *enc;
    const stm__segment_plan *plan;
    const stm__frames_view *view;
    stm__pca_group *groups;
    stm__quant_group *quant;
    char (*details)[STM__DETAIL_SIZE];
} group_task;

static stm_status fit_group(void *ctx, uint32_t g)
{
    const group_task *t = (const group_task *)ctx;
    const pca_encoder *enc = t->enc;
    const stm__encoder_env *env = enc->base.env;
    const stm__segment_plan *plan = t->plan;
    const uint32_t *own = plan->own ? plan->own[g] : env->all_vertices;
    uint32_t num_own = plan->own ? plan->num_own[g] : env->num_vertices;
    const uint32_t *fit = plan->fit ? plan->fit[g] : own;
    uint32_t num_fit = plan->fit ? plan->num_fit[g] : num_own;
    char *detail = t->details[g];
    stm_status st = stm__pca_fit(env->mem, t->view, own, num_own, fit, num_fit, enc->omega,
                                 &t->groups[g], detail);
    if (st == STM_OK && enc->bits > 0) {
        /* Codec 2: quantize the basis, fit the coefficients to the quantized basis
         * (what the decoder will have), then quantize them. */
        st = stm__quantize_basis(env->mem, &t->groups[g], enc->bits, &t->quant[g]);
        if (st == STM_OK)
            st = stm__pca_refit_coeff(env->mem, t->view, own, &t->groups[g], detail);
        if (st == STM_OK)
            stm__quantize_coeff(&t->groups[g], enc->bits, &t->quant[g]);
        else if (st == STM_ERROR_OUT_OF_MEMORY)
            stm__fail(detail, st, "out of memory (quantization)");
    }
    return st;
}

/* 1 if the decoder's float32 reconstruction of the group (Eq. 5) stays finite, even in
 * its partial sums: every stored value finite and |centre| + sum_j |score_j| |coeff_j|
 * at most FLT_MAX / 4.  The values of codec 2 are its dequantized ones. */
static int group_in_range(const stm__pca_group *p)
{
    double centre = 0, bound;
    size_t i;
    uint32_t j, t;
    for (i = 0; i < 3 * (size_t)p->tau; i++) {
        if (!isfinite(p->centre[i]))
            return 0;
        if (fabs(p->centre[i]) > centre)
            centre = fabs(p->centre[i]);
    }
    bound = centre;
    for (j = 0; j < p->k; j++) {
        double smax = 0, cmax = 0;
        for (i = 0; i < p->n; i++) {
            if (!isfinite(p->score[(size_t)j * p->n + i]))
                return 0;
            if (fabs(p->score[(size_t)j * p->n + i]) > smax)
                smax = fabs(p->score[(size_t)j * p->n + i]);
        }
        for (t = 0; t < p->tau; t++) {
            if (!isfinite(p->coeff[(size_t)t * p->k + j]))
                return 0;
            if (fabs(p->coeff[(size_t)t * p->k + j]) > cmax)
                cmax = fabs(p->coeff[(size_t)t * p->k + j]);
        }
        bound += smax * cmax;
    }
    return bound <= FLT_MAX / 4;
}

static stm_status pca_encode_segment(stm__payload_encoder *e, const stm__segment_plan *plan,
                                     const stm__frames_view *view, stm__encoded_segment *out,
                                     char *detail)
{
    pca_encoder *enc = (pca_encoder *)e;
    const stm__encoder_env *env = e->env;
    const stm__mem *mem = env->mem;
    uint32_t G = plan->num_groups, g;
    uint64_t raw_size = 0;
    group_task task;
    stm_status st;

    if (G > enc->desc_capacity) {
        stm__group_desc *grown =
            (stm__group_desc *)stm__alloc_array(mem, G, sizeof(stm__group_desc));
        if (!grown)
            return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (segment)");
        stm__free(mem, enc->desc);
        enc->desc = grown;
        enc->desc_capacity = G;
    }
    task.enc = enc;
    task.plan = plan;
    task.view = view;
    task.groups = (stm__pca_group *)stm__calloc_array(mem, G, sizeof(stm__pca_group));
    task.quant = (stm__quant_group *)stm__calloc_array(mem, G, sizeof(stm__quant_group));
    task.details = (char(*)[STM__DETAIL_SIZE])stm__calloc_array(mem, G, STM__DETAIL_SIZE);
    if (!task.groups || !task.quant || !task.details) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (segment)");
        goto done;
    }
    st = stm__parallel_for(env->threads, G, fit_group, &task);
    if (st != STM_OK) {
        stm__fail(detail, st, "the PCA of a vertex group failed");
        for (g = 0; g < G; g++)
            if (task.details[g][0]) {
                memcpy(detail, task.details[g], STM__DETAIL_SIZE);
                break;
            }
        goto done;
    }
    for (g = 0; g < G; g++)
        if (!group_in_range(&task.groups[g])) {
            st = stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                           "segment of %u frames, group %u: its PCA factors overflow float32 "
                           "(coordinates too large for the paper codecs): scale them down",
                           view->tau, g);
            goto done;
        }
    enc->payload.size = 0;
    st = stm__payload_encode(mem, e->ops->id, enc->bits, task.groups, task.quant, G,
                             enc->level, &enc->payload, &raw_size, detail);
    if (st != STM_OK)
        goto done;
    for (g = 0; g < G; g++) {
        enc->desc[g].num_vertices = plan->own ? plan->num_own[g] : env->num_vertices;
        enc->desc[g].components = task.groups[g].k;
    }
    out->payload = enc->payload.data;
    out->payload_size = enc->payload.size;
    out->payload_raw_size = raw_size;
    out->num_groups = G;
    out->labels = plan->labels;
    out->groups = enc->desc;
    out->quant_bits = enc->bits;
done:
    if (task.groups)
        for (g = 0; g < G; g++)
            stm__pca_group_free(mem, &task.groups[g]);
    if (task.quant)
        for (g = 0; g < G; g++)
            stm__quant_group_free(mem, &task.quant[g]);
    stm__free(mem, task.groups);
    stm__free(mem, task.quant);
    stm__free(mem, task.details);
    return st;
}

static void pca_encoder_free(stm__payload_encoder *e)
{
    pca_encoder *enc = (pca_encoder *)e;
    const stm__mem *mem;
    if (!enc)
        return;
    mem = e->env->mem;
    stm__buf_free(&enc->payload);
    stm__free(mem, enc->desc);
    stm__free(mem, enc);
}

static stm_status pca_encoder_create(const stm__codec_ops *ops, const stm__encoder_env *env,
                                     stm__payload_encoder **out, char *detail)
{
    pca_encoder *enc = (pca_encoder *)stm__alloc(env->mem, sizeof(*enc));
    *out = NULL;
    if (!enc)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec)");
    memset(enc, 0, sizeof(*enc));
    enc->base.ops = ops;
    enc->base.env = env;
    /* Codec 2 quantizes with STM_PARAM_QUANT_BITS bits, 16 when that is 0. */
    enc->bits = 0;
    if (ops->id == STM_CODEC_QUANTIZED) {
        enc->bits = stm__param_u32(env->params, STM_PARAM_QUANT_BITS);
        if (enc->bits == 0)
            enc->bits = 16;
    }
    enc->omega = stm__param_get(env->params, STM_PARAM_OMEGA);
    enc->level = (int)stm__param_u32(env->params, STM_PARAM_ZLIB_LEVEL);
    stm__buf_init(&enc->payload, env->mem);
    *out = &enc->base;
    return STM_OK;
}

/* ---- decoder ---- */

typedef struct pca_decoder {
    stm__payload_decoder base;
    uint32_t num_groups;        /* of the kept segment; 0 when none is kept */
    stm__pca_group *groups;
    stm__group_scatter scatter; /* with more than one group */
    stm__buf scratch;           /* the inflated payload */
} pca_decoder;

static void pca_drop(pca_decoder *d)
{
    const stm__mem *mem = d->base.env->mem;
    uint32_t g;
    if (d->groups)
        for (g = 0; g < d->num_groups; g++)
            stm__pca_group_free(mem, &d->groups[g]);
    stm__free(mem, d->groups);
    stm__group_scatter_free(mem, &d->scatter);
    d->groups = NULL;
    d->num_groups = 0;
}

static stm_status pca_decode_segment(stm__payload_decoder *base, const stm__segment *seg,
                                     char *detail)
{
    pca_decoder *d = (pca_decoder *)base;
    const stm__mem *mem = base->env->mem;
    uint32_t G = seg->num_groups, V = base->env->num_vertices;
    stm_status st;
    pca_drop(d);
    d->groups = (stm__pca_group *)stm__calloc_array(mem, G, sizeof(stm__pca_group));
    if (!d->groups)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
    st = stm__payload_decode(mem, seg, d->groups, &d->scratch, detail);
    if (st != STM_OK) {
        stm__free(mem, d->groups);
        d->groups = NULL;
        return st;
    }
    d->num_groups = G;
    if (G > 1 && stm__group_scatter_init(mem, &d->scatter, V, G, seg->labels) != STM_OK) {
        pca_drop(d);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    return STM_OK;
}

/* Eq. 5 for one frame of one group: rows = centre + sum_j score_j * coeff[t][j].
 * Every frame is computed by this one loop, in the same order, so that a frame read
 * alone is bitwise equal to the same frame read in a batch. */
static void reconstruct_rows(const stm__pca_group *p, uint32_t t, float *rows)
{
    const float *c = p->centre + 3 * (size_t)t;
    const float *b = p->coeff + (size_t)t * p->k;
    uint32_t r, j;
    for (r = 0; r < p->n; r += 3) {
        rows[r] = c[0];
        rows[r + 1] = c[1];
        rows[r + 2] = c[2];
    }
    for (j = 0; j < p->k; j++) {
        const float *a = p->score + (size_t)j * p->n;
        const float w = b[j];
        for (r = 0; r < p->n; r++)
            rows[r] += a[r] * w;
    }
}

static stm_status pca_read_frames(stm__payload_decoder *base, uint32_t t0, uint32_t count,
                                  float *xyz, char *detail)
{
    const pca_decoder *d = (const pca_decoder *)base;
    size_t frame_floats = 3 * (size_t)base->env->num_vertices;
    uint32_t i, g;
    (void)detail;
    for (i = 0; i < count; i++) {
        float *f = xyz + i * frame_floats;
        if (d->num_groups == 1) {
            reconstruct_rows(&d->groups[0], t0 + i, f);
            continue;
        }
        for (g = 0; g < d->num_groups; g++) {
            reconstruct_rows(&d->groups[g], t0 + i, d->scatter.row);
            stm__group_scatter_rows(&d->scatter, g, f);
        }
    }
    return STM_OK;
}

static void pca_decoder_free(stm__payload_decoder *base)
{
    pca_decoder *d = (pca_decoder *)base;
    const stm__mem *mem;
    if (!d)
        return;
    mem = base->env->mem;
    pca_drop(d);
    stm__buf_free(&d->scratch);
    stm__free(mem, d);
}

static stm_status pca_decoder_create(const stm__codec_ops *ops, const stm__decoder_env *env,
                                     stm__payload_decoder **out, char *detail)
{
    pca_decoder *d = (pca_decoder *)stm__alloc(env->mem, sizeof(*d));
    *out = NULL;
    if (!d)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
    memset(d, 0, sizeof(*d));
    d->base.ops = ops;
    d->base.env = env;
    stm__buf_init(&d->scratch, env->mem);
    *out = &d->base;
    return STM_OK;
}

/* A group without components stores no per-vertex value (its vertices are at the
 * centroid), so a paper-codec segment can hold any number of vertices. */
static uint64_t pca_max_vertices(uint64_t bytes)
{
    (void)bytes;
    return UINT64_MAX;
}

/* Shape space (Eq. 5): a group of nv vertices over tau frames has at most
 * min(tau, 3 nv) components. */
static int pca_group_fits(uint32_t nv, uint32_t tau, uint32_t k)
{
    return k <= tau && (uint64_t)k <= 3 * (uint64_t)nv;
}

const stm__codec_ops stm__codec_paper = {
    STM_CODEC_PAPER, "paper", 0, 0, 0, pca_group_fits, pca_max_vertices,
    pca_encoder_create, pca_encode_segment, pca_encoder_free,
    pca_decoder_create, pca_decode_segment, pca_read_frames, pca_decoder_free,
};

const stm__codec_ops stm__codec_quantized = {
    STM_CODEC_QUANTIZED, "quantized", 0, 0, 0, pca_group_fits, pca_max_vertices,
    pca_encoder_create, pca_encode_segment, pca_encoder_free,
    pca_decoder_create, pca_decode_segment, pca_read_frames, pca_decoder_free,
};
