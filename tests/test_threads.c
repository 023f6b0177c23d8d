/*
 * test_threads.c - "different objects may be used from different threads at once"
 * (stm.h): several threads each encode and decode with their own objects, at the same
 * time, and get what one thread alone gets.  Run by ctest, and under ThreadSanitizer
 * by scripts/sanitize.sh (OpenBLAS starts its own threads, uninstrumented: that run
 * sets OPENBLAS_NUM_THREADS=1 and uses tests/tsan.supp).
 *
 * Decoding is plain C: frames must be bitwise equal.  Encoding calls LAPACK, whose
 * result may depend on the CPU kernel OpenBLAS picks: the frames decoded from a
 * thread's encoding must match the lone encoding's to float rounding, and the bytes
 * are compared exactly (a difference is reported, and fails only the bitwise check
 * of the decoder).
 */
#include "stm.h"
#include "golden_source.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NX 12
#define NY 9
#define FRAMES 40
#define THREADS 4
#define ROUNDS 3

typedef struct bytes {
    uint8_t *data;
    size_t size, cap;
} bytes;

static int append(void *opaque, const void *data, size_t size)
{
    bytes *b = (bytes *)opaque;
    if (b->size + size > b->cap) {
        size_t cap = b->cap ? 2 * b->cap : 4096;
        uint8_t *grown;
        while (cap < b->size + size)
            cap *= 2;
        grown = (uint8_t *)realloc(b->data, cap);
        if (!grown)
            return 1;
        b->data = grown;
        b->cap = cap;
    }
    memcpy(b->data + b->size, data, size);
    b->size += size;
    return 0;
}

static float source[3 * NX * NY * FRAMES];
static uint32_t tris[3 * 2 * (NX - 1) * (NY - 1)];
static size_t num_tris;

/* The configurations the threads alternate between: fixed blocks in float32 and
 * quantized, and the adaptive segmentation with 3 worker threads of its own (its
 * Algorithm 2 and group PCAs then run on threads inside each encoder). */
#define CONFIGS 4
static const double quant_bits[CONFIGS] = {0, 12, 0, 0};
static const double mode[CONFIGS] = {0, 0, 1, 2};
static const double inner_threads[CONFIGS] = {1, 1, 3, 1};
/* Config 3: long blocks at KG 0.5 %; decoded (order 3) by a decoder with worker
 * threads of its own, whose groups and frames then run in parallel. */
static bytes lone_bytes[CONFIGS];
static float *lone_frames[CONFIGS];

static int encode(int config, bytes *out)
{
    stm_encoder *enc;
    int ok;
    out->size = 0;
    if (stm_encoder_create(&enc, NULL) != STM_OK)
        return 0;
    ok = (config != 3 || stm_encoder_set_param(enc, STM_PARAM_TARGET_KG, 0.5) == STM_OK) &&
         stm_encoder_set_param(enc, STM_PARAM_MODE, mode[config]) == STM_OK &&
         stm_encoder_set_param(enc, STM_PARAM_THREADS, inner_threads[config]) == STM_OK &&
         stm_encoder_set_param(enc, STM_PARAM_GAMMA_INIT, 12) == STM_OK &&
         stm_encoder_set_param(enc, STM_PARAM_GAMMA_MAX, 16) == STM_OK &&
         stm_encoder_set_param(enc, STM_PARAM_BLOCK_FRAMES, 9) == STM_OK &&
         stm_encoder_set_param(enc, STM_PARAM_OMEGA, 0.999) == STM_OK &&
         stm_encoder_set_param(enc, STM_PARAM_QUANT_BITS, quant_bits[config]) == STM_OK &&
         stm_encoder_set_triangles(enc, NX * NY, num_tris, tris) == STM_OK &&
         stm_encoder_open_callback(enc, append, out) == STM_OK &&
         stm_encoder_push_frames(enc, source, FRAMES, NULL) == STM_OK &&
         stm_encoder_finish(enc) == STM_OK;
    if (!ok)
        fprintf(stderr, "encode: %s\n", stm_encoder_error_detail(enc));
    stm_encoder_free(enc);
    return ok;
}

