/*
 * parallel.c - opt-in worker threads for independent tasks (Section 4.3, "Parallel
 * computing": the vertex groups of Algorithm 2 are independent).
 *
 * Threads are created for one call and joined before it returns; nothing is shared
 * between calls, so there is no global state.  Tasks are handed out in index order
 * from a counter under a mutex; each task must write only its own outputs.
 */
#include "parallel.h"

#include <pthread.h>

#define STM__MAX_THREADS 256

typedef struct pool {
    pthread_mutex_t lock;
    uint32_t next, count, failed_index;
    stm_status failed;
    stm__task_fn fn;
    void *ctx;
} pool;

static void *worker(void *arg)
{
    pool *p = (pool *)arg;
    for (;;) {
        uint32_t i;
        stm_status st;
        pthread_mutex_lock(&p->lock);
        i = p->next < p->count ? p->next++ : p->count;
        pthread_mutex_unlock(&p->lock);
        if (i == p->count)
            return NULL;
        st = p->fn(p->ctx, i);
        if (st != STM_OK) {
            pthread_mutex_lock(&p->lock);
            if (i < p->failed_index) {
                p->failed_index = i;
                p->failed = st;
            }
            pthread_mutex_unlock(&p->lock);
        }
    }
}

stm_status stm__parallel_for(uint32_t threads, uint32_t count, stm__task_fn fn, void *ctx)
{
    pthread_t ids[STM__MAX_THREADS];
    uint32_t started = 0, t, i;
    pool p;
    if (threads > count)
        threads = count;
    if (threads > STM__MAX_THREADS)
        threads = STM__MAX_THREADS;
    if (threads <= 1) {
        for (i = 0; i < count; i++) {
            stm_status st = fn(ctx, i);
            if (st != STM_OK)
                return st;
        }
        return STM_OK;
    }
    if (pthread_mutex_init(&p.lock, NULL) != 0)
        return stm__parallel_for(1, count, fn, ctx);
    p.next = 0;
    p.count = count;
    p.failed_index = count;
    p.failed = STM_OK;
    p.fn = fn;
    p.ctx = ctx;
    /* The calling thread is one of the workers; a thread that cannot be started
     * only means fewer workers. */
    for (t = 0; t + 1 < threads; t++)
        if (pthread_create(&ids[started], NULL, worker, &p) == 0)
            started++;
    worker(&p);
    for (t = 0; t < started; t++)
        pthread_join(ids[t], NULL);
    pthread_mutex_destroy(&p.lock);
    return p.failed;
}
