/* A minimal program using the installed libstm: encodes a tiny animation into
 * memory, decodes it and checks the error. */
#include <stm.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static unsigned char stream[1 << 16];
static size_t stream_size;

static int to_memory(void *opaque, const void *data, size_t size)
{
    (void)opaque;
    if (stream_size + size > sizeof(stream))
        return 1;
    memcpy(stream + stream_size, data, size);
    stream_size += size;
    return 0;
}

int main(void)
{
    const uint32_t tris[6] = {0, 1, 2, 1, 3, 2};
    float frames[10][12], out[10][12];
    stm_encoder *enc;
    stm_decoder *dec;
    double kg = 0;
    int f, i;
    if (stm_version_number() != STM_VERSION_NUMBER) {
        fprintf(stderr, "header/library mismatch\n");
        return 1;
    }
    for (f = 0; f < 10; f++)
        for (i = 0; i < 4; i++) {
            frames[f][3 * i] = (float)(i % 2) + 0.1f * f;
            frames[f][3 * i + 1] = (float)(i / 2);
            frames[f][3 * i + 2] = 0.05f * f * (float)i;
        }
    if (stm_encoder_create(&enc, NULL) != STM_OK ||
        stm_encoder_set_param(enc, STM_PARAM_TARGET_KG, 0.01) != STM_OK ||
        stm_encoder_set_triangles(enc, 4, 2, tris) != STM_OK ||
        stm_encoder_open_callback(enc, to_memory, NULL) != STM_OK ||
        stm_encoder_push_frames(enc, &frames[0][0], 10, NULL) != STM_OK ||
        stm_encoder_finish(enc) != STM_OK) {
        fprintf(stderr, "encode: %s\n", stm_encoder_error_detail(enc));
        return 1;
    }
    stm_encoder_free(enc);
    if (stm_decoder_create(&dec, NULL) != STM_OK ||
        stm_decoder_open_memory(dec, stream, stream_size) != STM_OK ||
        stm_decoder_read_frames(dec, 0, 10, &out[0][0]) != STM_OK) {
        fprintf(stderr, "decode: %s\n", stm_decoder_error_detail(dec));
        return 1;
    }
    stm_decoder_free(dec);
    stm_metric_kg_error(4, 10, &frames[0][0], &out[0][0], &kg);
    printf("libstm %s: %zu bytes, KG %.2e%%\n", stm_version_string(), stream_size, kg);
    return kg <= 0.01 ? 0 : 1; /* the default codec meets its KG target */
}
