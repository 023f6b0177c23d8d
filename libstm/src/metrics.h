/*
 * metrics.h - the sums behind the error figures, frame by frame, so that the encoder
 * (which measures every segment it writes, format 1.2's segment record), the decoder
 * (which combines the records) and the public metrics (metrics.c) count alike.
 */
#ifndef STM_METRICS_H
#define STM_METRICS_H

#include "internal.h"
#include "mesh.h"

/* Running sums over frames (docs/metrics.md): squared error, squared spread about each
 * frame's centroid, largest coordinate error, squared motion error and squared motion
 * (the displacement from a reference frame, original and decoded). */
typedef struct stm__error_sums {
    double kg_num, kg_den, max_error, motion_num, motion_den;
    uint64_t num_frames;
} stm__error_sums;

/* Adds one frame of V vertices; `ref` and `ref_decoded` (one frame each) may be NULL,
 * which adds nothing to the motion sums. */
void stm__error_sums_add(stm__error_sums *s, uint32_t num_vertices, const float *original,
                         const float *decoded, const float *ref, const float *ref_decoded);

/* The same for a frame coded as a displacement (format 1.2): positions are ref + d
 * (original) and ref + ref_err + d_hat (decoded), ref and ref_err in double; the motion
 * is measured from d_hat0, the decoded displacement of the file's first frame (whose
 * original displacement is 0; NULL: 0 too). */
void stm__error_sums_add_displaced(stm__error_sums *s, uint32_t num_vertices, const float *d,
                                   const float *d_hat, const double *ref,
                                   const double *ref_err, const float *d_hat0);

/* Combines recorded sums into public figures: stats->kg_num etc. are added, max_error
 * is the larger, sted is frame-weighted (NaN stays NaN), num_frames added; call
 * stm__stats_finish once all are in. */
void stm__stats_start(stm_error_stats *stats);
void stm__stats_add(stm_error_stats *stats, double kg_num, double kg_den, double max_error,
                    double motion_num, double motion_den, double sted, uint64_t num_frames,
                    uint32_t missed);
void stm__stats_finish(stm_error_stats *stats);

/* STED (Eq. 10, docs/metrics.md) measured frame by frame, so that the encoder can
 * record it for every segment it writes without holding the decoded segment: the
 * original frames are at hand, the decoded ones come one at a time.  stm_metric_sted
 * is this too, so the two agree to the bit. */
typedef struct stm__sted {
    stm__mem mem;
    const stm__graph *graph;   /* the edges; not owned */
    uint32_t *edge_ends;       /* 2 per edge: the endpoints of edge e */
    uint32_t *adj_edge;        /* the edge id of each entry of graph->adj */
    size_t *nbr_start;         /* V + 1: N(v) is nbr_edges[nbr_start[v] .. nbr_start[v+1]-1] */
    uint32_t *nbr_edges;
    double *length;            /* 2E: of the current frame, each edge's original length
                                * and its relative difference, side by side (one
                                * neighbourhood reads both) */
    float *previous;           /* 3V: the decoded frame before the current one */
    double *window;            /* V: the running sums of the speed normaliser */
    size_t window_first, window_last; /* the frames of the last window */
    const float *original;     /* the segment's original frames, num_frames of them */
    const double *original_offset, *decoded_offset; /* 3V or NULL: added to positions */
    uint64_t num_frames, frame;
    double diameter2, spatial, temporal;
    /* stm__sted_estimate's original side (edge lengths; speeds and window means),
     * kept from one estimate of a segment to the next. */
    float *est_length, *est_speed;
    uint32_t est_stride;
    size_t est_count;
    int est_ready;
} stm__sted;

/* Numbers the graph's edges and builds every vertex's neighbourhood (once per mesh).
 * STM_ERROR_UNSUPPORTED if the neighbourhoods would hold more than `limit` edge ids
 * (0: no limit; high valence makes them grow with its square),
 * STM_ERROR_OUT_OF_MEMORY; either way nothing is left allocated. */
stm_status stm__sted_init(stm__sted *w, const stm__mem *mem, const stm__graph *graph,
                          size_t limit);
