/*
 * quickstart.c - the README's first example: generates a small deforming mesh (a
 * flag-like sheet of 64 x 48 vertices waving for 120 frames; generated here, so it
 * carries no licence terms), compresses it with libstm's default parameters into
 * quickstart.stm, reads it back and prints the size and the error.
 */
#include <stm.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#define NX 64
#define NY 48
#define FRAMES 120

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "quickstart.stm";
    const uint32_t V = NX * NY;
    const size_t T = 2 * (NX - 1) * (NY - 1);
    uint32_t *tris = malloc(3 * T * sizeof(uint32_t));
    float *frames = malloc((size_t)FRAMES * 3 * V * sizeof(float));
    float *decoded = malloc((size_t)FRAMES * 3 * V * sizeof(float));
    stm_encoder *enc = NULL;
    stm_decoder *dec = NULL;
    double kg = 0, sted = 0, max_err = 0, diag = 0;
    uint32_t i, j, f;
    size_t t = 0;
    if (!tris || !frames || !decoded)
        return 1;
    for (j = 0; j + 1 < NY; j++)
        for (i = 0; i + 1 < NX; i++) {
            uint32_t v = j * NX + i;
            tris[t++] = v, tris[t++] = v + 1, tris[t++] = v + NX;
            tris[t++] = v + 1, tris[t++] = v + NX + 1, tris[t++] = v + NX;
        }
    for (f = 0; f < FRAMES; f++)
        for (j = 0; j < NY; j++)
            for (i = 0; i < NX; i++) {
                float *p = frames + ((size_t)f * V + j * NX + i) * 3;
                double x = i / (double)(NX - 1), y = j / (double)(NY - 1), s = f / 30.0;
                p[0] = (float)(2.0 * x);
                p[1] = (float)(1.5 * y);
                p[2] = (float)(0.25 * x * sin(8.0 * x - 6.0 * s) * (1.0 + 0.3 * y));
            }

    if (stm_encoder_create(&enc, NULL) != STM_OK ||
        stm_encoder_set_triangles(enc, V, T, tris) != STM_OK ||
        stm_encoder_open_file(enc, path) != STM_OK ||
        stm_encoder_push_frames(enc, frames, FRAMES, NULL) != STM_OK ||
        stm_encoder_finish(enc) != STM_OK) {
        fprintf(stderr, "quickstart: encoding failed: %s\n", stm_encoder_error_detail(enc));
        return 1;
    }
    printf("wrote %s: %u vertices x %d frames, %llu bytes (%.1fx smaller than float32, "
           "%.2f bpvf)\n",
           path, V, FRAMES, (unsigned long long)stm_encoder_bytes_written(enc),
           (double)FRAMES * 12.0 * V / (double)stm_encoder_bytes_written(enc),
           stm_metric_bpvf(stm_encoder_bytes_written(enc), V, FRAMES));
    stm_encoder_free(enc);

    if (stm_decoder_create(&dec, NULL) != STM_OK || stm_decoder_open_file(dec, path) != STM_OK ||
        stm_decoder_read_frames(dec, 0, FRAMES, decoded) != STM_OK) {
        fprintf(stderr, "quickstart: decoding failed: %s\n", stm_decoder_error_detail(dec));
        return 1;
    }
    stm_decoder_free(dec);
    {
        uint8_t *types = malloc(T);
        uint32_t *offsets = malloc((T + 1) * sizeof(uint32_t));
        for (t = 0; t < T; t++)
            types[t] = STM_CELL_TRIANGLE, offsets[t] = (uint32_t)(3 * t);
        offsets[T] = (uint32_t)(3 * T);
        stm_metric_kg_error(V, FRAMES, frames, decoded, &kg);
        stm_metric_max_error(V, FRAMES, frames, decoded, &max_err, &diag);
        stm_metric_sted(V, FRAMES, frames, decoded, T, types, offsets, tris, NULL, &sted, NULL,
                        NULL);
        free(types);
        free(offsets);
    }
    printf("read back: KG error %.3f%%, STED %.5f, max error %.2e (%.3f%% of the bounding-box "
           "diagonal)\n",
           kg, sted, max_err, 100.0 * max_err / diag);
    free(tris);
    free(frames);
    free(decoded);
    return 0;
}
