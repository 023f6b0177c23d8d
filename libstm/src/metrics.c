/*
 * metrics.c - quality and rate measures of a decoded animation (the paper's Section 5.1,
 * Eq. 10-11), computed as the field computes them, with the field's defaults:
 * docs/metrics.md is the definition followed here.
 *
 *  - KG error (Karni & Gotsman 2004, "Compression of soft-body animation sequences";
 *    the paper's Eq. 11): 100 * ||A - A'||_F / ||A - E(A)||_F, where E(A) holds the
 *    centroid of each frame (not the per-vertex temporal mean).  A percentage.
 *  - STED (Vasa & Skala 2011, "A perception correlated comparison method for dynamic
 *    meshes"; the paper's Eq. 10) with the defaults of the authors' comparison tool:
 *    neighbourhood width 1 topological ring, dt = 0.0003, temporal window half-size 5,
 *    c = 9.144e-05.  STED = sqrt(STED_s^2 + c^2 STED_t^2), a fraction.
 *  - The largest absolute coordinate error and the bounding-box diagonal of the whole
 *    original animation, the bound that error-bounded compressors promise; the
 *    bounding box of frames read in batches.
 *  - The vertex-normal error: the angle between the original's and the decoded
 *    animation's area-weighted vertex normals (mean, 95th percentile, max), what
 *    shading shows and KG hardly sees.
 *  - bpvf = 8 * bytes / (V * F).
 *
 * Every sum is accumulated in double, from the float inputs converted exactly.
 */
#include "internal.h"
#include "mesh.h"
#include "metrics.h"

#include <math.h>
#include <stdlib.h>

/* Defaults of Vasa & Skala's comparison tool (docs/metrics.md). */
#define STED_WIDTH 1          /* topological rings grown around each vertex */
#define STED_DT 0.0003        /* temporal distance between frames */
#define STED_WINDOW 5         /* half-size of the speed normaliser's window */
#define STED_C 9.144e-05      /* weight of the temporal part */

/* 1 when an array of `count` items of `per_item` floats each can be addressed.  Takes
 * size_t so that the comparisons mean the same on 32- and 64-bit hosts. */
static int floats_fit(size_t per_item, uint64_t count)
{
    size_t max_floats = SIZE_MAX / sizeof(float);
    return per_item <= max_floats && count <= max_floats / per_item;
}

static stm_status check_animation(uint32_t num_vertices, uint64_t num_frames,
                                  const float *original, const float *decoded)
{
    size_t per_frame, n, i;
    if (!original || !decoded || num_vertices == 0 || num_frames == 0)
        return STM_ERROR_INVALID_ARGUMENT;
    if (!floats_fit(3, num_vertices))
        return STM_ERROR_INVALID_ARGUMENT;
    per_frame = (size_t)3 * num_vertices;
    if (!floats_fit(per_frame, num_frames))
        return STM_ERROR_INVALID_ARGUMENT;
    /* NaN/Inf coordinates are invalid arguments everywhere in the API; checked here
     * because a NaN would otherwise vanish silently from a max() or a comparison. */
    n = per_frame * (size_t)num_frames;
    for (i = 0; i < n; i++)
        if (!isfinite(original[i]) || !isfinite(decoded[i]))
            return STM_ERROR_INVALID_ARGUMENT;
    return STM_OK;
}

/* check_animation, and cells valid for the vertices (the metrics on a mesh). */
static stm_status check_mesh_animation(uint32_t num_vertices, uint64_t num_frames,
                                       const float *original, const float *decoded,
                                       size_t num_cells, const uint8_t *cell_types,
                                       const uint32_t *cell_offsets,
                                       const uint32_t *connectivity)
{
    stm_status st = check_animation(num_vertices, num_frames, original, decoded);
    if (st != STM_OK)
        return st;
    return stm__cells_validate(num_vertices, num_cells, cell_types, cell_offsets,
                               connectivity, NULL);
}

/* ---------------------------------------------------------------------------------
 * KG error (Eq. 11)
 * ------------------------------------------------------------------------------ */

stm_status stm_metric_kg_error(uint32_t num_vertices, uint64_t num_frames,
                               const float *original, const float *decoded,
                               double *kg_percent)
{
    size_t per_frame = (size_t)3 * num_vertices, f, i;
    double error2 = 0.0, spread2 = 0.0;
    stm_status st;
    if (!kg_percent)
        return STM_ERROR_INVALID_ARGUMENT;
    st = check_animation(num_vertices, num_frames, original, decoded);
    if (st != STM_OK)
        return st;
    for (f = 0; f < (size_t)num_frames; f++) {
        const float *a = original + f * per_frame, *b = decoded + f * per_frame;
        double centroid[3] = {0.0, 0.0, 0.0}, frame_error2 = 0.0, frame_spread2 = 0.0;
        int k;
        for (i = 0; i < num_vertices; i++)
            for (k = 0; k < 3; k++)
                centroid[k] += a[3 * i + k];
        for (k = 0; k < 3; k++)
            centroid[k] /= (double)num_vertices;
        for (i = 0; i < num_vertices; i++) {
            for (k = 0; k < 3; k++) {
                double spread = (double)a[3 * i + k] - centroid[k];
                double error = (double)a[3 * i + k] - (double)b[3 * i + k];
                frame_spread2 += spread * spread;
                frame_error2 += error * error;
            }
        }
        spread2 += frame_spread2;
        error2 += frame_error2;
    }
    if (!(spread2 > 0.0))
        return STM_ERROR_INVALID_ARGUMENT; /* every frame collapsed to a point */
    *kg_percent = 100.0 * sqrt(error2) / sqrt(spread2);
    return STM_OK;
}

/* ---------------------------------------------------------------------------------
 * Sums by frame (metrics.h), the motion error and the combination of records
 * ------------------------------------------------------------------------------ */

void stm__error_sums_add(stm__error_sums *s, uint32_t num_vertices, const float *original,
                         const float *decoded, const float *ref, const float *ref_decoded)
{
    double centroid[3] = {0.0, 0.0, 0.0}, e2 = 0.0, d2 = 0.0, m2 = 0.0, me2 = 0.0;
    double worst = s->max_error;
    size_t i;
    int k;
    for (i = 0; i < num_vertices; i++)
        for (k = 0; k < 3; k++)
            centroid[k] += original[3 * i + k];
    for (k = 0; k < 3; k++)
        centroid[k] /= (double)num_vertices;
    for (i = 0; i < 3 * (size_t)num_vertices; i++) {
        double a = original[i], b = decoded[i], spread = a - centroid[i % 3], err = a - b;
        d2 += spread * spread;
        e2 += err * err;
        if (fabs(err) > worst)
            worst = fabs(err);
        if (ref) {
            double motion = a - (double)ref[i];
            double motion_err = motion - (b - (double)ref_decoded[i]);
            m2 += motion * motion;
            me2 += motion_err * motion_err;
        }
    }
    s->kg_num += e2;
    s->kg_den += d2;
    s->motion_num += me2;
    s->motion_den += m2;
    s->max_error = worst;
    s->num_frames++;
}

