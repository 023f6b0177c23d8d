/*
 * fuzz_random_access.c - fuzz target (b): open a stream and read frames, ranges and
 * segment facts in an order chosen by the input, checking every result against a
 * second decoder that reads each frame once, in order.
 *
 * Input layout: byte 0 = number of operations n (its low 7 bits modulo 33; bit 7 set:
 * repair every CRC of the stream first, see fuzz_fix_crcs), then n operations
 * of 4 bytes (u16 frame pick, u8 count, u8 kind), then the stream itself.  The
 * decoder documents that a frame read alone equals the same frame read in a batch,
 * whatever was read before: results are compared bit for bit.  An operation of kind 2
 * with an odd count byte reads one frame of an array (format 1.3) instead, against the
 * second decoder's read of it.
 */
#include "stm.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Reference read of frame t by the second decoder, one frame per call. */
static stm_status reference_frame(stm_decoder *ref, uint64_t t, float *out)
{
    return stm_decoder_read_frame(ref, t, out);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    stm_decoder *dec = NULL, *ref = NULL;
    const uint8_t *ops;
    size_t num_ops, i, frame_floats;
    uint64_t num_frames;
    uint32_t num_vertices, num_segments;
    float *got = NULL, *want = NULL;
    uint8_t *fixed = NULL;
    stm_status st;

    if (size < 1)
        return 0;
    num_ops = (data[0] & 0x7f) % 33;
    if (size < 1 + 4 * num_ops)
        return 0;
    ops = data + 1;
    data += 1 + 4 * num_ops;
    size -= 1 + 4 * num_ops;
    /* Bit 7 of byte 0 asks for the stream with every CRC repaired. */
    fixed = (uint8_t *)malloc(size ? size : 1);
    FUZZ_CHECK(fixed);
    if (size)
        memcpy(fixed, data, size);
    if (ops[-1] & 0x80)
        fuzz_fix_crcs(fixed, size);
    data = fixed;

    FUZZ_CHECK(stm_decoder_create(&dec, NULL) == STM_OK);
    FUZZ_CHECK(stm_decoder_create(&ref, NULL) == STM_OK);
    st = stm_decoder_open_memory(dec, data, size);
    FUZZ_CHECK(stm_decoder_open_memory(ref, data, size) == st);
    if (st != STM_OK) {
        fuzz_check_failure(st, stm_decoder_error_detail(dec));
        goto done;
    }
    num_frames = stm_decoder_num_frames(dec);
    num_vertices = stm_decoder_num_vertices(dec);
    num_segments = stm_decoder_num_segments(dec);
    FUZZ_CHECK(stm_decoder_num_frames(ref) == num_frames);
    if (num_frames == 0 || num_vertices > FUZZ_MAX_VERTICES / 4)
        goto done;
    frame_floats = 3 * (size_t)num_vertices;
    got = (float *)malloc(4 * frame_floats * sizeof(float));
    want = (float *)malloc(frame_floats * sizeof(float));
    FUZZ_CHECK(got && want);

    for (i = 0; i < num_ops; i++) {
        const uint8_t *op = ops + 4 * i;
        uint64_t t = (uint64_t)(op[0] | (op[1] << 8)) % num_frames;
        uint64_t count = 1 + op[2] % 4, j;
        switch (op[3] % 4) {
        case 0: /* one frame */
        case 1: /* a range, clipped to the stream */
            if (op[3] % 4 == 0)
                count = 1;
            if (count > num_frames - t)
                count = num_frames - t;
            st = stm_decoder_read_frames(dec, t, count, got);
            for (j = 0; j < count; j++) {
                stm_status rs = reference_frame(ref, t + j, want);
                if (st == STM_OK) {
                    /* The range decoded: every frame of it decodes alone too. */
                    FUZZ_CHECK(rs == STM_OK);
                    FUZZ_CHECK(memcmp(got + j * frame_floats, want,
                                      frame_floats * sizeof(float)) == 0);
                } else if (count == 1) {
                    FUZZ_CHECK(rs == st);
                }
            }
            if (st != STM_OK)
                fuzz_check_failure(st, stm_decoder_error_detail(dec));
            break;
        case 2: { /* segment facts, or (odd ops) a frame of an array */
            uint32_t s = (uint32_t)(t % num_segments), n = 0, groups = 0, g;
            uint64_t first = 0;
            uint32_t na = stm_decoder_num_arrays(dec);
            if ((op[2] & 1) && na) {
                /* Read where this decoder's cursors are, against a fresh read by the
                 * reference decoder. */
                stm_array_info info;
                uint32_t a = (op[2] >> 1) % na;
                size_t bytes;
                FUZZ_CHECK(stm_decoder_array_info(dec, a, &info) == STM_OK);
                bytes = (size_t)(info.num_tuples * info.components * stm_dtype_size(info.dtype));
                if (bytes <= 4 * frame_floats * sizeof(float)) {
                    stm_status rs;
                    st = stm_decoder_read_array(dec, a, t, 1, got);
                    rs = stm_decoder_read_array(ref, a, t, 1, want);
                    FUZZ_CHECK(rs == st);
                    if (st == STM_OK)
                        FUZZ_CHECK(memcmp(got, want, bytes) == 0);
                    else
                        fuzz_check_failure(st, stm_decoder_error_detail(dec));
                }
                break;
            }
            st = stm_decoder_segment_info(dec, s, &first, &n, NULL, NULL, NULL, &groups);
            if (st != STM_OK) {
                fuzz_check_failure(st, stm_decoder_error_detail(dec));
                break;
            }
            FUZZ_CHECK(first + n <= num_frames);
            for (g = 0; g < groups; g++)
                FUZZ_CHECK(stm_decoder_segment_group(dec, s, g, NULL, NULL) == STM_OK);
            break;
        }
        default: /* a request outside the stream */
            FUZZ_CHECK(stm_decoder_read_frames(dec, num_frames - 1, 2, got) ==
                       STM_ERROR_INVALID_ARGUMENT);
            FUZZ_CHECK(stm_decoder_read_frame(dec, num_frames + t, got) ==
                       STM_ERROR_INVALID_ARGUMENT);
            break;
        }
    }
done:
    free(fixed);
    free(got);
    free(want);
    stm_decoder_free(dec);
    stm_decoder_free(ref);
    return 0;
}
