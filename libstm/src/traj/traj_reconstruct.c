/*
 * traj_reconstruct.c - codec 3's reconstruction of one frame of one vertex group
 * (traj.h).  The decoder and the encoder's error-bounded mode both call it, so the
 * floats the encoder corrects are the floats every decoder produces: the sum runs in
 * increasing component order, in float32, without contraction into fused
 * multiply-adds (-ffp-contract=off, libstm/CMakeLists.txt), one element at a time;
 * vectorising across vertices does not change any element's operations.
 *
 * Work is V_g x 3 x k multiply-adds per frame, in chunks of STM__TRAJ_CHUNK vertices
 * so that the planar accumulators and the coefficient rows stay in cache.
 */
#include "traj/traj.h"

static void accumulate(const float *restrict coeff, size_t stride, uint32_t k,
                       const float *restrict bx, const float *restrict by,
                       const float *restrict bz, uint32_t count, float *restrict x,
                       float *restrict y, float *restrict z)
{
    uint32_t j, v;
    for (j = 0; j < k; j++) {
        const float *restrict c = coeff + (size_t)j * stride;
        const float wx = bx[j], wy = by[j], wz = bz[j];
        for (v = 0; v < count; v++) {
            const float cv = c[v];
            x[v] += cv * wx;
            y[v] += cv * wy;
            z[v] += cv * wz;
        }
    }
}

void stm__traj_reconstruct(const stm__traj_group *g, uint32_t t, float *rows, float *scratch)
{
    const uint32_t k = g->k, nv = g->num_vertices;
    const float *bx = g->basis + (size_t)(3 * t) * k;
    const float *by = bx + k, *bz = by + k;
    const float mx = g->mean[3 * (size_t)t], my = g->mean[3 * (size_t)t + 1],
                mz = g->mean[3 * (size_t)t + 2];
    float *x = scratch, *y = scratch + STM__TRAJ_CHUNK, *z = scratch + 2 * STM__TRAJ_CHUNK;
    uint32_t v0, v, count;
    for (v0 = 0; v0 < nv; v0 += count) {
        count = nv - v0 < STM__TRAJ_CHUNK ? nv - v0 : STM__TRAJ_CHUNK;
        for (v = 0; v < count; v++) {
            x[v] = mx;
            y[v] = my;
            z[v] = mz;
        }
        accumulate(g->coeff + v0, nv, k, bx, by, bz, count, x, y, z);
        for (v = 0; v < count; v++) {
            float *r = rows + 3 * (size_t)(v0 + v);
            r[0] = x[v];
            r[1] = y[v];
            r[2] = z[v];
        }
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

void stm__traj_group_free(const stm__mem *mem, stm__traj_group *g)
{
    stm__free(mem, g->mean);
    stm__free(mem, g->basis);
    stm__free(mem, g->coeff);
    memset(g, 0, sizeof(*g));
}
