/*
 * make_test_files.c - writes the golden files of tests/data/ and the seed corpus of
 * fuzz/corpus/.  Run through scripts/make_test_files.sh; the outputs are committed,
 * so that files written by this version of the library keep being read by later ones.
 *
 *   make_test_files TESTS_DATA_DIR FUZZ_CORPUS_DIR
 *
 * tests/data/expected.txt lists every golden file with what reading it must give:
 *   FILE OPEN_STATUS READ_STATUS FRAMES TRUNCATED SOURCE MAX_KG
 * OPEN_STATUS is the status of stm_decoder_open_memory, READ_STATUS that of reading
 * every frame (or "-" when the open fails), FRAMES the frames readable, TRUNCATED
 * stm_decoder_is_truncated, SOURCE the animation the file was encoded from
 * ("wave-NX-NY-F" of golden_source.h, only its first FRAMES frames count) or "-", and
 * MAX_KG the KG error bound in percent its frames must meet ("-" for none).
 */
#include "stm.h"
#include "golden_source.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

typedef struct bytes {
    uint8_t *data;
    size_t size, cap;
} bytes;

static void die(const char *what)
{
    fprintf(stderr, "make_test_files: %s\n", what);
    exit(1);
}

static int append(void *opaque, const void *data, size_t size)
{
    bytes *b = (bytes *)opaque;
    if (b->size + size > b->cap) {
        size_t cap = b->cap ? 2 * b->cap : 4096;
        while (cap < b->size + size)
            cap *= 2;
        b->data = (uint8_t *)realloc(b->data, cap);
        if (!b->data)
            die("out of memory");
        b->cap = cap;
    }
    memcpy(b->data + b->size, data, size);
    b->size += size;
    return 0;
}

static bytes copy_of(const bytes *b)
{
    bytes c = {NULL, 0, 0};
    append(&c, b->data, b->size);
    return c;
}

/* Encodes the wave nx x ny x frames (fixed blocks, mode 0) with the paper's codec 1
 * (or 2 with quant_bits), or with codec 3 at a target KG when target_kg > 0 (and an
 * absolute error bound when max_error > 0). */
static bytes encode_wave_reordered(uint32_t nx, uint32_t ny, uint32_t frames, uint32_t block,
                                   double omega, uint32_t quant_bits, double target_kg,
                                   double max_error, uint32_t reorder);
static bytes encode_wave_timed(uint32_t nx, uint32_t ny, uint32_t frames, uint32_t block,
                               double omega, uint32_t quant_bits, double target_kg,
                               double max_error, uint32_t reorder, const double *times);

static bytes encode_wave_codec(uint32_t nx, uint32_t ny, uint32_t frames, uint32_t block,
                               double omega, uint32_t quant_bits, double target_kg,
                               double max_error)
{
    return encode_wave_reordered(nx, ny, frames, block, omega, quant_bits, target_kg,
                                 max_error, 0);
}

/* As encode_wave_codec, with STM_PARAM_REORDER (2: the file holds the vertices and
 * cells in a traversal order, CONN encoding 3 of format 1.4, and the input ids as the
 * static point array stm_original_point_ids). */
static bytes encode_wave_reordered(uint32_t nx, uint32_t ny, uint32_t frames, uint32_t block,
                                   double omega, uint32_t quant_bits, double target_kg,
                                   double max_error, uint32_t reorder)
{
    return encode_wave_timed(nx, ny, frames, block, omega, quant_bits, target_kg, max_error,
                             reorder, NULL);
}

/* As encode_wave_reordered, with the frames' times (NULL: 0, 1, 2, ...). */
static bytes encode_wave_timed(uint32_t nx, uint32_t ny, uint32_t frames, uint32_t block,
                               double omega, uint32_t quant_bits, double target_kg,
                               double max_error, uint32_t reorder, const double *times)
{
    bytes out = {NULL, 0, 0};
    uint32_t V = nx * ny;
    size_t T = golden_wave_triangles(nx, ny, NULL);
    uint32_t *tris = (uint32_t *)malloc((3 * T + 1) * sizeof(uint32_t));
    float *xyz = (float *)malloc(3 * (size_t)V * frames * sizeof(float));
    stm_encoder *enc;
    if (!tris || !xyz)
        die("out of memory");
    golden_wave_triangles(nx, ny, tris);
    golden_wave_frames(nx, ny, frames, xyz);
    if (stm_encoder_create(&enc, NULL) != STM_OK ||
        stm_encoder_set_param(enc, STM_PARAM_MODE, 0) != STM_OK ||
        stm_encoder_set_param(enc, STM_PARAM_BLOCK_FRAMES, block) != STM_OK ||
        stm_encoder_set_param(enc, STM_PARAM_OMEGA, omega) != STM_OK ||
        stm_encoder_set_param(enc, STM_PARAM_QUANT_BITS, quant_bits) != STM_OK ||
        stm_encoder_set_param(enc, STM_PARAM_CODEC, target_kg > 0 ? 3 : 1) != STM_OK ||
        (target_kg > 0 && stm_encoder_set_param(enc, STM_PARAM_TARGET_KG, target_kg) != STM_OK) ||
        stm_encoder_set_param(enc, STM_PARAM_MAX_ERROR, max_error) != STM_OK ||
        (reorder && stm_encoder_set_param(enc, STM_PARAM_REORDER, reorder) != STM_OK) ||
        stm_encoder_set_triangles(enc, V, T, tris) != STM_OK ||
        stm_encoder_open_callback(enc, append, &out) != STM_OK ||
        stm_encoder_push_frames(enc, xyz, frames, times) != STM_OK ||
        stm_encoder_finish(enc) != STM_OK)
        die(stm_encoder_error_detail(enc));
    stm_encoder_free(enc);
    free(tris);
    free(xyz);
    return out;
}

