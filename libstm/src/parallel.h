/*
 * parallel.h - opt-in worker threads for independent tasks (parallel.c), used by the
 * paper's segmentation (Section 4.3, "Parallel computing") and by every payload codec
 * that fits its vertex groups independently.
 */
#ifndef STM_PARALLEL_H
#define STM_PARALLEL_H

#include "internal.h"

/* Runs fn(ctx, i) for i in [0, count) on up to `threads` threads (the calling thread
 * included); returns the first non-OK status in index order.  threads <= 1 runs
 * everything in the calling thread.  Each task must write only its own outputs, so
 * that the results do not depend on the thread count. */
typedef stm_status (*stm__task_fn)(void *ctx, uint32_t i);
stm_status stm__parallel_for(uint32_t threads, uint32_t count, stm__task_fn fn, void *ctx);

#endif /* STM_PARALLEL_H */
