/*
 * segment_fixed.c - the paper's "Adapted PCA" baseline (Section 5.3.1): the sequence
 * is cut into temporal blocks of the same length (the idea of Lalo et al. [30]) and
 * every block is one vertex group.  The last block holds the remaining frames.
 */
#include "segmenter.h"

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
