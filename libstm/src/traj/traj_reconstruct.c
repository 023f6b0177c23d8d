/*
 * traj_reconstruct.c - codec 3's reconstruction of one frame of one vertex group
 * (traj.h).  The decoder and the encoder's error-bounded mode both call it, so the
 * floats the encoder corrects are the floats every decoder produces.
 *
 * Fixed summation order: every coordinate is mean + c_0 w_0 + c_1 w_1 + ... summed in
 * increasing component order, in float32, each product rounded before its addition
 * (no fused multiply-adds: -ffp-contract=off for the whole library,
 * libstm/CMakeLists.txt).  The kernel vectorises across vertices only: STM__RECON_LANES
 * vertices' accumulators stay in registers while the k components stream past, which
 * changes no element's sequence of operations, so any vector width (SSE2, AVX2, none)
 * gives the same bits.  Issue 18: the sum is never reordered, split or handed to BLAS.
 *
 * Work is V_g x 3 x k multiply-adds per frame.  The coefficient columns are read once
 * per block of lanes (the lanes of one component are contiguous); the accumulators
 * are written once, straight to the caller's frame (vertex-major xyz, at the group's
 * vertex ids when the segment has several groups).  A column held as int8 or int16
 * integers (traj.h) is converted and scaled by the step as it is read: (float)q is
 * exact and the product one rounding, the float the decoder would have stored, so the
 * narrow forms change traffic, not bits.
 */
#include "traj/traj.h"

/* STM_PORTABLE_KERNELS (a build option): no x86 intrinsics and no AVX2 kernel, so that
 * an x86 build runs the path of machines without SSE2 (ARM, say): GCC and Clang vector
 * extensions, or plain C with other compilers.  scripts/sanitize.sh portable builds
 * and tests it. */
#if (defined(__x86_64__) || defined(__i386__)) && !defined(STM_PORTABLE_KERNELS)
#define STM__RECON_X86 1
#include <immintrin.h>
#endif

/* Vertices per register block: 8 floats per axis, 24 accumulators (6 SSE or 3 AVX
 * registers). */
#define STM__RECON_LANES 8

/* Where column j's values for vertices v0.. are, and in which form (traj.h): the
 * start and width of every column, resolved once per call for up to STM__RECON_COLS
 * columns (the loop over blocks then reads them from the stack), from the group
 * beyond that. */
#define STM__RECON_COLS 64
typedef struct stm__cols {
    const unsigned char *data; /* col_data, or the floats coeff */
    const uint8_t *width;      /* NULL: float columns of `stride` values */
    const size_t *offset;
    size_t stride;
    float step;
    const unsigned char *start[STM__RECON_COLS];
    unsigned char w[STM__RECON_COLS];
    /* Every column float, column j at fbase + j * stride (the small groups, which
     * stay in cache): the kernels then take their plain float loop. */
    const float *fbase;
} stm__cols;

static const unsigned char *col_at(const stm__cols *c, uint32_t j, size_t v0, unsigned *w)
{
    if (j < STM__RECON_COLS) {
        *w = c->w[j];
        return c->start[j] + v0 * c->w[j];
    }
    if (!c->width) {
        *w = 4;
        return c->data + ((size_t)j * c->stride + v0) * sizeof(float);
    }
    *w = c->width[j];
    return c->data + c->offset[j] + v0 * c->width[j];
}

/* Value i of a column at p of width w. */
static float col_value(const unsigned char *p, unsigned w, size_t i, float step)
{
    if (w == 1) {
        int8_t q;
        memcpy(&q, p + i, 1);
        return (float)q * step;
    }
    if (w == 2) {
        int16_t q;
        memcpy(&q, p + 2 * i, 2);
        return (float)q * step;
    }
    {
        float f;
        memcpy(&f, p + 4 * i, 4);
        return f;
    }
}

/* One block of exactly STM__RECON_LANES vertices. */
#if defined(__GNUC__) || defined(__clang__)
/* GCC and Clang vector extensions: two 4-float vectors per axis, in registers for the
 * whole loop over components; element i of a vector is lane i's own sum. */
typedef float stm__v4 __attribute__((vector_size(16)));
typedef int8_t stm__v4i8 __attribute__((vector_size(4)));
typedef int16_t stm__v4i16 __attribute__((vector_size(8)));

/* Four values of a column as floats: converted and scaled lane by lane (SSE2:
 * sign-extended by unpacking and an arithmetic shift, which GCC does not find for a
 * generic vector conversion from 8-bit lanes). */
