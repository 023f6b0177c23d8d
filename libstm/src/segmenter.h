/*
 * segmenter.h - the interface between the streaming encoder (Section 4.5) and a
 * spatio-temporal segmentation.
 *
 * The encoder buffers frames and asks the segmenter, whenever new frames arrive,
 * whether the front of the buffer forms a complete segment.  A segmenter answers with
 * a plan: how many frames from the front of the buffer form the segment, the case of
 * Section 4.5 (0 for fixed blocks), the vertex groups and, per group, the vertices the
 * PCA is fitted on (the group grown by its eta-ring, Section 4.4).  The codec and the
 * container never see how the plan was made, so the fixed-block baseline
 * (segment_fixed.c) and the paper's adaptive segmentation plug in the same way.
 */
#ifndef STM_SEGMENTER_H
#define STM_SEGMENTER_H

#include "internal.h"
#include "mesh.h"
#include "params.h"

typedef struct stm__segment_plan {
    uint32_t num_frames;        /* frames from the front of the buffer, >= 1 */
    uint32_t seg_case;          /* 0 = fixed block, 1..4 = cases I..IV (Section 4.5) */
    uint32_t num_groups;        /* >= 1 */
    /* Group of every vertex (num_vertices entries); NULL means one group. */
    const uint32_t *labels;
    /* Per group g: the vertices of the group, sorted, and the vertices the PCA is fit
     * on (a sorted superset).  With one group and no labels both may be NULL,
     * meaning every vertex. */
    const uint32_t *const *own;
    const uint32_t *num_own;
    const uint32_t *const *fit;
    const uint32_t *num_fit;
} stm__segment_plan;

typedef struct stm__segmenter stm__segmenter;

typedef struct stm__segmenter_ops {
    /* The most frames the segmenter may need buffered before it can plan. */
    uint32_t (*max_buffered)(const stm__segmenter *s);
    /* Plans the segment at the front of the buffer.  Returns STM_OK with
     * plan->num_frames = 0 when it needs more frames (never when `final` is set:
     * then all remaining frames must eventually be planned).  The plan stays valid
     * until the next call. */
    stm_status (*plan)(stm__segmenter *s, const stm__frames_view *buffered, int final,
                       stm__segment_plan *plan, char *detail);
    void (*destroy)(stm__segmenter *s);
} stm__segmenter_ops;

struct stm__segmenter {
    const stm__segmenter_ops *ops;
    const stm__mem *mem;
};

/* Section 5.3.1, "Adapted PCA": blocks of STM_PARAM_BLOCK_FRAMES frames, one group. */
stm_status stm__segmenter_fixed_create(const stm__mem *mem, const stm__params *params,
                                       const stm__graph *graph, stm__segmenter **out);

/* Long blocks for codec 3 (STM_PARAM_MODE = 2): STM_PARAM_LONG_BLOCK_FRAMES frames,
 * fewer when the buffer would exceed STM_PARAM_BUFFER_MB (12 bytes per vertex and
 * frame, plus extra_frame_bytes per frame: the time-varying arrays); one group. */
stm_status stm__segmenter_long_create(const stm__mem *mem, const stm__params *params,
                                      const stm__graph *graph, double extra_frame_bytes,
                                      stm__segmenter **out);

/* Sections 4.1-4.5: the paper's adaptive spatio-temporal segmentation
 * (segment_adaptive.c). */
stm_status stm__segmenter_adaptive_create(const stm__mem *mem, const stm__params *params,
                                          const stm__graph *graph, stm__segmenter **out);

#endif
