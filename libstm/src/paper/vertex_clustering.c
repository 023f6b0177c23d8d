/*
 * vertex_clustering.c - Section 4.2.1, the initial vertex clustering over the frames
 * of the initial temporal cut (Fig. 4 I-III):
 *   1. the Maximal Edge-length Change (MEC) of every edge over |tau_init| frames;
 *   2. an exponential distribution fitted to the MECs; the edges below its inverse
 *      CDF at rho are rigid, and vertices on a rigid edge are rigid;
 *   3. rigid vertices joined by rigid edges form the rigid regions, the first clusters;
 *   4. deformed vertices join, repeatedly, the neighbouring cluster with the most
 *      similar trajectory, and the cluster centres are updated, until every vertex
 *      belongs to a cluster.
 *
 * Choices (docs/segmentation.md):
 *  - The MEC of an edge is (max_t len - min_t len) / mean_t len: relative, so that
 *    small edges of finely sampled regions are judged like large ones.
 *  - The exponential fit is the maximum-likelihood one (rate = 1 / mean MEC); the
 *    threshold is -mean * ln(1 - rho).
 *  - Rigid regions are connected through rigid edges only (an edge between two rigid
 *    vertices may itself deform, across a joint).
 *  - A trajectory, for the similarity of step 4, is the vertex's displacement from
 *    the first frame of the block (3 (|tau_init| - 1) values), so that vertices are
 *    grouped by how they move, not where they are; a centre is the mean of its
 *    members' trajectories.  Each round assigns every vertex on the frontier using the
 *    centres of the round's start, so the result does not depend on vertex order.
 *  - A connected component without any rigid vertex grows from its lowest-numbered
 *    vertex as a cluster of its own; vertices without any edge form one cluster.
 */
#include "paper/adaptive.h"

#include <math.h>

#define NONE UINT32_MAX

static uint32_t find_root(uint32_t *parent, uint32_t v)
{
    while (parent[v] != v) {
        parent[v] = parent[parent[v]];
        v = parent[v];
    }
    return v;
}

/* Squared distance between the trajectory of v and centre c (sums / count). */
static double trajectory_distance(const stm__frames_view *view, uint32_t v, const double *sum,
                                  double count)
{
    const float *p0 = view->frames + 3 * (size_t)v;
    double acc = 0.0;
    uint32_t t, a;
    for (t = 1; t < view->tau; t++) {
        const float *p = p0 + t * view->stride;
        for (a = 0; a < 3; a++) {
            double d = ((double)p[a] - p0[a]) - sum[3 * (t - 1) + a] / count;
            acc += d * d;
        }
    }
    return acc;
}

static void add_trajectory(const stm__frames_view *view, uint32_t v, double *sum)
{
    const float *p0 = view->frames + 3 * (size_t)v;
    uint32_t t, a;
    for (t = 1; t < view->tau; t++) {
        const float *p = p0 + t * view->stride;
        for (a = 0; a < 3; a++)
            sum[3 * (t - 1) + a] += (double)p[a] - p0[a];
    }
}