/* The wave with the arrays of golden_source.h (format 1.3): codec 3 at KG 1 % in
 * fixed blocks, so that every segment carries its arrays' chunk. */
static bytes encode_wave_arrays(uint32_t nx, uint32_t ny, uint32_t frames, uint32_t block)
{
    bytes out = {NULL, 0, 0};
    uint32_t V = nx * ny, f, v, c, k;
    size_t T = golden_wave_triangles(nx, ny, NULL);
    uint32_t *tris = (uint32_t *)malloc((3 * T + 1) * sizeof(uint32_t));
    float *xyz = (float *)malloc(3 * (size_t)V * frames * sizeof(float));
    double *temp = (double *)malloc(V * sizeof(double));
    float *vel = (float *)malloc(3 * V * sizeof(float));
    uint8_t *flag = (uint8_t *)malloc(V);
    int32_t *mat = (int32_t *)malloc(T * sizeof(int32_t));
    stm_encoder *enc;
    uint32_t it, iv, ifl, im;
    if (!tris || !xyz || !temp || !vel || !flag || !mat)
        die("out of memory");
    golden_wave_triangles(nx, ny, tris);
    golden_wave_frames(nx, ny, frames, xyz);
    for (c = 0; c < T; c++)
        mat[c] = golden_material(c);
    if (stm_encoder_create(&enc, NULL) != STM_OK ||
        stm_encoder_set_param(enc, STM_PARAM_MODE, 0) != STM_OK ||
        stm_encoder_set_param(enc, STM_PARAM_BLOCK_FRAMES, block) != STM_OK ||
        stm_encoder_set_param(enc, STM_PARAM_TARGET_KG, 1.0) != STM_OK ||
        stm_encoder_set_triangles(enc, V, T, tris) != STM_OK ||
        stm_encoder_add_array(enc, "temperature", STM_POINT_DATA, STM_DTYPE_FLOAT64, 1, 0,
                              &it) != STM_OK ||
        stm_encoder_set_array_bound(enc, it, GOLDEN_TEMPERATURE_BOUND, 0, 0) != STM_OK ||
        stm_encoder_add_array(enc, "velocity", STM_POINT_DATA, STM_DTYPE_FLOAT32, 3, 0, &iv) !=
            STM_OK ||
        stm_encoder_add_array(enc, "flag", STM_POINT_DATA, STM_DTYPE_UINT8, 1, 0, &ifl) !=
            STM_OK ||
        stm_encoder_add_array(enc, "material", STM_CELL_DATA, STM_DTYPE_INT32, 1,
                              STM_ARRAY_STATIC, &im) != STM_OK ||
        stm_encoder_open_callback(enc, append, &out) != STM_OK ||
        stm_encoder_push_array(enc, im, mat, 1) != STM_OK)
        die(stm_encoder_error_detail(enc));
    for (f = 0; f < frames; f++) {
        for (v = 0; v < V; v++) {
            temp[v] = golden_temperature(nx, ny, f, v);
            flag[v] = golden_flag(f, v);
            for (k = 0; k < 3; k++)
                vel[3 * v + k] = golden_velocity(f, v, k);
        }
        if (stm_encoder_push_array(enc, it, temp, 1) != STM_OK ||
            stm_encoder_push_array(enc, iv, vel, 1) != STM_OK ||
            stm_encoder_push_array(enc, ifl, flag, 1) != STM_OK ||
            stm_encoder_push_frames(enc, xyz + 3 * (size_t)V * f, 1, NULL) != STM_OK)
            die(stm_encoder_error_detail(enc));
    }
    if (stm_encoder_finish(enc) != STM_OK)
        die(stm_encoder_error_detail(enc));
    stm_encoder_free(enc);
    free(tris);
    free(xyz);
    free(temp);
    free(vel);
    free(flag);
    free(mat);
    return out;
}

