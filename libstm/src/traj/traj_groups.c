/*
 * traj_groups.c - vertex groups for codec 3 in long blocks (traj.h, docs/codec.md).
 *
 * A PCA per spatial group fits each part of the body with fewer components than one
 * PCA of the whole mesh needs.  The groups come from k-means of the vertex
 * trajectories: vertices that are near each other and move together fall in one
 * group.  To keep it cheap the trajectories are subsampled to at most 16 frames.
 * Seeds are chosen farthest-first from vertex 0 and at most 10 Lloyd iterations follow;
 * everything is deterministic.  Empty groups are dropped.
 */
#include "traj/traj.h"

#include <math.h>

#define MAX_SAMPLE_FRAMES 16
#define ITERATIONS 10

stm_status stm__traj_kmeans(const stm__mem *mem, const stm__frames_view *view, uint32_t G,
                            uint32_t *labels, uint32_t *num_groups)
{
    uint32_t V = view->num_vertices, tau = view->tau, step, ns, d, v, g, it, s;
    float *feat = NULL, *centf = NULL;
    double *cent = NULL, *sum = NULL, *dist = NULL;
    uint32_t *count = NULL, *remap = NULL;
    stm_status st = STM_OK;
    if (G > V)
        G = V;
    if (G <= 1) {
        for (v = 0; v < V; v++)
            labels[v] = 0;
        *num_groups = 1;
        return STM_OK;
    }
    step = (tau + MAX_SAMPLE_FRAMES - 1) / MAX_SAMPLE_FRAMES;
    ns = (tau + step - 1) / step;
    d = 3 * ns;
    feat = (float *)stm__alloc_array(mem, (size_t)V * d, sizeof(float));
    cent = (double *)stm__alloc_array(mem, (size_t)G * d, sizeof(double));
    centf = (float *)stm__alloc_array(mem, (size_t)G * d, sizeof(float));
    sum = (double *)stm__alloc_array(mem, (size_t)G * d, sizeof(double));
    dist = (double *)stm__alloc_array(mem, V, sizeof(double));
    count = (uint32_t *)stm__alloc_array(mem, G, sizeof(uint32_t));
    remap = (uint32_t *)stm__alloc_array(mem, G, sizeof(uint32_t));
    if (!feat || !cent || !centf || !sum || !dist || !count || !remap) {
        st = STM_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    for (s = 0; s < ns; s++) {
        const float *fr = view->frames + (size_t)(s * step) * view->stride;
        for (v = 0; v < V; v++)
            memcpy(feat + (size_t)v * d + 3 * s, fr + 3 * (size_t)v, 3 * sizeof(float));
    }
    /* Farthest-first seeds. */
    for (v = 0; v < V; v++)
        dist[v] = HUGE_VAL;
    {
        uint32_t pick = 0;
        for (g = 0; g < G; g++) {
            uint32_t best = 0;
            for (s = 0; s < d; s++)
                cent[(size_t)g * d + s] = feat[(size_t)pick * d + s];
            for (v = 0; v < V; v++) {
                double e = 0;
                for (s = 0; s < d; s++) {
                    double x = feat[(size_t)v * d + s] - cent[(size_t)g * d + s];
                    e += x * x;
                }
                if (e < dist[v])
                    dist[v] = e;
                if (dist[v] > dist[best])
                    best = v;
            }
            pick = best;
        }
    }
    for (it = 0; it < ITERATIONS; it++) {
        int changed = 0;
        for (g = 0; g < G; g++)
            for (s = 0; s < d; s++)
                centf[(size_t)g * d + s] = (float)cent[(size_t)g * d + s];
        for (v = 0; v < V; v++) {
            const float *x = feat + (size_t)v * d;
            uint32_t best = 0;
            float bd = HUGE_VALF;
            for (g = 0; g < G; g++) {
                const float *c = centf + (size_t)g * d;
                float e = 0;
                for (s = 0; s < d; s++)
                    e += (x[s] - c[s]) * (x[s] - c[s]);
                if (e < bd) {
                    bd = e;
                    best = g;
                }
            }
            if (it == 0 || labels[v] != best)
                changed = 1;
            labels[v] = best;
        }
        if (!changed)
            break;
        memset(sum, 0, (size_t)G * d * sizeof(double));
        memset(count, 0, G * sizeof(uint32_t));
        for (v = 0; v < V; v++) {
            count[labels[v]]++;
            for (s = 0; s < d; s++)
                sum[(size_t)labels[v] * d + s] += feat[(size_t)v * d + s];
        }
        for (g = 0; g < G; g++)
            if (count[g])
                for (s = 0; s < d; s++)
                    cent[(size_t)g * d + s] = sum[(size_t)g * d + s] / count[g];
    }
    /* Drop empty groups, keeping the order of the rest. */
    memset(count, 0, G * sizeof(uint32_t));
    for (v = 0; v < V; v++)
        count[labels[v]]++;
    *num_groups = 0;
    for (g = 0; g < G; g++)
        remap[g] = count[g] ? (*num_groups)++ : 0;
    for (v = 0; v < V; v++)
        labels[v] = remap[labels[v]];
done:
    stm__free(mem, feat);
    stm__free(mem, centf);
    stm__free(mem, cent);
    stm__free(mem, sum);
    stm__free(mem, dist);
    stm__free(mem, count);
    stm__free(mem, remap);
    return st;
}
