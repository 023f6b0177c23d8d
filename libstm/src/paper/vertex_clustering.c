/*
 * vertex_clustering.c - Section 4.2.1, the initial vertex clustering over the frames
 * of the initial temporal cut (Fig. 4(I-III)), one function per step:
 *   1. edge_mec: the Maximal Edge-length Change (MEC) of every edge over |tau_init|
 *      frames;
 *   2. rigid_threshold: an exponential distribution fitted to the MECs; the edges
 *      below its inverse CDF at rho are rigid, and vertices on a rigid edge are rigid;
 *   3. rigid_regions: rigid vertices joined by rigid edges form the rigid regions, the
 *      first clusters;
 *   4. grow_regions: deformed vertices join, repeatedly, the neighbouring cluster with
 *      the most similar trajectory, and the cluster centres are updated, until every
 *      vertex belongs to a cluster (gather_isolated: those without an edge).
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

/* ---- Step 1 (Section 4.2.1, "Compute the MEC", Fig. 4(I)) ------------------------ */

/* mec[e] for every undirected edge, in the order of the edge graph (each edge once, as
 * u > v in v's list): (max_t len - min_t len) / mean_t len over the view's frames. */
static void edge_mec(const stm__frames_view *view, const stm__graph *graph, double *mec)
{
    uint32_t V = view->num_vertices, tau = view->tau, v, t;
    size_t e = 0, i;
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
            e++;
        }
}

/* ---- Step 2 (Section 4.2.1, "Binary labeling": the fit at the top of Fig. 4(I)) --- */

/* The maximum-likelihood exponential distribution of the E MECs (rate 1 / mean) and
 * its inverse CDF at rho: the largest MEC of a rigid edge. */
static double rigid_threshold(const double *mec, size_t E, double rho)
{
    double mean = 0.0;
    size_t e;
    for (e = 0; e < E; e++)
        mean += mec[e];
    mean = E ? mean / (double)E : 0.0;
    return rho >= 1.0 ? HUGE_VAL : -mean * log(1.0 - rho);
}

/* ---- Step 3 (Section 4.2.1, rigid vertices (Fig. 4(II)) and "the rigid regions") -- */

/* Rigid edges (MEC <= threshold) make their two vertices rigid and join them
 * (union-find over parent, V entries); the rigid regions become the first clusters,
 * numbered in the order of their lowest vertex.  cluster[v] is the region of every
 * rigid vertex and NONE for the others; returns the number of regions. */
static uint32_t rigid_regions(const stm__graph *graph, uint32_t V, const double *mec,
                              double threshold, uint32_t *parent, uint8_t *rigid,
                              uint32_t *cluster)
{
    uint32_t v, k = 0;
    size_t e = 0, i;
    for (v = 0; v < V; v++)
        parent[v] = v;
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
    return k;
}

/* ---- Step 4 (Section 4.2.1, "Rigid clusters growing", Fig. 4(III)) ---------------- */

/* The cluster centres of step 4: sums of their members' trajectories and member
 * counts, in arrays that grow when a component without rigid vertices adds a
 * cluster. */
typedef struct centres {
    double *sums;      /* capacity x dim */
    double *counts;    /* capacity */
    uint32_t capacity;
    size_t dim;        /* values of a trajectory: 3 (tau - 1), at least 3 */
} centres;

static void join(const stm__frames_view *view, centres *c, uint32_t id, uint32_t v)
{
    add_trajectory(view, v, c->sums + (size_t)id * c->dim);
    c->counts[id] += 1.0;
}

/* Room for centre k: the arrays double when full. */
static stm_status reserve_centre(const stm__mem *mem, centres *c, uint32_t k, char *detail)
{
    size_t cap2;
    double *s2, *c2;
    if (k < c->capacity)
        return STM_OK;
    cap2 = 2 * (size_t)c->capacity;
    s2 = (double *)stm__calloc_array(mem, cap2 * c->dim, sizeof(double));
    c2 = (double *)stm__calloc_array(mem, cap2, sizeof(double));
    if (!s2 || !c2) {
        stm__free(mem, s2);
        stm__free(mem, c2);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (cluster centres)");
    }
    memcpy(s2, c->sums, (size_t)c->capacity * c->dim * sizeof(double));
    memcpy(c2, c->counts, (size_t)c->capacity * sizeof(double));
    stm__free(mem, c->sums);
    stm__free(mem, c->counts);
    c->sums = s2;
    c->counts = c2;
    c->capacity = (uint32_t)cap2;
    return STM_OK;
}

/* Appends v's unassigned neighbours that are not queued yet to list. */
static uint32_t queue_neighbours(const stm__graph *graph, const uint32_t *cluster, uint32_t v,
                                 uint8_t *queued, uint32_t *list, uint32_t n)
{
    size_t i;
    for (i = graph->start[v]; i < graph->start[v + 1]; i++) {
        uint32_t u = graph->adj[i];
        if (cluster[u] == NONE && !queued[u]) {
            queued[u] = 1;
            list[n++] = u;
        }
    }
    return n;
}

/* One round: every frontier vertex joins the neighbouring cluster whose centre, as of
 * the round's start, is nearest to its trajectory (ties to the lower id); then the
 * centres take in the new members, and the unassigned neighbours of the vertices just
 * assigned are the next frontier (built in `choice`, whose entries are no longer
 * needed, and copied to `frontier`).  Returns the next frontier's size. */
