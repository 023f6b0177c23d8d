/*
 * fuzz_decode.c - fuzz target (a): open arbitrary bytes as a .stm stream and decode
 * everything the decoder says is there: cells, times, parameters, every segment's
 * facts and labels, every frame.
 *
 * Each input is decoded as it is and, when that changes it, once more with every CRC
 * repaired, so that mutations also reach the parsers behind the CRCs.
 *
 * Properties checked beyond "no crash, no sanitizer report":
 *  - every failure is one of the documented statuses and comes with a detail message;
 *  - what an open stream reports is self-consistent (frames come in segments that
 *    tile [0, F), times increase strictly);
 *  - the decoder frees all it allocates, and allocates no more than the input's size
 *    allows (fuzz_check_memory);
 *  - it spends CPU time in proportion to the input, the frames decoded and the cells
 *    declared (fuzz_check_time).
 */
#include "stm.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void decode_everything(const uint8_t *data, size_t size);

/* The input as it is, then a copy with every CRC repaired (fuzz_fix_crcs). */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t *fixed = (uint8_t *)malloc(size ? size : 1);
    FUZZ_CHECK(fixed);
    decode_everything(data, size);
    if (size)
        memcpy(fixed, data, size);
    fuzz_fix_crcs(fixed, size);
    if (size && memcmp(fixed, data, size) != 0)
        decode_everything(fixed, size);
    free(fixed);
    return 0;
}