stm_status stm__vertex_clustering(const stm__mem *mem, const stm__frames_view *view,
                                  const stm__graph *graph, double rho, uint32_t *cluster,
                                  uint32_t *num_clusters, char *detail)
{
    uint32_t V = view->num_vertices, tau = view->tau, v, t, k = 0, isolated = NONE;
    size_t E = graph->num_edges, e, i, dim = 3 * (size_t)(tau > 1 ? tau - 1 : 1);
    double *mec = (double *)stm__alloc_array(mem, E + 1, sizeof(double));
    uint32_t *parent = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    uint8_t *rigid = (uint8_t *)stm__calloc_array(mem, (size_t)V + 1, 1);
    uint32_t *frontier = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    uint32_t *choice = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    uint8_t *queued = (uint8_t *)stm__calloc_array(mem, (size_t)V + 1, 1);
    double *sums = NULL, *counts = NULL, mean = 0.0, threshold;
    uint32_t num_frontier = 0, next_seed = 0, capacity;
    stm_status st = STM_OK;

    if (!mec || !parent || !rigid || !frontier || !choice || !queued) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (vertex clustering)");
        goto done;
    }
    /* 1. MEC per edge (each undirected edge once: u < adj). */
    e = 0;
    for (v = 0; v < V; v++)
        for (i = graph->start[v]; i < graph->start[v + 1]; i++) {
            uint32_t u = graph->adj[i];
            double lo = HUGE_VAL, hi = 0.0, sum = 0.0;
            if (u <= v)
                continue;
            for (t = 0; t < tau; t++) {
                const float *f = view->frames + t * view->stride;
                double dx = (double)f[3 * (size_t)u] - f[3 * (size_t)v];
                double dy = (double)f[3 * (size_t)u + 1] - f[3 * (size_t)v + 1];
                double dz = (double)f[3 * (size_t)u + 2] - f[3 * (size_t)v + 2];
                double len = sqrt(dx * dx + dy * dy + dz * dz);
                lo = len < lo ? len : lo;
                hi = len > hi ? len : hi;
                sum += len;
            }
            mec[e] = sum > 0.0 ? (hi - lo) / (sum / tau) : 0.0;
            mean += mec[e];
            e++;
        }
    /* 2. Exponential fit and its inverse CDF at rho. */
    mean = E ? mean / (double)E : 0.0;
    threshold = rho >= 1.0 ? HUGE_VAL : -mean * log(1.0 - rho);
    /* 3. Rigid edges join rigid vertices into regions (union-find). */
    for (v = 0; v < V; v++)
        parent[v] = v;
    e = 0;
    for (v = 0; v < V; v++)
        for (i = graph->start[v]; i < graph->start[v + 1]; i++) {
            uint32_t u = graph->adj[i];
            if (u <= v)
                continue;
            if (mec[e] <= threshold) {
                uint32_t a = find_root(parent, u), b = find_root(parent, v);
                rigid[u] = rigid[v] = 1;
                if (a != b)
                    parent[a < b ? b : a] = a < b ? a : b;
            }
            e++;
        }
    for (v = 0; v < V; v++)
        cluster[v] = NONE;
    for (v = 0; v < V; v++)
        if (rigid[v]) {
            uint32_t r = find_root(parent, v);
            if (cluster[r] == NONE)
                cluster[r] = k++;
            cluster[v] = cluster[r];
        }
    /* 4. Growing.  Centres are kept as sums of trajectories, in an array that grows
     * when a component without rigid vertices adds a cluster. */
    capacity = k + 16;
    sums = (double *)stm__calloc_array(mem, (size_t)capacity * dim, sizeof(double));
    counts = (double *)stm__calloc_array(mem, capacity, sizeof(double));
    if (!sums || !counts) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (cluster centres)");
        goto done;
    }
    for (v = 0; v < V; v++)
        if (cluster[v] != NONE) {
            add_trajectory(view, v, sums + (size_t)cluster[v] * dim);
            counts[cluster[v]] += 1.0;
        }
    /* The first frontier: unassigned vertices with an assigned neighbour. */
    for (v = 0; v < V; v++) {
        if (cluster[v] != NONE)
            continue;
        for (i = graph->start[v]; i < graph->start[v + 1]; i++)
            if (cluster[graph->adj[i]] != NONE) {
                frontier[num_frontier++] = v;
                queued[v] = 1;
                break;
            }
    }
    for (;;) {
        uint32_t f, num_next = 0;
        if (num_frontier == 0) {
            /* A component without rigid vertices: seed its lowest vertex. */
            while (next_seed < V && (cluster[next_seed] != NONE ||
                                     graph->start[next_seed] == graph->start[next_seed + 1]))
                next_seed++;
            if (next_seed == V)
                break;
            if (k == capacity) {
                size_t cap2 = 2 * (size_t)capacity;
                double *s2 = (double *)stm__calloc_array(mem, cap2 * dim, sizeof(double));
                double *c2 = (double *)stm__calloc_array(mem, cap2, sizeof(double));
                if (!s2 || !c2) {
                    stm__free(mem, s2);
                    stm__free(mem, c2);
                    st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                                   "out of memory (cluster centres)");
                    goto done;
                }
                memcpy(s2, sums, (size_t)capacity * dim * sizeof(double));
                memcpy(c2, counts, (size_t)capacity * sizeof(double));
                stm__free(mem, sums);
                stm__free(mem, counts);
                sums = s2;
                counts = c2;
                capacity = (uint32_t)cap2;
            }
            cluster[next_seed] = k;
            add_trajectory(view, next_seed, sums + (size_t)k * dim);
            counts[k] = 1.0;
            k++;
            for (i = graph->start[next_seed]; i < graph->start[next_seed + 1]; i++) {
                uint32_t u = graph->adj[i];
                if (cluster[u] == NONE && !queued[u]) {
                    queued[u] = 1;
                    frontier[num_frontier++] = u;
                }
            }
            continue;
        }
        for (f = 0; f < num_frontier; f++) {
            uint32_t best = NONE;
            double best_d = HUGE_VAL;
            v = frontier[f];
            for (i = graph->start[v]; i < graph->start[v + 1]; i++) {
                uint32_t c = cluster[graph->adj[i]];
                double d;
                if (c == NONE || c == best)
                    continue;
                d = trajectory_distance(view, v, sums + (size_t)c * dim, counts[c]);
                if (d < best_d || (d == best_d && c < best)) {
                    best_d = d;
                    best = c;
                }
            }
            choice[f] = best;
        }
        for (f = 0; f < num_frontier; f++) {
            v = frontier[f];
            cluster[v] = choice[f];
            add_trajectory(view, v, sums + (size_t)choice[f] * dim);
            counts[choice[f]] += 1.0;
        }
        /* The next frontier: unassigned neighbours of the vertices just assigned
         * (kept in `choice`, whose entries are no longer needed). */
        for (f = 0; f < num_frontier; f++) {
            v = frontier[f];
            for (i = graph->start[v]; i < graph->start[v + 1]; i++) {
                uint32_t u = graph->adj[i];
                if (cluster[u] == NONE && !queued[u]) {
                    queued[u] = 1;
                    choice[num_next++] = u;
                }
            }
        }
        memcpy(frontier, choice, (size_t)num_next * sizeof(uint32_t));
        num_frontier = num_next;
    }
    for (v = 0; v < V; v++)
        if (cluster[v] == NONE) { /* no edge at all */
            if (isolated == NONE)
                isolated = k++;
            cluster[v] = isolated;
        }
    *num_clusters = k;
done:
    stm__free(mem, mec);
    stm__free(mem, parent);
    stm__free(mem, rigid);
    stm__free(mem, frontier);
    stm__free(mem, choice);
    stm__free(mem, queued);
    stm__free(mem, sums);
    stm__free(mem, counts);
    return st;
}
