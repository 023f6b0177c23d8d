/*
 * segment_fixed.c - the paper's "Adapted PCA" baseline (Section 5.3.1): the sequence
 * is cut into temporal blocks of the same length (the idea of Lalo et al. [30]) and
 * every block is one vertex group.  The last block holds the remaining frames.
 * Long blocks (STM_PARAM_MODE = 2) are the same with another length: the trajectory codec
 * (codec 3) loses bits at every temporal cut (docs/codec.md).
 */
#include "segmenter.h"

#include <math.h>

typedef struct fixed_segmenter {
    stm__segmenter base;
    uint32_t block;
} fixed_segmenter;

static uint32_t fixed_max_buffered(const stm__segmenter *s)
{
    return ((const fixed_segmenter *)s)->block;
}

static stm_status fixed_plan(stm__segmenter *s, const stm__frames_view *buffered, int final,
                             stm__segment_plan *plan, char *detail)
{
    const fixed_segmenter *f = (const fixed_segmenter *)s;
    (void)detail;
    memset(plan, 0, sizeof(*plan));
    plan->num_groups = 1;
    plan->seg_case = 0;
    if (buffered->tau >= f->block)
        plan->num_frames = f->block;
    else if (final)
        plan->num_frames = buffered->tau;
    return STM_OK;
}

static void fixed_destroy(stm__segmenter *s)
{
    if (s)
        stm__free(s->mem, s);
}

static const stm__segmenter_ops fixed_ops = {fixed_max_buffered, fixed_plan, fixed_destroy};

stm_status stm__segmenter_fixed_create(const stm__mem *mem, const stm__params *params,
                                       const stm__graph *graph, stm__segmenter **out)
{
    fixed_segmenter *f = (fixed_segmenter *)stm__alloc(mem, sizeof(*f));
    (void)graph;
    *out = NULL;
    if (!f)
        return STM_ERROR_OUT_OF_MEMORY;
    f->base.ops = &fixed_ops;
    f->base.mem = mem;
    f->block = stm__param_u32(params, STM_PARAM_BLOCK_FRAMES);
    *out = &f->base;
    return STM_OK;
}

stm_status stm__segmenter_long_create(const stm__mem *mem, const stm__params *params,
                                      const stm__graph *graph, double extra_frame_bytes,
                                      stm__segmenter **out)
{
    stm_status st = stm__segmenter_fixed_create(mem, params, graph, out);
    if (st == STM_OK) {
        /* The buffer budget caps the block: 12 bytes per vertex and frame, and the
         * frames of the time-varying arrays. */
        double budget = stm__param_get(params, STM_PARAM_BUFFER_MB) * 1048576.0;
        double frames = floor(budget / (12.0 * (graph->num_vertices ? graph->num_vertices : 1) +
                                        extra_frame_bytes));
        uint32_t block = stm__param_u32(params, STM_PARAM_LONG_BLOCK_FRAMES);
        if (frames < block)
            block = frames < 2 ? 2 : (uint32_t)frames;
        ((fixed_segmenter *)*out)->block = block;
    }
    return st;
}