static void decode_everything(const uint8_t *data, size_t size)
{
    stm_decoder *dec = NULL;
    stm_status st;
    uint32_t num_vertices, num_segments, s;
    uint64_t num_frames, f, expect_first = 0;
    size_t num_cells, conn_size;
    fuzz_counter counter;
    stm_allocator allocator = fuzz_counting_allocator(&counter);
    clock_t start = clock();
    uint64_t floats = 0;

    FUZZ_CHECK(stm_decoder_create(&dec, &allocator) == STM_OK);
    st = stm_decoder_open_memory(dec, data, size);
    if (st != STM_OK) {
        fuzz_check_failure(st, stm_decoder_error_detail(dec));
        FUZZ_CHECK(stm_decoder_num_frames(dec) == 0 && stm_decoder_num_vertices(dec) == 0);
        stm_decoder_free(dec);
        fuzz_check_memory(&counter, size);
        return;
    }
    num_vertices = stm_decoder_num_vertices(dec);
    num_frames = stm_decoder_num_frames(dec);
    num_segments = stm_decoder_num_segments(dec);
    num_cells = stm_decoder_num_cells(dec);
    conn_size = stm_decoder_connectivity_size(dec);
    FUZZ_CHECK(num_vertices >= 1);
    FUZZ_CHECK((num_frames == 0) == (num_segments == 0));
    FUZZ_CHECK(stm_decoder_format_version(dec) >> 8 == STM_FORMAT_VERSION_MAJOR);

    {
        uint8_t *types = (uint8_t *)malloc(num_cells + 1);
        uint32_t *offsets = (uint32_t *)malloc((num_cells + 1) * sizeof(uint32_t));
        uint32_t *points = (uint32_t *)malloc((conn_size + 1) * sizeof(uint32_t));
        size_t c;
        FUZZ_CHECK(types && offsets && points);
        /* The connectivity is decoded on first use: a chunk whose CRC holds but whose
         * cells do not decode fails here, as corrupt. */
        st = stm_decoder_get_cells(dec, types, offsets, points);
        if (st != STM_OK) {
            fuzz_check_failure(st, stm_decoder_error_detail(dec));
        } else {
            FUZZ_CHECK(offsets[0] == 0 && (num_cells == 0 || offsets[num_cells] == conn_size));
            for (c = 0; c < conn_size; c++)
                FUZZ_CHECK(points[c] < num_vertices);
        }
        free(types);
        free(offsets);
        free(points);
    }
    if (num_frames) {
        double *times = (double *)malloc(num_frames * sizeof(double));
        FUZZ_CHECK(times);
        FUZZ_CHECK(stm_decoder_get_times(dec, times) == STM_OK);
        for (f = 1; f < num_frames; f++)
            FUZZ_CHECK(times[f] > times[f - 1]);
        free(times);
    }
    {
        double value;
        int p;
        for (p = 0; p < 20; p++)
            (void)stm_decoder_get_param(dec, (stm_param)p, &value);
    }

    for (s = 0; s < num_segments; s++) {
        uint64_t first = 0, bytes = 0;
        uint32_t n = 0, seg_case = 0, codec = 0, groups = 0, g;
        st = stm_decoder_segment_info(dec, s, &first, &n, &bytes, &seg_case, &codec, &groups);
        if (st != STM_OK) {
            fuzz_check_failure(st, stm_decoder_error_detail(dec));
            /* The tiling of frames comes from the index or the scan, not the chunk. */
            continue;
        }
        FUZZ_CHECK(first >= expect_first && n >= 1 && first + n <= num_frames);
        FUZZ_CHECK(s > 0 || first == 0);
        FUZZ_CHECK(groups >= 1 && seg_case <= 4);
        expect_first = first + n;
        for (g = 0; g < groups; g++) {
            uint32_t gv = 0, k = 0;
            FUZZ_CHECK(stm_decoder_segment_group(dec, s, g, &gv, &k) == STM_OK);
            FUZZ_CHECK(gv >= 1 && gv <= num_vertices);
        }
        if (num_vertices <= FUZZ_MAX_VERTICES) {
            uint32_t *labels = (uint32_t *)malloc(num_vertices * sizeof(uint32_t));
            uint32_t v;
            FUZZ_CHECK(labels);
            FUZZ_CHECK(stm_decoder_segment_labels(dec, s, labels) == STM_OK);
            for (v = 0; v < num_vertices; v++)
                FUZZ_CHECK(labels[v] < groups);
            free(labels);
        }
    }

    /* Frames: the caller's buffer is 3 V floats a frame, so only streams of a sane
     * width are read back (the decoder itself never allocates per vertex beyond what
     * the stream holds). */
    if (num_frames && num_vertices <= FUZZ_MAX_VERTICES) {
        float *frame = (float *)malloc(3 * (size_t)num_vertices * sizeof(float));
        uint64_t budget = FUZZ_MAX_FLOATS / (3 * (uint64_t)num_vertices);
        FUZZ_CHECK(frame);
        for (f = 0; f < num_frames && f < budget; f++) {
            st = stm_decoder_read_frame(dec, f, frame);
            if (st != STM_OK)
                fuzz_check_failure(st, stm_decoder_error_detail(dec));
            floats += 3 * (uint64_t)num_vertices;
        }
        free(frame);
    }
    /* Arrays (format 1.3): every declaration, the recorded figures, and every frame of
     * each array of a sane width, in its dtype. */
    {
        uint32_t a, na = stm_decoder_num_arrays(dec);
        for (a = 0; a < na; a++) {
            stm_array_info info;
            stm_array_stats stats;
            uint32_t found = 0;
            uint64_t width, budget;
            FUZZ_CHECK(stm_decoder_array_info(dec, a, &info) == STM_OK);
            FUZZ_CHECK(info.name && info.name[0] && strlen(info.name) <= STM_ARRAY_MAX_NAME);
            FUZZ_CHECK(stm_dtype_size(info.dtype) != 0 && info.components >= 1 &&
                       info.components <= STM_ARRAY_MAX_COMPONENTS);
            FUZZ_CHECK(stm_decoder_find_array(dec, info.name, info.association, &found) ==
                           STM_OK &&
                       found == a);
            st = stm_decoder_array_stats(dec, a, &stats);
            if (st != STM_OK)
                fuzz_check_failure(st, stm_decoder_error_detail(dec));
            width = info.num_tuples * info.components;
            if (!num_frames || width > 3 * (uint64_t)FUZZ_MAX_VERTICES)
                continue;
            budget = FUZZ_MAX_FLOATS / (width ? width : 1);
            {
                uint8_t *values = (uint8_t *)malloc((size_t)width * 8 + 1);
                FUZZ_CHECK(values);
                for (f = 0; f < num_frames && f < budget; f++) {
                    st = stm_decoder_read_array(dec, a, f, 1, values);
                    if (st != STM_OK) {
                        fuzz_check_failure(st, stm_decoder_error_detail(dec));
                        break;
                    }
                    floats += width;
                }
                free(values);
            }
        }
        FUZZ_CHECK(stm_decoder_array_info(dec, na, NULL) == STM_ERROR_INVALID_ARGUMENT);
    }
    /* Out-of-range requests are argument errors, never reads. */
    {
        float one[3];
        if (num_vertices == 1)
            FUZZ_CHECK(stm_decoder_read_frame(dec, num_frames, one) ==
                       STM_ERROR_INVALID_ARGUMENT);
        FUZZ_CHECK(stm_decoder_segment_info(dec, num_segments, NULL, NULL, NULL, NULL, NULL,
                                            NULL) == STM_ERROR_INVALID_ARGUMENT);
    }
    stm_decoder_free(dec);
    fuzz_check_memory(&counter, size);
    fuzz_check_time(start, size, floats, (uint64_t)num_cells + conn_size);
}