void stm__error_sums_add_displaced(stm__error_sums *s, uint32_t num_vertices, const float *d,
                                   const float *d_hat, const double *ref,
                                   const double *ref_err, const float *d_hat0)
{
    double centroid[3] = {0.0, 0.0, 0.0}, e2 = 0.0, d2 = 0.0, m2 = 0.0, me2 = 0.0;
    double worst = s->max_error;
    size_t i;
    int k;
    for (i = 0; i < 3 * (size_t)num_vertices; i++)
        centroid[i % 3] += ref[i] + (double)d[i];
    for (k = 0; k < 3; k++)
        centroid[k] /= (double)num_vertices;
    for (i = 0; i < 3 * (size_t)num_vertices; i++) {
        double motion = d[i], err = ref_err[i] + ((double)d_hat[i] - motion);
        double spread = ref[i] + motion - centroid[i % 3];
        double motion_err = ((double)d_hat[i] - (d_hat0 ? (double)d_hat0[i] : 0.0)) - motion;
        d2 += spread * spread;
        e2 += err * err;
        if (fabs(err) > worst)
            worst = fabs(err);
        m2 += motion * motion;
        me2 += motion_err * motion_err;
    }
    s->kg_num += e2;
    s->kg_den += d2;
    s->motion_num += me2;
    s->motion_den += m2;
    s->max_error = worst;
    s->num_frames++;
}

double stm__percent(double num, double den)
{
    return den > 0 ? 100.0 * sqrt(num / den) : NAN;
}

void stm__stats_start(stm_error_stats *stats)
{
    memset(stats, 0, sizeof(*stats));
    stats->recorded = 1;
}

void stm__stats_add(stm_error_stats *stats, double kg_num, double kg_den, double max_error,
                    double motion_num, double motion_den, double sted, uint64_t num_frames,
                    uint32_t missed)
{
    /* STED is carried frame-weighted in the sted field until stm__stats_finish (a
     * NaN, not measured, makes the whole NaN). */
    stats->sted += sted * (double)num_frames;
    stats->kg_num += kg_num;
    stats->kg_den += kg_den;
    stats->motion_num += motion_num;
    stats->motion_den += motion_den;
    if (max_error > stats->max_error || max_error != max_error)
        stats->max_error = max_error;
    stats->num_frames += num_frames;
    stats->missed |= missed;
}

void stm__stats_finish(stm_error_stats *stats)
{
    stats->kg_percent = stm__percent(stats->kg_num, stats->kg_den);
    stats->motion_percent = stm__percent(stats->motion_num, stats->motion_den);
    stats->sted = stats->num_frames ? stats->sted / (double)stats->num_frames : NAN;
    if (!stats->recorded) {
        stats->kg_percent = stats->motion_percent = stats->sted = stats->max_error = NAN;
        stats->kg_num = stats->kg_den = stats->motion_num = stats->motion_den = NAN;
    }
}

stm_status stm_metric_motion_error(uint32_t num_vertices, uint64_t num_frames,
                                   const float *original, const float *decoded,
                                   const float *reference, const float *decoded_reference,
                                   double *motion_percent)
{
    size_t per_frame = (size_t)3 * num_vertices, f;
    stm__error_sums s;
    stm_status st;
    if (!motion_percent || (!reference) != (!decoded_reference))
        return STM_ERROR_INVALID_ARGUMENT;
    st = check_animation(num_vertices, num_frames, original, decoded);
    if (st != STM_OK)
        return st;
    if (reference) {
        st = check_animation(num_vertices, 1, reference, decoded_reference);
        if (st != STM_OK)
            return st;
    } else {
        reference = original;
        decoded_reference = decoded;
    }
    memset(&s, 0, sizeof(s));
    for (f = 0; f < (size_t)num_frames; f++)
        stm__error_sums_add(&s, num_vertices, original + f * per_frame,
                            decoded + f * per_frame, reference, decoded_reference);
    if (!(s.motion_den > 0.0))
        return STM_ERROR_INVALID_ARGUMENT; /* nothing moves */
    *motion_percent = stm__percent(s.motion_num, s.motion_den);
    return STM_OK;
}

/* ---------------------------------------------------------------------------------
 * Bounding box
 * ------------------------------------------------------------------------------ */

/* The diagonal of a box (0 while it is empty); the one formula every bounding-box
 * length of the library uses (metrics, the relative error bound). */
static double box_diagonal(const double box[6])
{
    double d2 = 0.0;
    int k;
    for (k = 0; k < 3; k++) {
        if (!(box[3 + k] >= box[k]))
            return 0.0;
        d2 += (box[3 + k] - box[k]) * (box[3 + k] - box[k]);
    }
    return sqrt(d2);
}

stm_status stm_metric_bbox(uint32_t num_vertices, uint64_t num_frames, const float *xyz,
                           double box[6], double *diagonal)
{
    size_t n, i;
    int k;
    if (!box || num_vertices == 0 || (num_frames > 0 && !xyz) ||
        !floats_fit(3, num_vertices) || !floats_fit((size_t)3 * num_vertices, num_frames))
        return STM_ERROR_INVALID_ARGUMENT;
    n = (size_t)3 * num_vertices * (size_t)num_frames;
    for (i = 0; i < n; i++)
        if (!isfinite(xyz[i]))
            return STM_ERROR_INVALID_ARGUMENT;
    for (i = 0; i < n; i += 3)
        for (k = 0; k < 3; k++) {
            double x = xyz[i + k];
            if (x < box[k])
                box[k] = x;
            if (x > box[3 + k])
                box[3 + k] = x;
        }
    if (diagonal)
        *diagonal = box_diagonal(box);
    return STM_OK;
}