/* Decodes every frame, in an order that depends on `order`, into frames. */
static int decode(const bytes *in, int order, float *frames)
{
    stm_decoder *dec;
    const size_t ff = 3 * NX * NY;
    int ok, i;
    if (stm_decoder_create(&dec, NULL) != STM_OK)
        return 0;
    ok = (order < 3 || stm_decoder_set_threads(dec, 3) == STM_OK) &&
         stm_decoder_open_memory(dec, in->data, in->size) == STM_OK &&
         stm_decoder_num_frames(dec) == FRAMES;
    if (ok && order >= 3) /* one batch: the frames reconstruct in parallel */
        ok = stm_decoder_read_frames(dec, 0, FRAMES, frames) == STM_OK;
    for (i = 0; ok && order < 3 && i < FRAMES; i++) {
        int t = order == 0 ? i : order == 1 ? FRAMES - 1 - i : (i * 7 + order) % FRAMES;
        ok = stm_decoder_read_frame(dec, (uint64_t)t, frames + ff * t) == STM_OK;
    }
    if (!ok)
        fprintf(stderr, "decode: %s\n", stm_decoder_error_detail(dec));
    stm_decoder_free(dec);
    return ok;
}

typedef struct job {
    int id, failures, byte_differences;
} job;

static void *work(void *arg)
{
    job *j = (job *)arg;
    const size_t n = 3 * NX * NY * FRAMES;
    float *frames = (float *)malloc(n * sizeof(float));
    bytes mine = {NULL, 0, 0};
    int r;
    if (!frames) {
        j->failures++;
        return NULL;
    }
    for (r = 0; r < ROUNDS; r++) {
        int config = (j->id + r) % CONFIGS;
        size_t i;
        /* Decode the lone encoding: bitwise equal to the lone decoding. */
        if (!decode(&lone_bytes[config], (j->id + r) % 4, frames) ||
            memcmp(frames, lone_frames[config], n * sizeof(float)) != 0) {
            fprintf(stderr, "thread %d round %d: decoded frames differ\n", j->id, r);
            j->failures++;
        }
        /* Encode again: the same stream, or at least the same frames to rounding. */
        if (!encode(config, &mine)) {
            j->failures++;
            continue;
        }
        if (mine.size != lone_bytes[config].size ||
            memcmp(mine.data, lone_bytes[config].data, mine.size) != 0)
            j->byte_differences++;
        if (!decode(&mine, 0, frames)) {
            j->failures++;
            continue;
        }
        for (i = 0; i < n; i++)
            if (fabsf(frames[i] - lone_frames[config][i]) > 1e-4f) {
                fprintf(stderr, "thread %d round %d: value %zu is %g, alone %g\n", j->id, r,
                        i, frames[i], lone_frames[config][i]);
                j->failures++;
                break;
            }
    }
    free(frames);
    free(mine.data);
    return NULL;
}

int main(void)
{
    pthread_t threads[THREADS];
    job jobs[THREADS];
    int c, t, failures = 0, differences = 0;
    golden_wave_frames(NX, NY, FRAMES, source);
    num_tris = golden_wave_triangles(NX, NY, tris);
    for (c = 0; c < CONFIGS; c++) {
        lone_frames[c] = (float *)malloc(sizeof(source));
        if (!lone_frames[c] || !encode(c, &lone_bytes[c]) ||
            !decode(&lone_bytes[c], 0, lone_frames[c])) {
            fprintf(stderr, "the single-thread reference failed\n");
            return 1;
        }
    }
    {
        /* The adaptive configuration must really have several groups somewhere, or
         * its worker threads would have nothing to do. */
        stm_decoder *dec;
        uint32_t s, groups, most = 0;
        if (stm_decoder_create(&dec, NULL) != STM_OK ||
            stm_decoder_open_memory(dec, lone_bytes[2].data, lone_bytes[2].size) != STM_OK)
            return 1;
        for (s = 0; s < stm_decoder_num_segments(dec); s++)
            if (stm_decoder_segment_info(dec, s, NULL, NULL, NULL, NULL, NULL, &groups) ==
                    STM_OK &&
                groups > most)
                most = groups;
        stm_decoder_free(dec);
        if (most < 2) {
            fprintf(stderr, "the adaptive configuration made one group per segment\n");
            return 1;
        }
        printf("adaptive configuration: up to %u vertex groups per segment\n", most);
    }
    for (t = 0; t < THREADS; t++) {
        jobs[t].id = t;
        jobs[t].failures = jobs[t].byte_differences = 0;
        if (pthread_create(&threads[t], NULL, work, &jobs[t]) != 0) {
            fprintf(stderr, "pthread_create failed\n");
            return 1;
        }
    }
    for (t = 0; t < THREADS; t++) {
        pthread_join(threads[t], NULL);
        failures += jobs[t].failures;
        differences += jobs[t].byte_differences;
    }
    printf("%d threads x %d rounds: %d failures, %d encodings not byte-identical to the "
           "lone one\n",
           THREADS, ROUNDS, failures, differences);
    for (c = 0; c < CONFIGS; c++) {
        free(lone_bytes[c].data);
        free(lone_frames[c]);
    }
    return failures ? 1 : 0;
}