static stm__v4 load4(const unsigned char *p, unsigned w, float step)
{
    stm__v4 v;
#if defined(__SSE2__) && defined(STM__RECON_X86)
    if (w <= 2) {
        __m128i q;
        if (w == 1) {
            int32_t bits;
            memcpy(&bits, p, 4);
            q = _mm_cvtsi32_si128(bits);
            q = _mm_unpacklo_epi8(q, q);
            q = _mm_srai_epi32(_mm_unpacklo_epi16(q, q), 24);
        } else {
            q = _mm_loadl_epi64((const __m128i *)(const void *)p);
            q = _mm_srai_epi32(_mm_unpacklo_epi16(q, q), 16);
        }
        {
            const __m128 f = _mm_mul_ps(_mm_cvtepi32_ps(q), _mm_set1_ps(step));
            memcpy(&v, &f, sizeof(v));
        }
        return v;
    }
#else
    if (w == 1) {
        stm__v4i8 q;
        memcpy(&q, p, sizeof(q));
        return __builtin_convertvector(q, stm__v4) * (stm__v4){step, step, step, step};
    }
    if (w == 2) {
        stm__v4i16 q;
        memcpy(&q, p, sizeof(q));
        return __builtin_convertvector(q, stm__v4) * (stm__v4){step, step, step, step};
    }
#endif
    memcpy(&v, p, sizeof(v));
    return v;
}

static void block_full(const stm__cols *cols, size_t v0, uint32_t k,
                       const float *restrict bx, const float *restrict by,
                       const float *restrict bz, float mx, float my, float mz,
                       float *restrict out /* 3 * STM__RECON_LANES, planar */)
{
    stm__v4 x0 = {mx, mx, mx, mx}, x1 = x0, y0 = {my, my, my, my}, y1 = y0,
            z0 = {mz, mz, mz, mz}, z1 = z0;
    uint32_t j;
    for (j = 0; j < k; j++) {
        stm__v4 c0, c1;
        const stm__v4 wx = {bx[j], bx[j], bx[j], bx[j]}, wy = {by[j], by[j], by[j], by[j]},
                      wz = {bz[j], bz[j], bz[j], bz[j]};
        if (cols->fbase) {
            const float *f = cols->fbase + (size_t)j * cols->stride + v0;
            memcpy(&c0, f, sizeof(c0));
            memcpy(&c1, f + 4, sizeof(c1));
        } else {
            unsigned w;
            const unsigned char *c = col_at(cols, j, v0, &w);
            c0 = load4(c, w, cols->step);
            c1 = load4(c + 4 * w, w, cols->step);
        }
        x0 += c0 * wx;
        x1 += c1 * wx;
        y0 += c0 * wy;
        y1 += c1 * wy;
        z0 += c0 * wz;
        z1 += c1 * wz;
    }
    memcpy(out, &x0, sizeof(x0));
    memcpy(out + 4, &x1, sizeof(x1));
    memcpy(out + 8, &y0, sizeof(y0));
    memcpy(out + 12, &y1, sizeof(y1));
    memcpy(out + 16, &z0, sizeof(z0));
    memcpy(out + 20, &z1, sizeof(z1));
}
#else
static void block_full(const stm__cols *cols, size_t v0, uint32_t k,
                       const float *restrict bx, const float *restrict by,
                       const float *restrict bz, float mx, float my, float mz,
                       float *restrict out /* 3 * STM__RECON_LANES, planar */)
{
    float x[STM__RECON_LANES], y[STM__RECON_LANES], z[STM__RECON_LANES];
    uint32_t i, j;
    for (i = 0; i < STM__RECON_LANES; i++) {
        x[i] = mx;
        y[i] = my;
        z[i] = mz;
    }
    for (j = 0; j < k; j++) {
        unsigned w;
        const unsigned char *c = col_at(cols, j, v0, &w);
        const float wx = bx[j], wy = by[j], wz = bz[j];
        for (i = 0; i < STM__RECON_LANES; i++) {
            const float ci = col_value(c, w, i, cols->step);
            x[i] += ci * wx;
            y[i] += ci * wy;
            z[i] += ci * wz;
        }
    }
    for (i = 0; i < STM__RECON_LANES; i++) {
        out[i] = x[i];
        out[STM__RECON_LANES + i] = y[i];
        out[2 * STM__RECON_LANES + i] = z[i];
    }
}
#endif

#if defined(STM__RECON_X86) && (defined(__GNUC__) || defined(__clang__))
#define STM__RECON_AVX2 1
/* With AVX2 (chosen at run time, stm__traj_reconstruct): 2 * STM__RECON_LANES
 * vertices, two 8-float vectors per axis.  The target attribute enables no FMA, and
 * -ffp-contract=off would forbid contraction anyway: the same operations as
 * block_full, twice as many lanes. */
typedef float stm__v8 __attribute__((vector_size(32)));

