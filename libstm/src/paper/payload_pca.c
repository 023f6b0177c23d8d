/*
 * payload_pca.c - the PCA payload codecs of docs/format.md.
 *
 * Codec 1 stores the centre, score and coefficient matrices as float32, the storage
 * the paper's Eq. 8 counts; codec 2 replaces each run of values by uniform b-bit codes
 * with a float32 (min, step) pair.  Both are deflated as one zlib stream (Eq. 6).
 */
#include "paper/payload_pca.h"
#include "coding/zlib_codec.h"

#include <math.h>

uint64_t stm__payload_group_size(uint32_t codec, uint32_t bits, uint32_t n, uint32_t tau,
                                 uint32_t k)
{
    uint64_t values = 3 * (uint64_t)tau + (uint64_t)k * n + (uint64_t)k * tau;
    if (codec == STM_CODEC_PAPER)
        return 4 * values;
    return 8 * (3 + 2 * (uint64_t)k) + (uint64_t)((bits + 7) / 8) * values;
}

/* Uniform quantizer of one run: codes[i] = round((v - min) / step), v replaced by
 * min + code * step in float32 as the decoder computes it. */
static void quantize_run(float *values, size_t count, size_t stride, uint32_t bits,
                         uint32_t *codes, float *min_step)
{
    size_t i;
    float lo = values[0], hi = values[0], step;
    double levels = (double)((1u << bits) - 1u);
    for (i = 1; i < count; i++) {
        float v = values[i * stride];
        lo = v < lo ? v : lo;
        hi = v > hi ? v : hi;
    }
    step = (float)(((double)hi - (double)lo) / levels);
    if (!(step > 0.0f) || !isfinite(step))
        step = 0.0f;
    min_step[0] = lo;
    min_step[1] = step;
    for (i = 0; i < count; i++) {
        float *v = &values[i * stride];
        double q = step > 0.0f ? floor(((double)*v - lo) / step + 0.5) : 0.0;
        if (q < 0)
            q = 0;
        if (q > levels)
            q = levels;
        codes[i] = (uint32_t)q;
        *v = lo + (float)codes[i] * step;
    }
}