static bytes encode_wave(uint32_t nx, uint32_t ny, uint32_t frames, uint32_t block,
                         double omega, uint32_t quant_bits)
{
    return encode_wave_codec(nx, ny, frames, block, omega, quant_bits, 0, 0);
}

/* The meshes whose parallelograms grow with the square of their triangles (issue 19
 * rows 1-4), as small trajectory-codec streams for the fuzz corpus: "fan" (n triangles
 * around vertex 0), "polygon" (one cell of n corners), "repeat" (n triangles over 8
 * vertices, a few repeated), "dense" (n random triangles over 16 vertices), "cycle"
 * (one cell of n corners cycling over 3 vertices: the densest connectivity the writer
 * makes, 445:1, whose decoding allocates the most per byte of the file).  Four frames
 * of a small motion. */
static bytes encode_pathological(const char *kind, uint32_t n)
{
    bytes out = {NULL, 0, 0};
    uint32_t V, i, f, state = 99, num_cells = 0;
    uint32_t *points = (uint32_t *)malloc((3 * (size_t)n + 3) * sizeof(uint32_t));
    uint32_t *offsets = (uint32_t *)malloc(((size_t)n + 2) * sizeof(uint32_t));
    float *xyz;
    stm_encoder *enc;
    if (!points || !offsets)
        die("out of memory");
    V = !strcmp(kind, "fan") ? n + 1 : !strcmp(kind, "polygon") ? n
        : !strcmp(kind, "cycle") ? 3 : !strcmp(kind, "repeat") ? 8 : 16;
    offsets[0] = 0;
    if (!strcmp(kind, "cycle")) {
        for (i = 0; i < n; i++)
            points[i] = i == 0 ? 0 : 1 + i % 2;
        offsets[num_cells = 1] = n;
    } else if (!strcmp(kind, "polygon")) {
        for (i = 0; i < n; i++)
            points[i] = i;
        offsets[num_cells = 1] = n;
    } else {
        while (num_cells < n) {
            uint32_t a, b, c, *p = points + 3 * (size_t)num_cells;
            if (!strcmp(kind, "fan")) {
                a = 0;
                b = 1 + num_cells;
                c = 1 + (num_cells + 1) % n;
            } else {
                state = state * 1103515245u + 12345u;
                a = (state >> 8) % V;
                b = (state >> 14) % V;
                c = (state >> 20) % V;
                if (!strcmp(kind, "repeat") && num_cells % 4) { /* mostly one triangle */
                    a = 0;
                    b = 1;
                    c = 2 + num_cells % 2;
                }
            }
            if (a == b || b == c || a == c)
                continue;
            p[0] = a;
            p[1] = b;
            p[2] = c;
            num_cells++;
            offsets[num_cells] = 3 * num_cells;
        }
    }
    xyz = (float *)malloc(3 * (size_t)V * 4 * sizeof(float));
    if (!xyz)
        die("out of memory");
    for (f = 0; f < 4; f++)
        for (i = 0; i < V; i++) {
            float t = 6.2831853f * (float)i / (float)V;
            xyz[3 * ((size_t)f * V + i)] = cosf(t) * (1 + 0.01f * f);
            xyz[3 * ((size_t)f * V + i) + 1] = sinf(t);
            xyz[3 * ((size_t)f * V + i) + 2] = 0.02f * f * (float)(i % 7);
        }
    if (stm_encoder_create(&enc, NULL) != STM_OK ||
        stm_encoder_set_mesh(enc, V, num_cells, NULL, offsets, points) != STM_OK ||
        stm_encoder_open_callback(enc, append, &out) != STM_OK ||
        stm_encoder_push_frames(enc, xyz, 4, NULL) != STM_OK || stm_encoder_finish(enc) != STM_OK)
        die(stm_encoder_error_detail(enc));
    stm_encoder_free(enc);
    free(points);
    free(offsets);
    free(xyz);
    return out;
}