__attribute__((target("avx2"))) static stm__v8 load8(const unsigned char *p, unsigned w,
                                                     float step)
{
    stm__v8 v;
    if (w <= 2) {
        const __m256i q = w == 1 ? _mm256_cvtepi8_epi32(_mm_loadl_epi64((const __m128i *)(const void *)p))
                                 : _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)(const void *)p));
        const __m256 f = _mm256_mul_ps(_mm256_cvtepi32_ps(q), _mm256_set1_ps(step));
        memcpy(&v, &f, sizeof(v));
        return v;
    }
    memcpy(&v, p, sizeof(v));
    return v;
}

__attribute__((target("avx2"))) static void
block_avx2(const stm__cols *cols, size_t v0, uint32_t k, const float *restrict bx,
           const float *restrict by, const float *restrict bz, float mx, float my, float mz,
           float *restrict out /* 6 * STM__RECON_LANES, planar */)
{
    stm__v8 x0 = {mx, mx, mx, mx, mx, mx, mx, mx}, x1 = x0,
            y0 = {my, my, my, my, my, my, my, my}, y1 = y0,
            z0 = {mz, mz, mz, mz, mz, mz, mz, mz}, z1 = z0;
    uint32_t j;
    for (j = 0; j < k; j++) {
        stm__v8 c0, c1;
        const stm__v8 wx = {bx[j], bx[j], bx[j], bx[j], bx[j], bx[j], bx[j], bx[j]},
                      wy = {by[j], by[j], by[j], by[j], by[j], by[j], by[j], by[j]},
                      wz = {bz[j], bz[j], bz[j], bz[j], bz[j], bz[j], bz[j], bz[j]};
        if (cols->fbase) {
            const float *f = cols->fbase + (size_t)j * cols->stride + v0;
            memcpy(&c0, f, sizeof(c0));
            memcpy(&c1, f + 8, sizeof(c1));
        } else {
            unsigned w;
            const unsigned char *c = col_at(cols, j, v0, &w);
            c0 = load8(c, w, cols->step);
            c1 = load8(c + 8 * w, w, cols->step);
        }
        x0 += c0 * wx;
        x1 += c1 * wx;
        y0 += c0 * wy;
        y1 += c1 * wy;
        z0 += c0 * wz;
        z1 += c1 * wz;
    }
    memcpy(out, &x0, sizeof(x0));
    memcpy(out + 8, &x1, sizeof(x1));
    memcpy(out + 16, &y0, sizeof(y0));
    memcpy(out + 24, &y1, sizeof(y1));
    memcpy(out + 32, &z0, sizeof(z0));
    memcpy(out + 40, &z1, sizeof(z1));
}
#endif

/* The last block of `count` < STM__RECON_LANES vertices: the same operations, one lane at
 * a time. */
static void block_tail(const stm__cols *cols, size_t v0, uint32_t k, const float *bx,
                       const float *by, const float *bz, float mx, float my, float mz,
                       uint32_t count, float *out)
{
    uint32_t i, j;
    for (i = 0; i < count; i++) {
        float x = mx, y = my, z = mz;
        for (j = 0; j < k; j++) {
            unsigned w;
            const unsigned char *p = col_at(cols, j, v0, &w);
            const float c = col_value(p, w, i, cols->step);
            x += c * bx[j];
            y += c * by[j];
            z += c * bz[j];
        }
        out[i] = x;
        out[STM__RECON_LANES + i] = y;
        out[2 * STM__RECON_LANES + i] = z;
    }
}

/* Writes a planar block of `count` vertices (x at block[i], y at block[lanes + i], z at
 * block[2 lanes + i]) to the frame. */
static void store_block(const float *block, uint32_t lanes, uint32_t count, uint32_t v0,
                        const uint32_t *verts, float *frame)
{
    uint32_t i;
    for (i = 0; i < count; i++) {
        float *r = frame + 3 * (size_t)(verts ? verts[v0 + i] : v0 + i);
        r[0] = block[i];
        r[1] = block[lanes + i];
        r[2] = block[2 * lanes + i];
    }
}

void stm__traj_reconstruct(const stm__traj_group *g, uint32_t t, const uint32_t *verts,
                           float *frame)
{
    stm__traj_reconstruct_range(g, t, 0, g->num_vertices, verts, frame);
}