static uint32_t grow_round(const stm__frames_view *view, const stm__graph *graph,
                           uint32_t *cluster, centres *c, uint32_t *frontier,
                           uint32_t num_frontier, uint32_t *choice, uint8_t *queued)
{
    uint32_t f, v, num_next = 0;
    size_t i;
    for (f = 0; f < num_frontier; f++) {
        uint32_t best = NONE;
        double best_d = HUGE_VAL;
        v = frontier[f];
        for (i = graph->start[v]; i < graph->start[v + 1]; i++) {
            uint32_t id = cluster[graph->adj[i]];
            double d;
            if (id == NONE || id == best)
                continue;
            d = trajectory_distance(view, v, c->sums + (size_t)id * c->dim, c->counts[id]);
            if (d < best_d || (d == best_d && id < best)) {
                best_d = d;
                best = id;
            }
        }
        choice[f] = best;
    }
    for (f = 0; f < num_frontier; f++) {
        cluster[frontier[f]] = choice[f];
        join(view, c, choice[f], frontier[f]);
    }
    for (f = 0; f < num_frontier; f++)
        num_next = queue_neighbours(graph, cluster, frontier[f], queued, choice, num_next);
    memcpy(frontier, choice, (size_t)num_next * sizeof(uint32_t));
    return num_next;
}

/* Grows the *k rigid regions of cluster[] over the mesh edges until every vertex with
 * an edge is in a cluster, round by round from the frontier (unassigned vertices with
 * an assigned neighbour).  Choice: a connected component without any rigid vertex
 * grows from its lowest-numbered vertex as a new cluster (*k grows).  frontier,
 * choice and queued (zeroed) have V entries. */
static stm_status grow_regions(const stm__mem *mem, const stm__frames_view *view,
                               const stm__graph *graph, uint32_t *cluster, uint32_t *k,
                               uint32_t *frontier, uint32_t *choice, uint8_t *queued,
                               char *detail)
{
    uint32_t V = view->num_vertices, tau = view->tau, v, num_frontier = 0, next_seed = 0;
    centres c;
    stm_status st = STM_OK;
    c.dim = 3 * (size_t)(tau > 1 ? tau - 1 : 1);
    c.capacity = *k + 16;
    c.sums = (double *)stm__calloc_array(mem, (size_t)c.capacity * c.dim, sizeof(double));
    c.counts = (double *)stm__calloc_array(mem, c.capacity, sizeof(double));
    if (!c.sums || !c.counts) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (cluster centres)");
        goto done;
    }
    for (v = 0; v < V; v++)
        if (cluster[v] != NONE)
            join(view, &c, cluster[v], v);
    /* The first frontier: unassigned vertices with an assigned neighbour. */
    for (v = 0; v < V; v++) {
        size_t i;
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
        if (num_frontier > 0) {
            num_frontier = grow_round(view, graph, cluster, &c, frontier, num_frontier, choice,
                                      queued);
            continue;
        }
        /* A component without rigid vertices: seed its lowest vertex. */
        while (next_seed < V && (cluster[next_seed] != NONE ||
                                 graph->start[next_seed] == graph->start[next_seed + 1]))
            next_seed++;
        if (next_seed == V)
            break;
        st = reserve_centre(mem, &c, *k, detail);
        if (st != STM_OK)
            goto done;
        cluster[next_seed] = *k;
        join(view, &c, *k, next_seed);
        (*k)++;
        num_frontier = queue_neighbours(graph, cluster, next_seed, queued, frontier, 0);
    }
done:
    stm__free(mem, c.sums);
    stm__free(mem, c.counts);
    return st;
}

/* Choice: the vertices without any edge, which no region reaches, form one cluster
 * together (id k, then *k grows). */
static void gather_isolated(uint32_t V, uint32_t *cluster, uint32_t *k)
{
    uint32_t v, isolated = NONE;
    for (v = 0; v < V; v++)
        if (cluster[v] == NONE) {
            if (isolated == NONE)
                isolated = (*k)++;
            cluster[v] = isolated;
        }
}

stm_status stm__vertex_clustering(const stm__mem *mem, const stm__frames_view *view,
                                  const stm__graph *graph, double rho, uint32_t *cluster,
                                  uint32_t *num_clusters, char *detail)
{
    uint32_t V = view->num_vertices, k;
    size_t E = graph->num_edges;
    double *mec = (double *)stm__alloc_array(mem, E + 1, sizeof(double));
    uint32_t *parent = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    uint8_t *rigid = (uint8_t *)stm__calloc_array(mem, (size_t)V + 1, 1);
    uint32_t *frontier = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    uint32_t *choice = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    uint8_t *queued = (uint8_t *)stm__calloc_array(mem, (size_t)V + 1, 1);
    stm_status st = STM_OK;

    if (!mec || !parent || !rigid || !frontier || !choice || !queued) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (vertex clustering)");
        goto done;
    }
    edge_mec(view, graph, mec);
    k = rigid_regions(graph, V, mec, rigid_threshold(mec, E, rho), parent, rigid, cluster);
    st = grow_regions(mem, view, graph, cluster, &k, frontier, choice, queued, detail);
    if (st != STM_OK)
        goto done;
    gather_isolated(V, cluster, &k);
    *num_clusters = k;
done:
    stm__free(mem, mec);
    stm__free(mem, parent);
    stm__free(mem, rigid);
    stm__free(mem, frontier);
    stm__free(mem, choice);
    stm__free(mem, queued);
    return st;
}