/* Starts a segment of `num_frames` original frames (3V floats each, positions being
 * original_offset + frame; the decoded ones decoded_offset + frame, offsets NULL for 0,
 * kept by pointer): the diameter of frame 0.  STM_ERROR_INVALID_ARGUMENT if frame 0 is
 * a single point with more than one frame (no length scale), STM_ERROR_OUT_OF_MEMORY. */
stm_status stm__sted_begin(stm__sted *w, uint64_t num_frames, const float *original,
                           const double *original_offset, const double *decoded_offset);
/* Adds the next decoded frame, in order from 0. */
void stm__sted_add(stm__sted *w, const float *decoded);
/* STED of the frames added (all num_frames of them), its parts when not NULL. */
double stm__sted_value(const stm__sted *w, double *sted_s, double *sted_t);
/* An estimate of the STED of a whole segment (begun; nothing need be added) from
 * frames 0, stride, 2 stride, ... of `decoded` (num_frames x 3V floats; those frames
 * and the ones before them are read): their spatial terms and their temporal terms
 * (each against the frame before it), the original's side kept in float from the
 * first estimate after stm__sted_begin.  stride 1 is the STED of every frame up to
 * that rounding and the order of the sums.  The encoder's visual default searches its
 * step on it.  STM_ERROR_OUT_OF_MEMORY. */
stm_status stm__sted_estimate(stm__sted *w, const float *decoded, uint32_t stride,
                              double *sted);
void stm__sted_free(stm__sted *w);

/* The vertex-normal error (stm_metric_normal_error(), docs/metrics.md) measured frame
 * by frame, so that the encoder can check a segment's against a target while it
 * decodes it; stm_metric_normal_error is this too, so the two agree to the bit. */
typedef struct stm__solid_face {
    uint32_t key[4];    /* the points sorted: the key that finds shared faces */
    uint32_t points[4]; /* in order; UINT32_MAX for the 4th of a triangle */
} stm__solid_face;

typedef struct stm__normal {
    stm__mem mem;
    const stm__cells *cells;   /* not owned */
    uint32_t num_vertices, faceless;
    stm__solid_face *faces;    /* the boundary faces of the 3D cells (num_faces) */
    size_t num_faces;
    uint8_t *on_face;          /* V: 1 for a vertex of some face */
    double *sum_a, *sum_b;     /* 3V: the original's and the decoded vertex normals */
    uint64_t *bin_count;       /* the percentile's histogram (0.001-degree bins) */
    double *bin_max;           /* the largest angle each bin received */
    double sum, max_deg;
    uint64_t counted, degenerate;
    /* stm__normal_estimate's original vertex normals (float), until forgotten. */
    float *est_normals;
    uint32_t est_stride;
    size_t est_count;
    int est_ready;
} stm__normal;

/* Collects the faces of `cells` (kept by pointer) and starts empty (2.9 MB for the
 * histogram whatever the mesh).  STM_ERROR_OUT_OF_MEMORY leaves nothing allocated. */
stm_status stm__normal_init(stm__normal *w, const stm__mem *mem, uint32_t num_vertices,
                            const stm__cells *cells);
/* Forgets the frames added (a new segment). */
void stm__normal_reset(stm__normal *w);
/* Adds one frame pair: positions are offset + frame (offsets 3V or NULL for 0). */
void stm__normal_add(stm__normal *w, const float *original, const double *original_offset,
                     const float *decoded, const double *decoded_offset);
/* The figures of the frames added since the last reset. */
void stm__normal_value(const stm__normal *w, stm_normal_error *result);
void stm__normal_free(stm__normal *w);
/* The figures of frames 0, stride, 2 stride, ... of a segment (num_frames frames of
 * 3V floats each, positions offset + frame), added since a reset of its own: an
 * estimate of the segment's for the visual default's search.  The original's normals
 * are kept (float) from one call to the next until stm__normal_forget_estimate (a new
 * segment).  STM_ERROR_OUT_OF_MEMORY. */
stm_status stm__normal_estimate(stm__normal *w, const float *original,
                                const double *original_offset, const float *decoded,
                                const double *decoded_offset, uint64_t num_frames,
                                uint32_t stride, stm_normal_error *result);
void stm__normal_forget_estimate(stm__normal *w);

/* 100 sqrt(num / den), NaN when den is not positive. */
double stm__percent(double num, double den);

#endif /* STM_METRICS_H */