void stm__traj_reconstruct_range(const stm__traj_group *g, uint32_t t, uint32_t begin,
                                 uint32_t end, const uint32_t *verts, float *frame)
{
    const uint32_t k = g->k, nv = end;
    const float *bx = g->basis + (size_t)(3 * t) * k;
    const float *by = bx + k, *bz = by + k;
    const float mx = g->mean[3 * (size_t)t], my = g->mean[3 * (size_t)t + 1],
                mz = g->mean[3 * (size_t)t + 2];
    stm__cols cols;
    float block[6 * STM__RECON_LANES];
    uint32_t v0 = begin;
    cols.data = g->col_width ? g->col_data : (const unsigned char *)g->coeff;
    cols.width = g->col_width;
    cols.offset = g->col_offset;
    cols.stride = g->num_vertices;
    cols.step = g->col_step;
    cols.fbase = g->col_width ? NULL : g->coeff;
    if (g->col_width) {
        /* All 4 bytes wide: the offsets are j * V_g * 4 (no padding between float
         * columns), the float layout. */
        uint32_t j, all = 1;
        for (j = 0; j < k; j++)
            all &= g->col_width[j] == 4 && g->col_offset[j] == (size_t)j * g->num_vertices * 4;
        if (all)
            cols.fbase = (const float *)(const void *)g->col_data;
    }
    {
        uint32_t j;
        for (j = 0; j < k && j < STM__RECON_COLS; j++) {
            cols.w[j] = (unsigned char)(cols.width ? cols.width[j] : 4);
            cols.start[j] = cols.width ? cols.data + cols.offset[j]
                                       : cols.data + (size_t)j * cols.stride * sizeof(float);
        }
    }
#ifdef STM__RECON_AVX2
    if (__builtin_cpu_supports("avx2"))
        for (; nv - v0 >= 2 * STM__RECON_LANES; v0 += 2 * STM__RECON_LANES) {
            block_avx2(&cols, v0, k, bx, by, bz, mx, my, mz, block);
            store_block(block, 2 * STM__RECON_LANES, 2 * STM__RECON_LANES, v0, verts, frame);
        }
#endif
    for (; nv - v0 >= STM__RECON_LANES; v0 += STM__RECON_LANES) {
        block_full(&cols, v0, k, bx, by, bz, mx, my, mz, block);
        store_block(block, STM__RECON_LANES, STM__RECON_LANES, v0, verts, frame);
    }
    if (v0 < nv) {
        block_tail(&cols, v0, k, bx, by, bz, mx, my, mz, nv - v0, block);
        store_block(block, STM__RECON_LANES, nv - v0, v0, verts, frame);
    }
}

stm_status stm__traj_group_alloc(const stm__mem *mem, stm__traj_group *g, uint32_t nv,
                                 uint32_t tau, uint32_t k)
{
    memset(g, 0, sizeof(*g));
    g->num_vertices = nv;
    g->tau = tau;
    g->k = k;
    g->mean = (float *)stm__alloc_array(mem, 3 * (size_t)tau, sizeof(float));
    g->basis = (float *)stm__alloc_array(mem, 3 * (size_t)tau * k + 1, sizeof(float));
    g->coeff = (float *)stm__alloc_array(mem, (size_t)k * nv + 1, sizeof(float));
    if (!g->mean || !g->basis || !g->coeff) {
        stm__traj_group_free(mem, g);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    return STM_OK;
}

stm_status stm__traj_group_alloc_cols(const stm__mem *mem, stm__traj_group *g, uint32_t nv,
                                      uint32_t tau, uint32_t k, const uint8_t *width,
                                      float step)
{
    size_t bytes = 0;
    uint32_t j;
    memset(g, 0, sizeof(*g));
    g->num_vertices = nv;
    g->tau = tau;
    g->k = k;
    g->col_step = step;
    g->mean = (float *)stm__alloc_array(mem, 3 * (size_t)tau, sizeof(float));
    g->basis = (float *)stm__alloc_array(mem, 3 * (size_t)tau * k + 1, sizeof(float));
    g->col_width = (uint8_t *)stm__alloc_array(mem, (size_t)k + 1, 1);
    g->col_offset = (size_t *)stm__alloc_array(mem, (size_t)k + 1, sizeof(size_t));
    if (!g->mean || !g->basis || !g->col_width || !g->col_offset) {
        stm__traj_group_free(mem, g);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    for (j = 0; j < k; j++) {
        g->col_width[j] = width[j];
        bytes = (bytes + 3) & ~(size_t)3; /* float columns 4-aligned */
        g->col_offset[j] = bytes;
        if (nv > (SIZE_MAX - bytes) / 4) {
            stm__traj_group_free(mem, g);
            return STM_ERROR_OUT_OF_MEMORY;
        }
        bytes += (size_t)nv * width[j];
    }
    g->col_data = (unsigned char *)stm__alloc(mem, bytes + 1);
    if (!g->col_data) {
        stm__traj_group_free(mem, g);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    return STM_OK;
}

void stm__traj_group_free(const stm__mem *mem, stm__traj_group *g)
{
    stm__free(mem, g->mean);
    stm__free(mem, g->basis);
    stm__free(mem, g->coeff);
    stm__free(mem, g->col_data);
    stm__free(mem, g->col_width);
    stm__free(mem, g->col_offset);
    memset(g, 0, sizeof(*g));
}