stm_status stm_metric_bbox_diagonal(uint32_t num_vertices, uint64_t num_frames,
                                    const float *xyz, double *diagonal)
{
    double box[6] = {HUGE_VAL, HUGE_VAL, HUGE_VAL, -HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    if (!diagonal || num_frames == 0)
        return STM_ERROR_INVALID_ARGUMENT;
    return stm_metric_bbox(num_vertices, num_frames, xyz, box, diagonal);
}

/* ---------------------------------------------------------------------------------
 * Maximum absolute error
 * ------------------------------------------------------------------------------ */

stm_status stm_metric_max_error(uint32_t num_vertices, uint64_t num_frames,
                                const float *original, const float *decoded,
                                double *max_abs_error, double *bbox_diagonal)
{
    size_t n, i;
    double worst = 0.0, lo[3], hi[3];
    int k;
    stm_status st;
    if (!max_abs_error)
        return STM_ERROR_INVALID_ARGUMENT;
    st = check_animation(num_vertices, num_frames, original, decoded);
    if (st != STM_OK)
        return st;
    for (k = 0; k < 3; k++)
        lo[k] = hi[k] = original[k];
    n = (size_t)num_vertices * (size_t)num_frames;
    for (i = 0; i < n; i++) {
        for (k = 0; k < 3; k++) {
            double a = original[3 * i + k], e = fabs(a - (double)decoded[3 * i + k]);
            if (e > worst)
                worst = e;
            if (a < lo[k])
                lo[k] = a;
            if (a > hi[k])
                hi[k] = a;
        }
    }
    *max_abs_error = worst;
    if (bbox_diagonal) {
        double box[6];
        for (k = 0; k < 3; k++) {
            box[k] = lo[k];
            box[3 + k] = hi[k];
        }
        *bbox_diagonal = box_diagonal(box);
    }
    return STM_OK;
}

/* ---------------------------------------------------------------------------------
 * STED (Eq. 10)
 * ------------------------------------------------------------------------------ */

typedef struct diameter_point {
    double r; /* distance to the bounding-box centre */
    double x, y, z;
} diameter_point;

/* Numbers the undirected edges of the graph: edge e joins edge_ends[2e] < edge_ends[2e+1],
 * and adj_edge gives the edge id of both directions of every adjacency entry. */
static stm_status number_edges(stm__sted *w)
{
    const stm__graph *g = w->graph;
    size_t next = 0, k;
    uint32_t u;
    w->edge_ends = (uint32_t *)stm__alloc_array(&w->mem, 2 * g->num_edges + 1,
                                                sizeof(uint32_t));
    if (g->num_edges >= UINT32_MAX)
        return STM_ERROR_OUT_OF_MEMORY; /* edge ids are uint32 */
    w->adj_edge = (uint32_t *)stm__alloc_array(&w->mem, 2 * g->num_edges + 1,
                                               sizeof(uint32_t));
    if (!w->edge_ends || !w->adj_edge)
        return STM_ERROR_OUT_OF_MEMORY;
    for (u = 0; u < g->num_vertices; u++) {
        for (k = g->start[u]; k < g->start[u + 1]; k++) {
            uint32_t x = g->adj[k];
            if (x > u) {
                w->edge_ends[2 * next] = u;
                w->edge_ends[2 * next + 1] = x;
                w->adj_edge[k] = (uint32_t)next++;
            } else {
                /* Numbered while visiting x < u: find u in x's sorted list. */
                size_t lo = g->start[x], hi = g->start[x + 1];
                while (hi - lo > 1) {
                    size_t mid = lo + (hi - lo) / 2;
                    if (g->adj[mid] <= u)
                        lo = mid;
                    else
                        hi = mid;
                }
                w->adj_edge[k] = w->adj_edge[lo];
            }
        }
    }
    return STM_OK;
}

/* The marks and queue of growing neighbourhoods, needed only while they are built. */
typedef struct nbr_scratch {
    uint32_t *vertex_mark; /* V: marks while growing a neighbourhood */
    uint32_t *edge_mark;   /* E: marks while collecting its edges */
    uint32_t *queue;       /* V: the vertices of the neighbourhood being grown */
} nbr_scratch;

/* The edges N(v) of vertex v: S = {v} grown by STED_WIDTH rings, N(v) = every edge with
 * at least one endpoint in S.  Writes them to `out` when it is not NULL and returns
 * their count.  `mark` must differ from every mark left in the mark arrays. */
static size_t neighbourhood_edges(const stm__sted *w, nbr_scratch *x, uint32_t v,
                                  uint32_t mark, uint32_t *out)
{
    const stm__graph *g = w->graph;
    size_t head = 0, tail = 0, count = 0, i, k;
    int ring;
    x->queue[tail++] = v;
    x->vertex_mark[v] = mark;
    for (ring = 0; ring < STED_WIDTH; ring++) {
        size_t ring_end = tail;
        for (; head < ring_end; head++) {
            uint32_t u = x->queue[head];
            for (k = g->start[u]; k < g->start[u + 1]; k++) {
                uint32_t y = g->adj[k];
                if (x->vertex_mark[y] != mark) {
                    x->vertex_mark[y] = mark;
                    x->queue[tail++] = y;
                }
            }
        }
    }
    for (i = 0; i < tail; i++) {
        uint32_t u = x->queue[i];
        for (k = g->start[u]; k < g->start[u + 1]; k++) {
            uint32_t e = w->adj_edge[k];
            if (x->edge_mark[e] != mark) {
                x->edge_mark[e] = mark;
                if (out)
                    out[count] = e;
                count++;
            }
        }
    }
    return count;
}

/* The neighbourhood edge lists of every vertex, as CSR.  They do not depend on the
 * frame, so they are built once.  A vertex of very high valence makes them large
 * (a star of V vertices gives V^2 entries): more than `limit` entries (0: no limit)
 * report STM_ERROR_UNSUPPORTED before they are allocated, an allocation failure
 * STM_ERROR_OUT_OF_MEMORY. */
static stm_status build_neighbourhoods(stm__sted *w, size_t limit)
{
    uint32_t num_vertices = w->graph->num_vertices, v;
    size_t num_edges = w->graph->num_edges, total = 0;
    stm_status st = STM_OK;
    nbr_scratch x;
    w->nbr_start = (size_t *)stm__alloc_array(&w->mem, (size_t)num_vertices + 1,
                                              sizeof(size_t));
    x.vertex_mark = (uint32_t *)stm__calloc_array(&w->mem, num_vertices, sizeof(uint32_t));
    x.edge_mark = (uint32_t *)stm__calloc_array(&w->mem, num_edges + 1, sizeof(uint32_t));
    x.queue = (uint32_t *)stm__alloc_array(&w->mem, num_vertices, sizeof(uint32_t));
    if (!w->nbr_start || !x.vertex_mark || !x.edge_mark || !x.queue) {
        st = STM_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    /* Marks are v + 1 (<= UINT32_MAX); the arrays start at 0 and are cleared between
     * the counting pass and the filling pass. */
    w->nbr_start[0] = 0;
    for (v = 0; v < num_vertices; v++) {
        size_t count = neighbourhood_edges(w, &x, v, v + 1, NULL);
        if (!stm__add_size(total, count, &total)) {
            st = STM_ERROR_OUT_OF_MEMORY;
            goto done;
        }
        w->nbr_start[v + 1] = total;
        if (limit && total > limit) {
            st = STM_ERROR_UNSUPPORTED;
            goto done;
        }
    }
    w->nbr_edges = (uint32_t *)stm__alloc_array(&w->mem, total + 1, sizeof(uint32_t));
    if (!w->nbr_edges) {
        st = STM_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    memset(x.vertex_mark, 0, (size_t)num_vertices * sizeof(uint32_t));
    memset(x.edge_mark, 0, (num_edges + 1) * sizeof(uint32_t));
    for (v = 0; v < num_vertices; v++)
        neighbourhood_edges(w, &x, v, v + 1, w->nbr_edges + w->nbr_start[v]);
done:
    stm__free(&w->mem, x.vertex_mark);
    stm__free(&w->mem, x.edge_mark);
    stm__free(&w->mem, x.queue);
    return st;
}

/* |p_i - p_j| of one frame, p = offset + xyz (offset NULL: 0). */
static double distance(const float *xyz, const double *offset, uint32_t i, uint32_t j)
{
    double dx, dy, dz;
    if (offset) {
        dx = (offset[3 * i] + xyz[3 * i]) - (offset[3 * j] + xyz[3 * j]);
        dy = (offset[3 * i + 1] + xyz[3 * i + 1]) - (offset[3 * j + 1] + xyz[3 * j + 1]);
        dz = (offset[3 * i + 2] + xyz[3 * i + 2]) - (offset[3 * j + 2] + xyz[3 * j + 2]);
    } else {
        dx = (double)xyz[3 * i] - (double)xyz[3 * j];
        dy = (double)xyz[3 * i + 1] - (double)xyz[3 * j + 1];
        dz = (double)xyz[3 * i + 2] - (double)xyz[3 * j + 2];
    }
    return sqrt(dx * dx + dy * dy + dz * dz);
}

static double spatial_sum(stm__sted *w);

/* The spatial deviations of one frame summed over vertices (STED_s before / (V F)). */
static double spatial_frame(stm__sted *w, const float *a, const float *b)
{
    size_t num_edges = w->graph->num_edges, e;
    /* Edge lengths once, shared by every neighbourhood. */
    for (e = 0; e < num_edges; e++) {
        uint32_t i = w->edge_ends[2 * e], j = w->edge_ends[2 * e + 1];
        double l = distance(a, w->original_offset, i, j);
        double l_decoded = distance(b, w->decoded_offset, i, j);
        w->length[2 * e] = l;
        w->length[2 * e + 1] = l > 0.0 ? (l - l_decoded) / l : 0.0;
    }
    return spatial_sum(w);
}

/* spatial_frame's sum over the neighbourhoods, from the edges' pairs in w->length. */
static double spatial_sum(stm__sted *w)
{
    uint32_t num_vertices = w->graph->num_vertices, v;
    size_t k;
    double frame_sum = 0.0;
    for (v = 0; v < num_vertices; v++) {
        const uint32_t *nbr = w->nbr_edges + w->nbr_start[v];
        size_t count = w->nbr_start[v + 1] - w->nbr_start[v];
        double weight = 0.0, weighted = 0.0, mean, variance = 0.0;
        for (k = 0; k < count; k++) {
            const double *ld = w->length + 2 * (size_t)nbr[k];
            weight += ld[0];
            weighted += ld[0] * ld[1];
        }
        if (!(weight > 0.0))
            continue; /* contributes 0, still counted in V */
        mean = weighted / weight;
        /* Two passes: the one-pass formula cancels when the differences are nearly
         * equal (a uniform scaling), where the deviation must be ~0. */
        for (k = 0; k < count; k++) {
            const double *ld = w->length + 2 * (size_t)nbr[k];
            double d = ld[1] - mean;
            variance += ld[0] * d * d;
        }
        frame_sum += sqrt(variance / weight);
    }
    return frame_sum;
}

static int farther_first(const void *pa, const void *pb)
{
    double a = ((const diameter_point *)pa)->r, b = ((const diameter_point *)pb)->r;
    return a > b ? -1 : a < b;
}

static double squared_distance(const diameter_point *p, const diameter_point *q)
{
    double dx = p->x - q->x, dy = p->y - q->y, dz = p->z - q->z;
    return dx * dx + dy * dy + dz * dz;
}

/* The index of the point farthest from point i, and that squared distance. */
static size_t farthest_from(const diameter_point *pts, size_t n, size_t i, double *d2)
{
    size_t j, best = i;
    *d2 = 0.0;
    for (j = 0; j < n; j++) {
        double d = squared_distance(pts + i, pts + j);
        if (d > *d2) {
            *d2 = d;
            best = j;
        }
    }
    return best;
}

/*
 * The exact point-set diameter of one frame: the largest distance between two of its
 * vertices (METRICS.md; not the bounding-box diagonal).
 *
 * Exhaustive over pairs, pruned by the triangle inequality: with r_i the distance of
 * point i to a centre, |p_i - p_j| <= r_i + r_j.  The points are sorted by decreasing
 * r, so once r_i + r_j falls below the best distance found no later j (or i) can beat
 * it.  A few farthest-point sweeps give a good first bound.  A pair is skipped only
 * when its bound is below the best by a relative margin of 1e-12, far above rounding,
 * so the result is bit-identical to the plain O(V^2) maximum.
 *
 * Cost: elongated shapes (bodies, cloth) prune nearly every pair, but the worst case
 * stays O(V^2) (points on a sphere around the centre): 10^4 vertices are 5e7 pair
 * tests (well under a second); beyond 2*10^4 vertices such shapes take seconds
 * (10^5: 5e9 tests), a cost paid once per STED call, not per frame.
 */
static double point_set_diameter(diameter_point *pts, const float *xyz,
                                 const double *offset, uint32_t num_vertices)
{
    const double margin = 1.0 + 1e-12;
    double lo[3], hi[3], centre[3], best2 = 0.0, best, d2;
    size_t n = num_vertices, i, j, a;
    int k, sweep;
    for (k = 0; k < 3; k++)
        lo[k] = hi[k] = (offset ? offset[k] : 0.0) + xyz[k];
    for (i = 0; i < n; i++) {
        for (k = 0; k < 3; k++) {
            double c = (offset ? offset[3 * i + k] : 0.0) + xyz[3 * i + k];
            if (c < lo[k])
                lo[k] = c;
            if (c > hi[k])
                hi[k] = c;
        }
    }
    for (k = 0; k < 3; k++)
        centre[k] = 0.5 * (lo[k] + hi[k]);
    for (i = 0; i < n; i++) {
        double dx, dy, dz;
        pts[i].x = (offset ? offset[3 * i] : 0.0) + xyz[3 * i];
        pts[i].y = (offset ? offset[3 * i + 1] : 0.0) + xyz[3 * i + 1];
        pts[i].z = (offset ? offset[3 * i + 2] : 0.0) + xyz[3 * i + 2];
        dx = pts[i].x - centre[0];
        dy = pts[i].y - centre[1];
        dz = pts[i].z - centre[2];
        pts[i].r = sqrt(dx * dx + dy * dy + dz * dz);
    }
    /* First bound: hop to the farthest point a few times (a distance actually found
     * between two points, hence a valid lower bound). */
    a = 0;
    for (sweep = 0; sweep < 3; sweep++) {
        a = farthest_from(pts, n, a, &d2);
        if (d2 > best2)
            best2 = d2;
    }
    qsort(pts, n, sizeof(*pts), farther_first);
    best = sqrt(best2);
    for (i = 0; i + 1 < n; i++) {
        if ((pts[i].r + pts[i + 1].r) * margin < best)
            break;
        for (j = i + 1; j < n; j++) {
            if ((pts[i].r + pts[j].r) * margin < best)
                break;
            d2 = squared_distance(pts + i, pts + j);
            if (d2 > best2) {
                best2 = d2;
                best = sqrt(best2);
            }
        }
    }
    return best;
}

/* The original temporal edge l_t(v, g) from frame g-1 to g of the segment. */
static double original_speed(const stm__sted *w, uint32_t v, size_t g)
{
    const size_t per_frame = (size_t)3 * w->graph->num_vertices;
    const float *q0 = w->original + (g - 1) * per_frame + (size_t)3 * v, *q1 = q0 + per_frame;
    double dx = (double)q1[0] - q0[0], dy = (double)q1[1] - q0[1], dz = (double)q1[2] - q0[2];
    return sqrt((dx * dx + dy * dy + dz * dz) / w->diameter2 + STED_DT * STED_DT);
}

/* The temporal term of frame f >= 1 summed over vertices (STED_t before / (V (F-1))):
 * b and p the decoded frames f and f-1.  The offsets of the positions cancel in a
 * frame-to-frame difference.  sbar(v, f), the mean of the original l_t(v, g) over
 * f-5 < g <= f+5 clipped to 1..F-1, comes from a running sum per vertex (frame f's
 * window differs from frame f-1's by at most one speed at each end), so each frame
 * costs 3 square roots per vertex rather than 11.  Every l_t is >= dt: sbar > 0. */
static double temporal_frame(stm__sted *w, size_t f, const float *b, const float *p)
{
    const double dt2 = STED_DT * STED_DT, diameter2 = w->diameter2;
    uint32_t num_vertices = w->graph->num_vertices, v;
    size_t frames = (size_t)w->num_frames, g;
    size_t first = f > STED_WINDOW ? f - STED_WINDOW + 1 : 1;
    size_t last = f + STED_WINDOW < frames - 1 ? f + STED_WINDOW : frames - 1;
    double sum = 0.0;
    for (v = 0; v < num_vertices; v++) {
        double window = 0.0, dx, dy, dz, decoded_speed, speed = original_speed(w, v, f);
        if (f == 1) {
            for (g = first; g <= last; g++)
                window += original_speed(w, v, g);
        } else {
            window = w->window[v];
            if (last > w->window_last)
                window += original_speed(w, v, last);
            if (first > w->window_first)
                window -= original_speed(w, v, w->window_first);
        }
        w->window[v] = window;
        dx = (double)b[3 * v] - p[3 * v];
        dy = (double)b[3 * v + 1] - p[3 * v + 1];
        dz = (double)b[3 * v + 2] - p[3 * v + 2];
        decoded_speed = sqrt((dx * dx + dy * dy + dz * dz) / diameter2 + dt2);
        sum += fabs(decoded_speed - speed) / (window / (double)(last - first + 1));
    }
    w->window_first = first;
    w->window_last = last;
    return sum;
}

void stm__sted_free(stm__sted *w)
{
    const stm__mem *mem = &w->mem;
    stm__free(mem, w->edge_ends);
    stm__free(mem, w->adj_edge);
    stm__free(mem, w->nbr_start);
    stm__free(mem, w->nbr_edges);
    stm__free(mem, w->length);
    stm__free(mem, w->previous);
    stm__free(mem, w->window);
    stm__free(mem, w->est_length);
    stm__free(mem, w->est_speed);
    memset(w, 0, sizeof(*w));
}

stm_status stm__sted_init(stm__sted *w, const stm__mem *mem, const stm__graph *graph,
                          size_t limit)
{
    stm_status st;
    memset(w, 0, sizeof(*w));
    w->mem = *mem;
    w->graph = graph;
    st = number_edges(w);
    if (st == STM_OK)
        st = build_neighbourhoods(w, limit);
    if (st == STM_OK) {
        w->length = (double *)stm__alloc_array(&w->mem, 2 * (graph->num_edges + 1),
                                               sizeof(double));
        w->previous = (float *)stm__alloc_array(&w->mem, (size_t)3 * graph->num_vertices,
                                                sizeof(float));
        w->window = (double *)stm__alloc_array(&w->mem, graph->num_vertices, sizeof(double));
        if (!w->length || !w->previous || !w->window)
            st = STM_ERROR_OUT_OF_MEMORY;
    }
    if (st != STM_OK)
        stm__sted_free(w);
    return st;
}

stm_status stm__sted_begin(stm__sted *w, uint64_t num_frames, const float *original,
                           const double *original_offset, const double *decoded_offset)
{
    w->original = original;
    w->original_offset = original_offset;
    w->decoded_offset = decoded_offset;
    w->num_frames = num_frames;
    w->frame = 0;
    w->spatial = w->temporal = 0.0;
    w->diameter2 = 0.0;
    w->est_ready = 0;
    if (num_frames > 1) {
        uint32_t n = w->graph->num_vertices;
        double diameter;
        diameter_point *points = (diameter_point *)stm__alloc_array(&w->mem, n,
                                                                   sizeof(diameter_point));
        if (!points)
            return STM_ERROR_OUT_OF_MEMORY;
        diameter = point_set_diameter(points, original, original_offset, n);
        stm__free(&w->mem, points);
        if (!(diameter > 0.0))
            return STM_ERROR_INVALID_ARGUMENT; /* frame 0 is a single point: no scale */
        w->diameter2 = diameter * diameter;
    }
    return STM_OK;
}

void stm__sted_add(stm__sted *w, const float *decoded)
{
    size_t per_frame = (size_t)3 * w->graph->num_vertices, f = (size_t)w->frame;
    w->spatial += spatial_frame(w, w->original + f * per_frame, decoded);
    if (f > 0)
        w->temporal += temporal_frame(w, f, decoded, w->previous);
    if (f + 1 < w->num_frames)
        memcpy(w->previous, decoded, per_frame * sizeof(float));
    w->frame++;
}

/* The original side of the estimate's frames (every stride-th): edge lengths, and for
 * f >= 1 each vertex's speed and the mean of its window (temporal_frame's). */
static stm_status estimate_cache(stm__sted *w, uint32_t stride)
{
    uint32_t num_vertices = w->graph->num_vertices, v;
    size_t num_edges = w->graph->num_edges, per_frame = (size_t)3 * num_vertices;
    size_t frames = (size_t)w->num_frames, n = (frames + stride - 1) / stride, f, e, g, c;
    if (w->est_ready && w->est_stride == stride && w->est_count == n)
        return STM_OK;
    stm__free(&w->mem, w->est_length);
    stm__free(&w->mem, w->est_speed);
    w->est_ready = 0;
    w->est_length = (float *)stm__alloc_array(&w->mem, n * num_edges + 1, sizeof(float));
    w->est_speed = (float *)stm__alloc_array(&w->mem, 2 * n * (size_t)num_vertices + 1,
                                             sizeof(float));
    if (!w->est_length || !w->est_speed)
        return STM_ERROR_OUT_OF_MEMORY;
    for (c = 0, f = 0; f < frames; f += stride, c++) {
        const float *a = w->original + f * per_frame;
        float *len = w->est_length + c * num_edges, *sp = w->est_speed + 2 * c * num_vertices;
        for (e = 0; e < num_edges; e++)
            len[e] = (float)distance(a, w->original_offset, w->edge_ends[2 * e],
                                     w->edge_ends[2 * e + 1]);
        if (f == 0)
            continue;
        {
            size_t first = f > STED_WINDOW ? f - STED_WINDOW + 1 : 1;
            size_t last = f + STED_WINDOW < frames - 1 ? f + STED_WINDOW : frames - 1;
            for (v = 0; v < num_vertices; v++) {
                double window = 0.0;
                for (g = first; g <= last; g++)
                    window += original_speed(w, v, g);
                sp[2 * v] = (float)original_speed(w, v, f);
                sp[2 * v + 1] = (float)(window / (double)(last - first + 1));
            }
        }
    }
    w->est_stride = stride;
    w->est_count = n;
    w->est_ready = 1;
    return STM_OK;
}

stm_status stm__sted_estimate(stm__sted *w, const float *decoded, uint32_t stride,
                              double *sted)
{
    uint32_t num_vertices = w->graph->num_vertices, v;
    size_t per_frame = (size_t)3 * num_vertices, num_edges = w->graph->num_edges, f, c, e;
    size_t ns = 0, nt = 0;
    double spatial = 0.0, temporal = 0.0, dt2 = STED_DT * STED_DT;
    stm_status st;
    if (stride < 1)
        stride = 1;
    st = estimate_cache(w, stride);
    if (st != STM_OK)
        return st;
    for (c = 0, f = 0; f < (size_t)w->num_frames; f += stride, c++) {
        const float *b = decoded + f * per_frame, *p = b - per_frame;
        const float *len = w->est_length + c * num_edges;
        const float *sp = w->est_speed + 2 * c * num_vertices;
        for (e = 0; e < num_edges; e++) {
            double l = len[e];
            double l_decoded = distance(b, w->decoded_offset, w->edge_ends[2 * e],
                                        w->edge_ends[2 * e + 1]);
            w->length[2 * e] = l;
            w->length[2 * e + 1] = l > 0.0 ? (l - l_decoded) / l : 0.0;
        }
        spatial += spatial_sum(w);
        ns++;
        if (f == 0)
            continue;
        for (v = 0; v < num_vertices; v++) {
            double dx = (double)b[3 * v] - p[3 * v], dy = (double)b[3 * v + 1] - p[3 * v + 1];
            double dz = (double)b[3 * v + 2] - p[3 * v + 2];
            double decoded_speed = sqrt((dx * dx + dy * dy + dz * dz) / w->diameter2 + dt2);
            temporal += fabs(decoded_speed - (double)sp[2 * v]) / (double)sp[2 * v + 1];
        }
        nt++;
    }
    spatial /= (double)num_vertices * (double)ns;
    temporal = nt ? temporal / ((double)num_vertices * (double)nt) : 0.0;
    *sted = sqrt(spatial * spatial + STED_C * STED_C * temporal * temporal);
    return STM_OK;
}

double stm__sted_value(const stm__sted *w, double *sted_s, double *sted_t)
{
    double num_vertices = (double)w->graph->num_vertices, frames = (double)w->num_frames;
    double spatial = w->spatial / (num_vertices * frames), temporal = 0.0;
    if (w->num_frames > 1)
        temporal = w->temporal / (num_vertices * (frames - 1));
    if (sted_s)
        *sted_s = spatial;
    if (sted_t)
        *sted_t = temporal;
    return sqrt(spatial * spatial + STED_C * STED_C * temporal * temporal);
}

stm_status stm_metric_sted(uint32_t num_vertices, uint64_t num_frames,
                           const float *original, const float *decoded, size_t num_cells,
                           const uint8_t *cell_types, const uint32_t *cell_offsets,
                           const uint32_t *connectivity, const stm_allocator *allocator,
                           double *sted, double *sted_s, double *sted_t)
{
    stm__mem mem;
    stm__graph graph;
    stm__sted w;
    size_t per_frame, f;
    double value, s, t;
    stm_status st;
    if (!sted)
        return STM_ERROR_INVALID_ARGUMENT;
    st = check_mesh_animation(num_vertices, num_frames, original, decoded, num_cells,
                              cell_types, cell_offsets, connectivity);
    if (st != STM_OK)
        return st;
    stm__mem_init(&mem, allocator);
    memset(&graph, 0, sizeof(graph));
    st = stm__graph_build(&mem, &graph, num_vertices, num_cells, cell_types, cell_offsets,
                          connectivity);
    if (st != STM_OK)
        return st;
    st = stm__sted_init(&w, &mem, &graph, 0);
    if (st == STM_OK) {
        st = stm__sted_begin(&w, num_frames, original, NULL, NULL);
        if (st == STM_OK) {
            per_frame = (size_t)3 * num_vertices;
            for (f = 0; f < (size_t)num_frames; f++)
                stm__sted_add(&w, decoded + f * per_frame);
            value = stm__sted_value(&w, &s, &t);
            *sted = value;
            if (sted_s)
                *sted_s = s;
            if (sted_t)
                *sted_t = t;
        }
        stm__sted_free(&w);
    }
    stm__graph_free(&mem, &graph);
    return st;
}

/* ---------------------------------------------------------------------------------
 * Vertex-normal error
 * ------------------------------------------------------------------------------ */

#define NORMAL_DEG_PER_RAD (180.0 / 3.14159265358979323846)
/* The percentile's histogram: bins of 0.001 degree over [0, 180]; the last bin also
 * holds 180 itself.  2 x 180 000 entries (2.9 MB) whatever the input's size. */
#define NORMAL_BINS_PER_DEG 1000
#define NORMAL_BINS (180 * NORMAL_BINS_PER_DEG)
#define NO_POINT UINT32_MAX

static void normal_free_all(stm__normal *w)
{
    stm__free(&w->mem, w->faces);
    stm__free(&w->mem, w->on_face);
    stm__free(&w->mem, w->sum_a);
    stm__free(&w->mem, w->sum_b);
    stm__free(&w->mem, w->bin_count);
    stm__free(&w->mem, w->bin_max);
    stm__free(&w->mem, w->est_normals);
    w->est_normals = NULL;
    w->est_ready = 0;
    w->faces = NULL;
    w->on_face = NULL;
    w->sum_a = w->sum_b = w->bin_max = NULL;
    w->bin_count = NULL;
}

void stm__normal_free(stm__normal *w)
{
    normal_free_all(w);
}

static int by_key(const void *pa, const void *pb)
{
    const uint32_t *a = ((const stm__solid_face *)pa)->key,
                   *b = ((const stm__solid_face *)pb)->key;
    int k;
    for (k = 0; k < 4; k++)
        if (a[k] != b[k])
            return a[k] < b[k] ? -1 : 1;
    return 0;
}

/* Appends the faces of a table (3D faces or 2D tiles) of one cell to w->faces. */
static void append_faces(stm__normal *w, const uint8_t (*table)[4], size_t count,
                         const uint32_t *p)
{
    size_t f;
    for (f = 0; f < count; f++) {
        stm__solid_face *face = &w->faces[w->num_faces++];
        int k, m;
        for (k = 0; k < 4; k++)
            face->points[k] = table[f][k] == 255 ? NO_POINT : p[table[f][k]];
        /* Insertion sort of 4 (NO_POINT sorts last). */
        for (k = 0; k < 4; k++) {
            uint32_t x = face->points[k];
            for (m = k; m > 0 && face->key[m - 1] > x; m--)
                face->key[m] = face->key[m - 1];
            face->key[m] = x;
        }
    }
}

/* Collects the faces of the 3D cells and keeps those no other 3D cell has (the same
 * points, in any order): a face two cells share is inside the volume, and shading
 * shows only the outside.  Then appends the linear pieces of the 2D quadratic cells
 * (stm__cell_tiles), which are surfaces as they are, as the linear 2D cells are. */
static stm_status collect_boundary_faces(stm__normal *w, size_t num_cells,
                                         const uint8_t *types, const uint32_t *offsets,
                                         const uint32_t *points)
{
    size_t total = 0, c, i, j, kept;
    if (!types)
        return STM_OK; /* all polygons */
    for (c = 0; c < num_cells; c++) {
        size_t count, tiles;
        stm__cell_faces(types[c], &count);
        stm__cell_tiles(types[c], &tiles);
        if (!stm__add_size(total, count + tiles, &total))
            return STM_ERROR_OUT_OF_MEMORY;
    }
    if (total == 0)
        return STM_OK;
    w->faces = (stm__solid_face *)stm__alloc_array(&w->mem, total, sizeof(stm__solid_face));
    if (!w->faces)
        return STM_ERROR_OUT_OF_MEMORY;
    for (c = 0; c < num_cells; c++) {
        size_t count;
        const uint8_t(*table)[4] = stm__cell_faces(types[c], &count);
        append_faces(w, table, count, points + offsets[c]);
    }
    qsort(w->faces, w->num_faces, sizeof(stm__solid_face), by_key);
    kept = 0;
    for (i = 0; i < w->num_faces; i = j) {
        for (j = i + 1; j < w->num_faces && by_key(&w->faces[i], &w->faces[j]) == 0; j++)
            ;
        if (j == i + 1)
            w->faces[kept++] = w->faces[i];
    }
    w->num_faces = kept;
    for (c = 0; c < num_cells; c++) {
        size_t count;
        const uint8_t(*table)[4] = stm__cell_tiles(types[c], &count);
        append_faces(w, table, count, points + offsets[c]);
    }
    return STM_OK;
}

/* One point of a frame: offset + xyz in double (offset NULL: 0). */
static void frame_point(double *q, const float *xyz, const double *offset, uint32_t i)
{
    size_t k = (size_t)3 * i;
    q[0] = (double)xyz[k] + (offset ? offset[k] : 0.0);
    q[1] = (double)xyz[k + 1] + (offset ? offset[k + 1] : 0.0);
    q[2] = (double)xyz[k + 2] + (offset ? offset[k + 2] : 0.0);
}

/* Adds the normal (p1-p0) x (p2-p0) of triangle (i0, i1, i2) of a frame to the sums
 * of its three vertices. */
static void add_triangle(double *sum, const float *xyz, const double *offset, uint32_t i0,
                         uint32_t i1, uint32_t i2)
{
    double p0[3], p1[3], p2[3];
    double ux, uy, uz, vx, vy, vz, nx, ny, nz;
    double *s;
    frame_point(p0, xyz, offset, i0);
    frame_point(p1, xyz, offset, i1);
    frame_point(p2, xyz, offset, i2);
    ux = p1[0] - p0[0], uy = p1[1] - p0[1], uz = p1[2] - p0[2];
    vx = p2[0] - p0[0], vy = p2[1] - p0[1], vz = p2[2] - p0[2];
    nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    s = sum + (size_t)3 * i0;
    s[0] += nx, s[1] += ny, s[2] += nz;
    s = sum + (size_t)3 * i1;
    s[0] += nx, s[1] += ny, s[2] += nz;
    s = sum + (size_t)3 * i2;
    s[0] += nx, s[1] += ny, s[2] += nz;
}

/* Adds the fan of the first point of a face of n points to both frames' sums (and
 * marks its vertices when `mark` is not NULL). */
static void add_face(stm__normal *w, const float *a, const double *a_off, const float *b,
                     const double *b_off, const uint32_t *p, uint32_t n, uint8_t *mark)
{
    uint32_t i;
    for (i = 1; i + 1 < n; i++) {
        add_triangle(w->sum_a, a, a_off, p[0], p[i], p[i + 1]);
        add_triangle(w->sum_b, b, b_off, p[0], p[i], p[i + 1]);
    }
    if (mark && n >= 3)
        for (i = 0; i < n; i++)
            mark[p[i]] = 1;
}

static int is_face_cell(const uint8_t *types, size_t c)
{
    return !types || types[c] == STM_CELL_TRIANGLE || types[c] == STM_CELL_QUAD ||
           types[c] == STM_CELL_POLYGON;
}

/* The angle in degrees between two non-zero vectors, from atan2 of the normalised
 * vectors' cross and dot products: accurate near 0 and 180 degrees, where acos of the
 * dot product is not. */
static double angle_deg(const double *a, const double *b)
{
    double la = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    double lb = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    double ax = a[0] / la, ay = a[1] / la, az = a[2] / la;
    double bx = b[0] / lb, by = b[1] / lb, bz = b[2] / lb;
    double cx = ay * bz - az * by, cy = az * bx - ax * bz, cz = ax * by - ay * bx;
    double deg = atan2(sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz) *
                 NORMAL_DEG_PER_RAD;
    return deg < 180.0 ? deg : 180.0;
}

static int is_zero(const double *v)
{
    return v[0] == 0.0 && v[1] == 0.0 && v[2] == 0.0;
}

/* Counts the angle between one vertex's two normals (or a degenerate vertex) into the
 * running mean, maximum and histogram. */
static void tally_angle(stm__normal *w, const double *na, const double *nb)
{
    double deg;
    size_t bin;
    if (is_zero(na) || is_zero(nb)) {
        w->degenerate++;
        return;
    }
    deg = angle_deg(na, nb);
    w->sum += deg;
    if (deg > w->max_deg)
        w->max_deg = deg;
    bin = (size_t)(deg * NORMAL_BINS_PER_DEG);
    if (bin >= NORMAL_BINS)
        bin = NORMAL_BINS - 1;
    w->bin_count[bin]++;
    if (deg > w->bin_max[bin])
        w->bin_max[bin] = deg;
    w->counted++;
}

stm_status stm__normal_init(stm__normal *w, const stm__mem *mem, uint32_t num_vertices,
                            const stm__cells *cells)
{
    size_t per_frame = (size_t)3 * num_vertices, c, i;
    stm_status st;
    memset(w, 0, sizeof(*w));
    w->mem = *mem;
    w->cells = cells;
    w->num_vertices = num_vertices;
    st = collect_boundary_faces(w, cells->num_cells, cells->types, cells->offsets,
                                cells->points);
    if (st == STM_OK) {
        w->on_face = (uint8_t *)stm__calloc_array(&w->mem, num_vertices, 1);
        w->sum_a = (double *)stm__alloc_array(&w->mem, per_frame, sizeof(double));
        w->sum_b = (double *)stm__alloc_array(&w->mem, per_frame, sizeof(double));
        w->bin_count = (uint64_t *)stm__calloc_array(&w->mem, NORMAL_BINS, sizeof(uint64_t));
        w->bin_max = (double *)stm__calloc_array(&w->mem, NORMAL_BINS, sizeof(double));
        if (!w->on_face || !w->sum_a || !w->sum_b || !w->bin_count || !w->bin_max)
            st = STM_ERROR_OUT_OF_MEMORY;
    }
    if (st != STM_OK) {
        normal_free_all(w);
        return st;
    }
    /* The faces are the same in every frame: mark their vertices once. */
    for (c = 0; c < cells->num_cells; c++)
        if (is_face_cell(cells->types, c) && cells->offsets[c + 1] - cells->offsets[c] >= 3)
            for (i = cells->offsets[c]; i < cells->offsets[c + 1]; i++)
                w->on_face[cells->points[i]] = 1;
    for (c = 0; c < w->num_faces; c++)
        for (i = 0; i < (w->faces[c].points[3] == NO_POINT ? 3u : 4u); i++)
            w->on_face[w->faces[c].points[i]] = 1;
    for (i = 0; i < num_vertices; i++)
        w->faceless += !w->on_face[i];
    stm__normal_reset(w);
    return STM_OK;
}

void stm__normal_reset(stm__normal *w)
{
    memset(w->bin_count, 0, NORMAL_BINS * sizeof(uint64_t));
    memset(w->bin_max, 0, NORMAL_BINS * sizeof(double));
    w->sum = 0.0;
    w->max_deg = 0.0;
    w->counted = w->degenerate = 0;
}

void stm__normal_add(stm__normal *w, const float *original, const double *original_offset,
                     const float *decoded, const double *decoded_offset)
{
    const stm__cells *cells = w->cells;
    size_t per_frame = (size_t)3 * w->num_vertices, c, i;
    uint32_t v;
    memset(w->sum_a, 0, per_frame * sizeof(double));
    memset(w->sum_b, 0, per_frame * sizeof(double));
    for (c = 0; c < cells->num_cells; c++)
        if (is_face_cell(cells->types, c))
            add_face(w, original, original_offset, decoded, decoded_offset,
                     cells->points + cells->offsets[c],
                     cells->offsets[c + 1] - cells->offsets[c], NULL);
    for (i = 0; i < w->num_faces; i++) {
        const uint32_t *p = w->faces[i].points;
        add_face(w, original, original_offset, decoded, decoded_offset, p,
                 p[3] == NO_POINT ? 3 : 4, NULL);
    }
    for (v = 0; v < w->num_vertices; v++) {
        const double *na = w->sum_a + (size_t)3 * v, *nb = w->sum_b + (size_t)3 * v;
        if (w->on_face[v])
            tally_angle(w, na, nb);
    }
}

/* The vertex-normal sums of one frame (every face). */
static void frame_sums(stm__normal *w, const float *xyz, const double *offset, double *sum)
{
    const stm__cells *cells = w->cells;
    size_t c, i;
    uint32_t k;
    memset(sum, 0, (size_t)3 * w->num_vertices * sizeof(double));
    for (c = 0; c < cells->num_cells; c++)
        if (is_face_cell(cells->types, c)) {
            const uint32_t *p = cells->points + cells->offsets[c];
            uint32_t n = cells->offsets[c + 1] - cells->offsets[c];
            for (k = 1; k + 1 < n; k++)
                add_triangle(sum, xyz, offset, p[0], p[k], p[k + 1]);
        }
    for (i = 0; i < w->num_faces; i++) {
        const uint32_t *p = w->faces[i].points;
        uint32_t n = p[3] == NO_POINT ? 3 : 4;
        for (k = 1; k + 1 < n; k++)
            add_triangle(sum, xyz, offset, p[0], p[k], p[k + 1]);
    }
}

void stm__normal_forget_estimate(stm__normal *w)
{
    w->est_ready = 0;
}

stm_status stm__normal_estimate(stm__normal *w, const float *original,
                                const double *original_offset, const float *decoded,
                                const double *decoded_offset, uint64_t num_frames,
                                uint32_t stride, stm_normal_error *result)
{
    size_t per_frame = (size_t)3 * w->num_vertices, n, f, c, i;
    uint32_t v;
    if (stride < 1)
        stride = 1;
    n = ((size_t)num_frames + stride - 1) / stride;
    if (!w->est_ready || w->est_stride != stride || w->est_count != n) {
        stm__free(&w->mem, w->est_normals);
        w->est_normals = (float *)stm__alloc_array(&w->mem, n * per_frame + 1, sizeof(float));
        if (!w->est_normals)
            return STM_ERROR_OUT_OF_MEMORY;
        for (c = 0, f = 0; f < (size_t)num_frames; f += stride, c++) {
            float *out = w->est_normals + c * per_frame;
            frame_sums(w, original + f * per_frame, original_offset, w->sum_a);
            for (i = 0; i < per_frame; i++)
                out[i] = (float)w->sum_a[i];
        }
        w->est_stride = stride;
        w->est_count = n;
        w->est_ready = 1;
    }
    stm__normal_reset(w);
    for (c = 0, f = 0; f < (size_t)num_frames; f += stride, c++) {
        const float *na_f = w->est_normals + c * per_frame;
        frame_sums(w, decoded + f * per_frame, decoded_offset, w->sum_b);
        for (v = 0; v < w->num_vertices; v++) {
            double na[3];
            const double *nb = w->sum_b + (size_t)3 * v;
            if (!w->on_face[v])
                continue;
            na[0] = na_f[3 * v], na[1] = na_f[3 * v + 1], na[2] = na_f[3 * v + 2];
            tally_angle(w, na, nb);
        }
    }
    stm__normal_value(w, result);
    return STM_OK;
}

void stm__normal_value(const stm__normal *w, stm_normal_error *result)
{
    stm_normal_error r;
    memset(&r, 0, sizeof(r));
    r.counted = w->counted;
    r.degenerate = w->degenerate;
    r.faceless = w->faceless;
    if (r.counted == 0) {
        r.mean_deg = r.p95_deg = r.max_deg = NAN;
    } else {
        /* Nearest rank: the k-th smallest angle, k = ceil(0.95 N) = N - floor(N / 20)
         * (exact in integers). */
        uint64_t k = r.counted - r.counted / 20, seen = 0;
        size_t bin = 0;
        while (seen + w->bin_count[bin] < k)
            seen += w->bin_count[bin++];
        r.p95_deg = w->bin_max[bin];
        r.mean_deg = w->sum / (double)r.counted;
        r.max_deg = w->max_deg;
    }
    *result = r;
}

stm_status stm_metric_normal_error(uint32_t num_vertices, uint64_t num_frames,
                                   const float *original, const float *decoded,
                                   size_t num_cells, const uint8_t *cell_types,
                                   const uint32_t *cell_offsets,
                                   const uint32_t *connectivity,
                                   const stm_allocator *allocator, stm_normal_error *result)
{
    stm__normal w;
    stm__cells cells;
    stm__mem mem;
    size_t per_frame = (size_t)3 * num_vertices, f;
    stm_status st;
    if (!result)
        return STM_ERROR_INVALID_ARGUMENT;
    st = check_mesh_animation(num_vertices, num_frames, original, decoded, num_cells,
                              cell_types, cell_offsets, connectivity);
    if (st != STM_OK)
        return st;
    /* The caller's cells, by pointer (nothing is written through them). */
    memset(&cells, 0, sizeof(cells));
    cells.num_cells = num_cells;
    cells.types = (uint8_t *)(uintptr_t)cell_types;
    cells.offsets = (uint32_t *)(uintptr_t)cell_offsets;
    cells.points = (uint32_t *)(uintptr_t)connectivity;
    stm__mem_init(&mem, allocator);
    st = stm__normal_init(&w, &mem, num_vertices, &cells);
    if (st != STM_OK)
        return st;
    for (f = 0; f < (size_t)num_frames; f++)
        stm__normal_add(&w, original + f * per_frame, NULL, decoded + f * per_frame, NULL);
    stm__normal_value(&w, result);
    stm__normal_free(&w);
    return STM_OK;
}

/* ---------------------------------------------------------------------------------
 * Rate
 * ------------------------------------------------------------------------------ */

double stm_metric_bpvf(uint64_t bytes, uint32_t num_vertices, uint64_t num_frames)
{
    if (num_vertices == 0 || num_frames == 0)
        return 0.0;
    return 8.0 * (double)bytes / ((double)num_vertices * (double)num_frames);
}