stm_status stm__quantize_basis(const stm__mem *mem, stm__pca_group *g, uint32_t bits,
                               stm__quant_group *q)
{
    uint32_t a, j;
    size_t values = 3 * (size_t)g->tau + (size_t)g->k * g->n + (size_t)g->k * g->tau;
    q->codes = (uint32_t *)stm__alloc_array(mem, values + 1, sizeof(uint32_t));
    q->min_step = (float *)stm__alloc_array(mem, 2 * (3 + 2 * (size_t)g->k), sizeof(float));
    if (!q->codes || !q->min_step) {
        stm__quant_group_free(mem, q);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    for (a = 0; a < 3; a++)
        quantize_run(g->centre + a, g->tau, 3, bits, q->codes + (size_t)a * g->tau,
                     q->min_step + 2 * a);
    for (j = 0; j < g->k; j++)
        quantize_run(g->score + (size_t)j * g->n, g->n, 1, bits,
                     q->codes + 3 * (size_t)g->tau + (size_t)j * g->n,
                     q->min_step + 2 * (3 + j));
    return STM_OK;
}

void stm__quantize_coeff(stm__pca_group *g, uint32_t bits, stm__quant_group *q)
{
    uint32_t j;
    size_t base = 3 * (size_t)g->tau + (size_t)g->k * g->n;
    for (j = 0; j < g->k; j++)
        quantize_run(g->coeff + j, g->tau, g->k, bits,
                     q->codes + base + (size_t)j * g->tau, q->min_step + 2 * (3 + g->k + j));
}

void stm__quant_group_free(const stm__mem *mem, stm__quant_group *q)
{
    stm__free(mem, q->codes);
    stm__free(mem, q->min_step);
    q->codes = NULL;
    q->min_step = NULL;
}

/* Feeds floats to the deflater as little-endian bytes, through a small buffer. */
static stm_status put_floats(stm__deflater *d, const float *v, size_t count)
{
    uint8_t tmp[4096];
    size_t i = 0;
    if (stm__host_is_little_endian())
        return stm__deflate_piece(d, v, count * sizeof(float));
    while (i < count) {
        size_t n = 0;
        stm_status st;
        for (; i < count && n + 4 <= sizeof(tmp); i++, n += 4)
            stm__put_f32(tmp + n, v[i]);
        st = stm__deflate_piece(d, tmp, n);
        if (st != STM_OK)
            return st;
    }
    return STM_OK;
}

static stm_status put_run(stm__deflater *d, const float *min_step, const uint32_t *codes,
                          size_t count, uint32_t bytes)
{
    uint8_t tmp[4096];
    size_t i = 0;
    stm_status st;
    stm__put_f32(tmp, min_step[0]);
    stm__put_f32(tmp + 4, min_step[1]);
    st = stm__deflate_piece(d, tmp, 8);
    while (st == STM_OK && i < count) {
        size_t n = 0;
        for (; i < count && n + bytes <= sizeof(tmp); i++, n += bytes) {
            uint32_t c = codes[i], b;
            for (b = 0; b < bytes; b++)
                tmp[n + b] = (uint8_t)(c >> (8 * b));
        }
        st = stm__deflate_piece(d, tmp, n);
    }
    return st;
}

stm_status stm__payload_encode(const stm__mem *mem, uint32_t codec, uint32_t bits,
                               const stm__pca_group *groups, const stm__quant_group *quant,
                               uint32_t num_groups, int level, stm__buf *out,
                               uint64_t *raw_size, char *detail)
{
    stm__deflater d;
    uint64_t expect = 0;
    uint32_t g;
    stm_status st;
    for (g = 0; g < num_groups; g++)
        expect += stm__payload_group_size(codec, bits, groups[g].n, groups[g].tau,
                                          groups[g].k);
    st = stm__deflate_begin(&d, mem, out, level, expect < SIZE_MAX ? (size_t)expect : 0);
    if (st != STM_OK)
        return stm__fail(detail, st, "out of memory (zlib)");
    for (g = 0; st == STM_OK && g < num_groups; g++) {
        const stm__pca_group *p = &groups[g];
        if (codec == STM_CODEC_PAPER) {
            st = put_floats(&d, p->centre, 3 * (size_t)p->tau);
            if (st == STM_OK)
                st = put_floats(&d, p->score, (size_t)p->k * p->n);
            if (st == STM_OK)
                st = put_floats(&d, p->coeff, (size_t)p->k * p->tau);
        } else {
            const stm__quant_group *q = &quant[g];
            uint32_t bytes = (bits + 7) / 8, r, runs = 3 + 2 * p->k;
            size_t pos = 0;
            for (r = 0; st == STM_OK && r < runs; r++) {
                size_t len = r < 3 ? p->tau : r < 3 + p->k ? p->n : p->tau;
                st = put_run(&d, q->min_step + 2 * r, q->codes + pos, len, bytes);
                pos += len;
            }
        }
    }
    if (st != STM_OK) {
        stm__deflate_discard(&d);
        return stm__fail(detail, st, "out of memory (zlib)");
    }
    st = stm__deflate_end(&d);
    if (st != STM_OK)
        return stm__fail(detail, st, "out of memory (zlib)");
    *raw_size = d.raw_size;
    return STM_OK;
}

static void get_floats(float *dst, const uint8_t *src, size_t count)
{
    size_t i;
    if (stm__host_is_little_endian()) {
        memcpy(dst, src, count * sizeof(float));
        return;
    }
    for (i = 0; i < count; i++)
        dst[i] = stm__get_f32(src + 4 * i);
}

/* Decodes one run of codes into dst[i * stride]. */
static int get_run(float *dst, size_t stride, const uint8_t *src, size_t count,
                   uint32_t bytes, uint32_t bits)
{
    float lo = stm__get_f32(src), step = stm__get_f32(src + 4);
    size_t i;
    uint32_t limit = (1u << bits) - 1u;
    src += 8;
    if (!isfinite(lo) || !isfinite(step))
        return 0;
    for (i = 0; i < count; i++, src += bytes) {
        uint32_t c = src[0];
        if (bytes > 1)
            c |= (uint32_t)src[1] << 8;
        if (bytes > 2)
            c |= (uint32_t)src[2] << 16;
        if (c > limit)
            return 0;
        dst[i * stride] = lo + (float)c * step;
    }
    return 1;
}

stm_status stm__payload_decode(const stm__mem *mem, const stm__segment *seg,
                               stm__pca_group *groups, stm__buf *scratch, char *detail)
{
    uint64_t expect = 0;
    uint32_t g, tau = seg->num_frames, bits = seg->quant_bits;
    const uint8_t *p;
    stm_status st;
    if (seg->codec != STM_CODEC_PAPER && seg->codec != STM_CODEC_QUANTIZED)
        return stm__fail(detail, STM_ERROR_UNSUPPORTED,
                         "segment %u uses payload codec %u, unknown to this version",
                         seg->index, seg->codec);
    if (seg->codec == STM_CODEC_QUANTIZED ? (bits < 1 || bits > 24) : bits != 0)
        return stm__fail(detail, STM_ERROR_CORRUPT, "segment %u: invalid quantization bits %u",
                         seg->index, bits);
    for (g = 0; g < seg->num_groups; g++)
        expect += stm__payload_group_size(seg->codec, bits, 3 * seg->groups[g].num_vertices,
                                          tau, seg->groups[g].components);
    if (expect != seg->payload_raw_size || expect > SIZE_MAX)
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "segment %u: payload size %llu does not match its groups (%llu)",
                         seg->index, (unsigned long long)seg->payload_raw_size,
                         (unsigned long long)expect);
    scratch->size = 0;
    if (!stm__buf_reserve(scratch, (size_t)expect))
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (payload)");
    st = stm__inflate_exact(mem, seg->payload, (size_t)seg->payload_size, scratch->data,
                            (size_t)expect);
    if (st != STM_OK)
        return stm__fail(detail, st, "segment %u: the payload does not inflate", seg->index);
    memset(groups, 0, sizeof(*groups) * seg->num_groups);
    p = scratch->data;
    for (g = 0; g < seg->num_groups; g++) {
        uint32_t n = 3 * seg->groups[g].num_vertices, k = seg->groups[g].components;
        stm__pca_group *pg = &groups[g];
        st = stm__pca_group_alloc(mem, pg, n, tau, k);
        if (st != STM_OK)
            goto fail;
        if (seg->codec == STM_CODEC_PAPER) {
            get_floats(pg->centre, p, 3 * (size_t)tau);
            p += 12 * (size_t)tau;
            get_floats(pg->score, p, (size_t)k * n);
            p += 4 * (size_t)k * n;
            get_floats(pg->coeff, p, (size_t)k * tau);
            p += 4 * (size_t)k * tau;
        } else {
            uint32_t bytes = (bits + 7) / 8, a, j;
            int ok = 1;
            for (a = 0; ok && a < 3; a++, p += 8 + (size_t)bytes * tau)
                ok = get_run(pg->centre + a, 3, p, tau, bytes, bits);
            for (j = 0; ok && j < k; j++, p += 8 + (size_t)bytes * n)
                ok = get_run(pg->score + (size_t)j * n, 1, p, n, bytes, bits);
            for (j = 0; ok && j < k; j++, p += 8 + (size_t)bytes * tau)
                ok = get_run(pg->coeff + j, k, p, tau, bytes, bits);
            if (!ok) {
                st = stm__fail(detail, STM_ERROR_CORRUPT,
                               "segment %u: invalid quantized values", seg->index);
                g++;
                goto fail;
            }
        }
    }
    return STM_OK;
fail:
    while (g-- > 0)
        stm__pca_group_free(mem, &groups[g]);
    if (st == STM_ERROR_OUT_OF_MEMORY)
        stm__fail(detail, st, "out of memory (segment %u)", seg->index);
    return st;
}