/* ---- byte surgery on a valid stream (docs/format.md) ---- */

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t get64(const uint8_t *p)
{
    return (uint64_t)get32(p) | (uint64_t)get32(p + 4) << 32;
}
static void put32(uint8_t *p, uint32_t v)
{
    int i;
    for (i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}
static void put64(uint8_t *p, uint64_t v)
{
    put32(p, (uint32_t)v);
    put32(p + 4, (uint32_t)(v >> 32));
}
static uint32_t crc(const uint8_t *p, size_t n)
{
    return (uint32_t)crc32(0, p, (uInt)n);
}

static size_t header_size(const bytes *b)
{
    return get32(b->data + 12);
}
static void fix_header_crc(bytes *b)
{
    size_t h = header_size(b);
    put32(b->data + h - 4, crc(b->data, h - 4));
}
/* Offset of the chunk after the one at `at`. */
static size_t next_chunk(const bytes *b, size_t at)
{
    return at + 24 + (size_t)get64(b->data + at + 8);
}
static void fix_chunk_crcs(bytes *b, size_t at)
{
    put32(b->data + at + 16, crc(b->data + at + 24, (size_t)get64(b->data + at + 8)));
    put32(b->data + at + 20, crc(b->data + at, 20));
}
static size_t index_offset(const bytes *b)
{
    return (size_t)get64(b->data + b->size - 16);
}

/* ---- a stream written by hand: segments of two vertex groups ---- */

static void put_bytes(bytes *b, const void *p, size_t n)
{
    append(b, p, n);
}
static void put_u32(bytes *b, uint32_t v)
{
    uint8_t t[4];
    put32(t, v);
    put_bytes(b, t, 4);
}
static void put_u64(bytes *b, uint64_t v)
{
    uint8_t t[8];
    put64(t, v);
    put_bytes(b, t, 8);
}
static void put_f32(bytes *b, float v)
{
    uint32_t u;
    memcpy(&u, &v, 4);
    put_u32(b, u);
}
static void put_f64(bytes *b, double v)
{
    uint64_t u;
    memcpy(&u, &v, 8);
    put_u64(b, u);
}
static void put_zlib(bytes *b, const bytes *raw)
{
    uLongf n = compressBound((uLong)raw->size);
    uint8_t *z = (uint8_t *)malloc(n);
    if (!z || compress2(z, &n, raw->data, (uLong)raw->size, 6) != Z_OK)
        die("zlib");
    put_u64(b, (uint64_t)n);
    put_bytes(b, z, n);
    free(z);
}
static void put_chunk(bytes *out, const char *tag, const bytes *body)
{
    uint8_t h[24];
    memcpy(h, tag, 4);
    put32(h + 4, 0);
    put64(h + 8, body->size);
    put32(h + 16, crc(body->data, body->size));
    put32(h + 20, crc(h, 20));
    put_bytes(out, h, 24);
    put_bytes(out, body->data, body->size);
}

/* The header and connectivity of `prefix` (a stream of the wave nx x ny), then the
 * wave's `frames` frames as segments of `tau` frames and two vertex groups (vertex v in
 * group v % 2, docs/format.md labels encoding 1): group 0 stores only its centroid
 * (k = 0), group 1 its centroid plus one component, its shape at the segment's first
 * frame with coefficient 1.  A valid stream the fixed-block encoder never writes. */
static bytes two_group_stream(const bytes *prefix, size_t data_start, uint32_t nx,
                              uint32_t ny, uint32_t frames, uint32_t tau)
{
    const uint32_t V = nx * ny, counts[2] = {(V + 1) / 2, V / 2};
    float *xyz = (float *)malloc(3 * (size_t)V * frames * sizeof(float));
    bytes out = {NULL, 0, 0}, index = {NULL, 0, 0};
    uint64_t offsets[64], sizes[64];
    uint32_t S = 0, first, v, t, a, g;
    if (!xyz)
        die("out of memory");
    golden_wave_frames(nx, ny, frames, xyz);
    put_bytes(&out, prefix->data, data_start);
    /* The chunks below have the layout of format 1.0 (times as a list, no records):
     * the header says so, whatever version wrote the prefix. */
    out.data[10] = 0;
    fix_header_crc(&out);
    for (first = 0; first < frames; first += tau, S++) {
        uint32_t n = frames - first < tau ? frames - first : tau;
        bytes body = {NULL, 0, 0}, labels = {NULL, 0, 0}, payload = {NULL, 0, 0};
        put_u32(&body, S);
        put_u32(&body, 1); /* codec 1: float32 */
        put_u64(&body, first);
        put_u32(&body, n);
        put_u32(&body, 1); /* case I */
        put_u32(&body, 2);
        put_u32(&body, 0);
        for (t = 0; t < n; t++)
            put_f64(&body, first + t);
        for (g = 0; g < 2; g++) {
            put_u32(&body, counts[g]);
            put_u32(&body, g); /* components: 0, then 1 */
        }
        for (v = 0; v < V; v++) {
            uint8_t l[2] = {(uint8_t)(v % 2), 0};
            put_bytes(&labels, l, 2);
        }
        put_u32(&body, 1);
        put_u32(&body, 0);
        put_zlib(&body, &labels);
        for (g = 0; g < 2; g++) {
            double c0[3] = {0, 0, 0};
            for (t = 0; t < n; t++) {
                double c[3] = {0, 0, 0};
                for (v = g; v < V; v += 2)
                    for (a = 0; a < 3; a++)
                        c[a] += xyz[3 * ((size_t)(first + t) * V + v) + a] / counts[g];
                for (a = 0; a < 3; a++) {
                    put_f32(&payload, (float)c[a]);
                    if (t == 0)
                        c0[a] = c[a];
                }
            }
            if (g == 1) {
                for (v = 1; v < V; v += 2)
                    for (a = 0; a < 3; a++)
                        put_f32(&payload, (float)(xyz[3 * ((size_t)first * V + v) + a] - c0[a]));
                for (t = 0; t < n; t++)
                    put_f32(&payload, 1.0f);
            }
        }
        put_u64(&body, payload.size);
        put_zlib(&body, &payload);
        if (S >= 64)
            die("too many segments");
        offsets[S] = out.size;
        put_chunk(&out, "SEGM", &body);
        sizes[S] = out.size - offsets[S];
        free(body.data);
        free(labels.data);
        free(payload.data);
    }
    put_u32(&index, S);
    put_u32(&index, 0);
    put_u64(&index, frames);
    for (g = 0; g < S; g++) {
        put_u64(&index, offsets[g]);
        put_u64(&index, sizes[g]);
        put_u64(&index, (uint64_t)g * tau);
        put_u32(&index, frames - g * tau < tau ? frames - g * tau : tau);
        put_u32(&index, 0);
    }
    for (t = 0; t < frames; t++)
        put_f64(&index, t);
    {
        uint64_t at = out.size;
        uint8_t trailer[16];
        put_chunk(&out, "INDX", &index);
        put64(trailer, at);
        put32(trailer + 8, crc(trailer, 8));
        memcpy(trailer + 12, "STME", 4);
        put_bytes(&out, trailer, 16);
    }
    free(index.data);
    free(xyz);
    return out;
}

/* ---- output ---- */

static const char *data_dir, *corpus_dir;
static FILE *manifest;

static void write_file(const char *dir, const char *name, const uint8_t *data, size_t size)
{
    char path[4096];
    FILE *f;
    snprintf(path, sizeof(path), "%s/%s", dir, name);
    f = fopen(path, "wb");
    if (!f || (size && fwrite(data, 1, size, f) != size) || fclose(f) != 0)
        die(path);
}

static void golden(const char *name, const bytes *b, size_t size, const char *open_status,
                   const char *read_status, unsigned frames, int truncated,
                   const char *source, const char *max_kg)
{
    write_file(data_dir, name, b->data, size);
    fprintf(manifest, "%s %s %s %u %d %s %s\n", name, open_status, read_status, frames,
            truncated, source, max_kg);
}

int main(int argc, char **argv)
{
    char path[4096];
    bytes f32, q16, one, two, b, c3, c3b, wm1;
    size_t conn, seg0, seg1, seg2, idx;
    if (argc != 3)
        die("usage: make_test_files TESTS_DATA_DIR FUZZ_CORPUS_DIR");
    data_dir = argv[1];
    corpus_dir = argv[2];
    snprintf(path, sizeof(path), "%s/expected.txt", data_dir);
    manifest = fopen(path, "w");
    if (!manifest)
        die(path);
    fprintf(manifest, "# written by tests/make_test_files.c; see its header for the columns\n");

    /* 30 frames of 6 x 5 vertices in blocks of 8: segments of 8, 8, 8, 6 frames.
     * omega = 0.999 bounds KG by 100 sqrt(0.001) = 3.17 %. */
    f32 = encode_wave(6, 5, 30, 8, 0.999, 0);
    q16 = encode_wave(6, 5, 30, 8, 0.999, 16);
    one = encode_wave(4, 4, 1, 25, 0.99, 0);
    conn = header_size(&f32);
    seg0 = next_chunk(&f32, conn);
    seg1 = next_chunk(&f32, seg0);
    seg2 = next_chunk(&f32, seg1);
    idx = index_offset(&f32);

    /* Files that must decode. */
    golden("good-wave-f32.stm", &f32, f32.size, "OK", "OK", 30, 0, "wave-6-5-30", "3.17");
    golden("good-wave-quant16.stm", &q16, q16.size, "OK", "OK", 30, 0, "wave-6-5-30", "3.5");
    golden("good-one-frame.stm", &one, one.size, "OK", "OK", 1, 0, "wave-4-4-1", "10.1");
    /* Codec 3 (format 1.1) at KG 1 %, and in the error-bounded mode with the absolute
     * bound 0.01 on every coordinate (the manifest's optional 8th column). */
    c3 = encode_wave_codec(6, 5, 30, 8, 0.99, 0, 1.0, 0);
    c3b = encode_wave_codec(6, 5, 30, 8, 0.99, 0, 1.0, 0.01);
    golden("good-wave-libstm.stm", &c3, c3.size, "OK", "OK", 30, 0, "wave-6-5-30", "1.0");
    golden("good-wave-libstm-bounded.stm", &c3b, c3b.size, "OK", "OK", 30, 0, "wave-6-5-30",
           "- 0.01");
    /* Format 1.7 (0.11.0): the same codec 3 file, whose CONN chunk is now encoding 4
     * (the order-keeping traversal, shorter than encoding 2 on the wave);
     * good-wave-libstm.stm above was written by 0.10.0 and is 1.6 with encoding 2. */
    golden("good-wave-conn4.stm", &c3, c3.size, "OK", "OK", 30, 0, "wave-6-5-30", "1.0");
    /* Format 1.8 (0.12.0): the same codec 3 file, its groups range coded with model 1
     * (counted_model.h); good-wave-conn4.stm above was written by 0.11.0 (model 0). */
    golden("good-wave-model1.stm", &c3, c3.size, "OK", "OK", 30, 0, "wave-6-5-30", "1.0");
    /* Codec 3 at KG 1 % on the wave reordered (format 1.4, CONN encoding 3, 0.7.0):
     * test_golden reads it back in input order through stm_original_point_ids. */
    {
        bytes ro = encode_wave_reordered(6, 5, 30, 8, 0.99, 0, 1.0, 0, 2);
        golden("good-wave-reordered.stm", &ro, ro.size, "OK", "OK", 30, 0, "wave-6-5-30",
               "1.0");
        free(ro.data);
    }
    /* Format 1.6 (0.9.0): codec 3 at KG 1 % in blocks of 8, the times 0, 1, ... stored
     * as a progression in every segment and the index; and the same with times that
     * are no progression (t = f + f^2 / 64), stored as lists. */
    {
        double times[30];
        unsigned f;
        bytes pr = encode_wave_timed(6, 5, 30, 8, 0.99, 0, 1.0, 0, 0, NULL), li;
        for (f = 0; f < 30; f++)
            times[f] = (double)f + (double)(f * f) / 64.0;
        li = encode_wave_timed(6, 5, 30, 8, 0.99, 0, 1.0, 0, 0, times);
        golden("good-wave-times-progression.stm", &pr, pr.size, "OK", "OK", 30, 0,
               "wave-6-5-30", "1.0");
        golden("good-wave-times-list.stm", &li, li.size, "OK", "OK", 30, 0, "wave-6-5-30",
               "1.0");
        free(pr.data);
        free(li.data);
    }
    /* Cut in the middle of the third segment: two complete segments remain. */
    golden("good-cut-in-segment-3.stm", &f32, seg2 + 40, "OK", "OK", 16, 1, "wave-6-5-30",
           "3.17");
    /* Cut inside the index: every segment remains. */
    golden("good-cut-in-index.stm", &f32, idx + 30, "OK", "OK", 30, 1, "wave-6-5-30", "3.17");
    /* Format 1.3: arrays beside the positions (checked against golden_source.h by
     * test_arrays.cpp), the same cut inside the third segment's arrays chunk, and a
     * directory naming an unknown dtype. */
    {
        bytes ar = encode_wave_arrays(6, 5, 30, 8), cut;
        size_t at = header_size(&ar), avar[8], n = 0;
        while (at + 4 <= ar.size && n < 8) {
            if (memcmp(ar.data + at, "AVAR", 4) == 0)
                avar[n++] = at;
            at = at + 24 + (size_t)get64(ar.data + at + 8);
        }
        if (n != 4)
            die("good-wave-arrays.stm: expected 4 arrays chunks");
        golden("good-wave-arrays.stm", &ar, ar.size, "OK", "OK", 30, 0, "wave-6-5-30", "1.0");
        golden("good-wave-arrays-cut-in-arrays-3.stm", &ar, avar[2] + 40, "OK", "OK", 16, 1,
               "wave-6-5-30", "1.0");
        cut = copy_of(&ar);
        at = next_chunk(&cut, header_size(&cut)); /* the ARRD chunk after CONN */
        if (memcmp(cut.data + at, "ARRD", 4) != 0)
            die("good-wave-arrays.stm: no directory after the connectivity");
        /* count (4), name length (2), "temperature" (11), association, then dtype */
        cut.data[at + 24 + 4 + 2 + 11 + 1] = 11;
        fix_chunk_crcs(&cut, at);
        golden("bad-arrays-unknown-dtype.stm", &cut, cut.size, "CORRUPT", "-", 0, 0, "-", "-");
        free(cut.data);
        free(ar.data);
    }
    /* Format 1.8: the same wave and arrays as written since residual model 1 (issue
     * 15): the bounded temperature makes the file 1.8, and its blocks use model 1
     * where it is smaller (checked by test_arrays.cpp).  Also a fuzz seed. */
    wm1 = encode_wave_arrays(6, 5, 30, 8);
    golden("good-wave-arrays-model1.stm", &wm1, wm1.size, "OK", "OK", 30, 0, "wave-6-5-30",
           "1.0");
    /* Header and connectivity only. */
    golden("good-no-segment.stm", &f32, seg0, "OK", "-", 0, 1, "-", "-");
    /* Two vertex groups per segment, written by hand (labels, per-group payloads). */
    two = two_group_stream(&f32, seg0, 6, 5, 30, 12);
    golden("good-two-groups.stm", &two, two.size, "OK", "OK", 30, 0, "-", "-");

    /* Files that must fail. */
    b = copy_of(&f32);
    b.data[1] = 'X';
    golden("bad-magic.stm", &b, b.size, "CORRUPT", "-", 0, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    b.data[10] = STM_FORMAT_VERSION_MINOR + 1;
    fix_header_crc(&b);
    golden("bad-newer-minor-version.stm", &b, b.size, "UNSUPPORTED", "-", 0, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    b.data[8] = STM_FORMAT_VERSION_MAJOR + 1;
    fix_header_crc(&b);
    golden("bad-newer-major-version.stm", &b, b.size, "UNSUPPORTED", "-", 0, 0, "-", "-");
    free(b.data);

    golden("bad-empty.stm", &f32, 0, "TRUNCATED", "-", 0, 0, "-", "-");
    golden("bad-truncated-header.stm", &f32, 30, "TRUNCATED", "-", 0, 0, "-", "-");
    golden("bad-truncated-connectivity.stm", &f32, conn + 30, "TRUNCATED", "-", 0, 0, "-",
           "-");

    b = copy_of(&f32);
    b.data[44 + 8] ^= 0x10; /* a parameter value, CRC left as it was */
    golden("bad-header-crc.stm", &b, b.size, "CORRUPT", "-", 0, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    put32(b.data + 16, 1);
    fix_header_crc(&b);
    golden("bad-header-flags.stm", &b, b.size, "CORRUPT", "-", 0, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    put32(b.data + 20, 0x80000000u);
    fix_header_crc(&b);
    golden("bad-header-2e31-vertices.stm", &b, b.size, "CORRUPT", "-", 0, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    put32(b.data + 20, 0);
    fix_header_crc(&b);
    golden("bad-header-0-vertices.stm", &b, b.size, "CORRUPT", "-", 0, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    put64(b.data + 24, 0x7fffffffu);
    fix_header_crc(&b);
    golden("bad-header-2e31-cells.stm", &b, b.size, "CORRUPT", "-", 0, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    b.data[conn + 24 + 20] ^= 0x01; /* inside the zlib stream of the connectivity */
    golden("bad-connectivity-crc.stm", &b, b.size, "CORRUPT", "-", 0, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    put64(b.data + conn + 8, (uint64_t)1 << 40); /* a CONN chunk longer than the file */
    put32(b.data + conn + 20, crc(b.data + conn, 20));
    golden("bad-connectivity-longer-than-file.stm", &b, b.size, "CORRUPT", "-", 0, 0, "-",
           "-");
    free(b.data);

    b = copy_of(&f32);
    b.data[b.size - 10] ^= 0x01;
    golden("bad-trailer-crc.stm", &b, b.size, "CORRUPT", "-", 0, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    put64(b.data + idx + 24 + 8, (uint64_t)1 << 40); /* INDX claims 2^40 frames */
    fix_chunk_crcs(&b, idx);
    golden("bad-index-2e40-frames.stm", &b, b.size, "CORRUPT", "-", 0, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    put32(b.data + idx + 24, 0x40000000u); /* INDX claims 2^30 segments */
    fix_chunk_crcs(&b, idx);
    golden("bad-index-2e30-segments.stm", &b, b.size, "CORRUPT", "-", 0, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    b.data[seg2 - 5] ^= 0x01; /* the payload of segment 1 */
    golden("bad-segment-crc.stm", &b, b.size, "OK", "CORRUPT", 30, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    put32(b.data + seg0 + 24 + 4, 9); /* payload codec 9, unknown */
    fix_chunk_crcs(&b, seg0);
    golden("bad-segment-unknown-codec.stm", &b, b.size, "OK", "UNSUPPORTED", 30, 0, "-", "-");
    free(b.data);

    b = copy_of(&f32);
    put32(b.data + seg0 + 24 + 16, 0x80000000u); /* tau = 2^31 frames */
    fix_chunk_crcs(&b, seg0);
    golden("bad-segment-2e31-frames.stm", &b, b.size, "OK", "CORRUPT", 30, 0, "-", "-");
    free(b.data);

    if (fclose(manifest) != 0)
        die("expected.txt");

    /* Fuzz seeds: small valid streams for (a) and (b), settings for (c). */
    snprintf(path, sizeof(path), "%s/decode", corpus_dir);
    write_file(path, "seed-wave-f32.stm", f32.data, f32.size);
    write_file(path, "seed-wave-quant16.stm", q16.data, q16.size);
    write_file(path, "seed-one-frame.stm", one.data, one.size);
    write_file(path, "seed-cut.stm", f32.data, seg2 + 40);
    write_file(path, "seed-two-groups.stm", two.data, two.size);
    write_file(path, "seed-wave-libstm.stm", c3.data, c3.size);
    write_file(path, "seed-wave-libstm-bounded.stm", c3b.data, c3b.size);
    write_file(path, "seed-wave-arrays-model1.stm", wm1.data, wm1.size);
    {
        /* Meshes that were quadratic to decode (issue 19 rows 1-4). */
        static const struct {
            const char *kind, *name;
            uint32_t n;
        } patho[] = {{"fan", "seed-patho-fan.stm", 3000},
                     {"polygon", "seed-patho-polygon.stm", 2000},
                     {"repeat", "seed-patho-repeat.stm", 20000},
                     {"dense", "seed-patho-dense.stm", 3000},
                     {"cycle", "seed-patho-cycle.stm", 1000000}};
        size_t k;
        for (k = 0; k < sizeof(patho) / sizeof(patho[0]); k++) {
            bytes p = encode_pathological(patho[k].kind, patho[k].n);
            write_file(path, patho[k].name, p.data, p.size);
            free(p.data);
        }
    }
    {
        /* 32 operations (the most the target reads), from a fixed LCG. */
        uint8_t ops[1 + 4 * 32];
        uint32_t state = 777;
        size_t i;
        ops[0] = 32;
        for (i = 1; i < sizeof(ops); i++) {
            state = state * 1103515245u + 12345u;
            ops[i] = (uint8_t)(state >> 16);
        }
        bytes r = {NULL, 0, 0};
        snprintf(path, sizeof(path), "%s/random_access", corpus_dir);
        append(&r, ops, sizeof(ops));
        append(&r, f32.data, f32.size);
        write_file(path, "seed-wave-f32", r.data, r.size);
        r.size = sizeof(ops);
        append(&r, q16.data, q16.size);
        write_file(path, "seed-wave-quant16", r.data, r.size);
        r.size = sizeof(ops);
        append(&r, f32.data, seg2 + 40);
        write_file(path, "seed-cut", r.data, r.size);
        r.size = sizeof(ops);
        append(&r, two.data, two.size);
        write_file(path, "seed-two-groups", r.data, r.size);
        r.size = sizeof(ops);
        append(&r, c3.data, c3.size);
        write_file(path, "seed-wave-libstm", r.data, r.size);
        r.size = sizeof(ops);
        append(&r, c3b.data, c3b.size);
        write_file(path, "seed-wave-libstm-bounded", r.data, r.size);
        free(r.data);
    }
    {
        /* Settings bytes (V, F, block, omega, quant, batch, cells, cell mode), then
         * pseudo-random cells and coordinates (fuzz/fuzz_roundtrip.c). */
        static const uint8_t settings[][8] = {
            {8, 30, 7, 250, 0, 5, 6, 0},  {0, 0, 0, 0, 0, 0, 0, 0},
            {23, 39, 29, 255, 0, 15, 15, 0}, {3, 4, 1, 128, 210, 2, 1, 0},
            {15, 20, 4, 200, 0, 3, 10, 0}, {10, 12, 5, 240, 0, 4, 7, 2},
            {9, 6, 3, 220, 0, 2, 5, 3},
            /* codec 3 (fuzz_roundtrip.c: quant byte 110..199; odd = error-bounded) */
            {20, 35, 12, 230, 150, 6, 12, 0}, {14, 25, 9, 200, 151, 4, 8, 0},
            {23, 39, 29, 250, 171, 7, 15, 1}};
        size_t k, i;
        uint32_t state = 12345;
        snprintf(path, sizeof(path), "%s/roundtrip", corpus_dir);
        for (k = 0; k < sizeof(settings) / sizeof(settings[0]); k++) {
            uint8_t in[1024];
            char name[64];
            memcpy(in, settings[k], 8);
            for (i = 8; i < sizeof(in); i++) {
                state = state * 1103515245u + 12345u;
                in[i] = (uint8_t)(state >> 16);
            }
            snprintf(name, sizeof(name), "seed-%zu", k);
            write_file(path, name, in, k == 1 ? 8 : sizeof(in));
        }
    }
    free(f32.data);
    free(q16.data);
    free(one.data);
    free(two.data);
    free(c3.data);
    free(c3b.data);
    free(wm1.data);
    return 0;
}
