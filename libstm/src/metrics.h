/*
 * metrics.h - the sums behind the error figures, frame by frame, so that the encoder
 * (which measures every segment it writes, format 1.2's segment record), the decoder
 * (which combines the records) and the public metrics (metrics.c) count alike.
 */
#ifndef STM_METRICS_H
#define STM_METRICS_H

#include "internal.h"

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

/* 100 sqrt(num / den), NaN when den is not positive. */
double stm__percent(double num, double den);

#endif /* STM_METRICS_H */
