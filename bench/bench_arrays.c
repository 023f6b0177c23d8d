/*
 * bench_arrays.c - the array coder's time on the beam, for an A/B of two builds (issue
 * 15: residual model 1's decoding cost).  Not a test.
 *
 *     bench_arrays BEAM.raw [REPEATS [OUT_DIR [ARRAY]]]
 *
 * BEAM.raw is the beam of ../shared/data/fields as bench/fields/beam_raw.py writes it
 * (this program has no VTK reader).  For each of its point arrays (float64) and each
 * bound of 1e-3 and 1e-5 of the array's range (largest minus smallest value over every
 * component and step), REPEATS times (default 5), it measures:
 *
 *  file   through the public API (stm.h): the time to encode a file of the positions
 *         (double, the encoder's defaults) with that array alone, bounded, into memory
 *         (stm_encoder_open_callback .. stm_encoder_finish), and the time to decode
 *         every frame of the array from it, one frame per stm_decoder_read_array call,
 *         stepping forward (stm_decoder_open_memory excluded).  "pos" is the same
 *         encode without the array: file encode minus pos is about the array's share.
 *  block  the block coder alone (fields/array_codec.h, internal; the mesh order built
 *         once outside the clock): stm__array_encode_models of the 40 steps as one
 *         block (all its trials and its own check decode included) and a cursor
 *         decoding every frame, with the models the encoder may choose (model 1 on the
 *         beam) and with model 0 forced (model0 columns), which the public API cannot
 *         ask for.
 *
 * Every decoded value of both is checked against its bound (exit 1 on a miss).  Times
 * are medians over the repeats, in ms of the process's CPU time (all its threads;
 * clock_gettime(CLOCK_PROCESS_CPUTIME_ID)), which a shared machine's other load
 * disturbs far less than the wall clock (it stops while the process waits for a core;
 * caches and memory bandwidth are still shared).  With OUT_DIR the first repeat's files are
 * written there (NAME_1e-03.stm, ...) so that two builds' bytes can be compared.  The
 * machine's other load is not controlled: alternate the builds and compare medians.
 * With ARRAY (OUT_DIR "-" for none) only that array's block coder runs, with the
 * default models and no file (for a profiler: `valgrind --tool=callgrind
 * --toggle-collect=stm__array_cursor_next bench_arrays BEAM.raw 1 - S`), and the
 * fastest repeat is printed too.
 */
#include "stm.h"
#include "bench_util.h"
#include "fields/array_codec.h"
#include "mesh.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>

#define MAX_ARRAYS 16

/* CPU seconds of the process (see the top; now() of bench_util.h times the run). */
static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

typedef struct beam {
    uint32_t frames, points, hexes, num_arrays;
    double *times, *xyz;
    uint32_t *hex;
    char names[MAX_ARRAYS][64];
    uint32_t comps[MAX_ARRAYS];
    double *values[MAX_ARRAYS];
} beam;

static int read_exact(FILE *f, void *p, size_t n)
{
    return fread(p, 1, n, f) == n;
}

static int load(const char *path, beam *b)
{
    FILE *f = fopen(path, "rb");
    char magic[8];
    uint32_t hdr[4], a;
    int ok;
    memset(b, 0, sizeof(*b));
    if (!f)
        return 0;
    ok = read_exact(f, magic, 8) && !memcmp(magic, "STMBEAM1", 8) && read_exact(f, hdr, 16);
    if (ok) {
        b->frames = hdr[0];
        b->points = hdr[1];
        b->hexes = hdr[2];
        b->num_arrays = hdr[3];
        ok = b->num_arrays <= MAX_ARRAYS;
    }
    if (ok) {
        size_t F = b->frames, V = b->points;
        b->times = (double *)malloc(F * sizeof(double));
        b->xyz = (double *)malloc(F * V * 3 * sizeof(double));
        b->hex = (uint32_t *)malloc((size_t)b->hexes * 8 * sizeof(uint32_t));
        ok = b->times && b->xyz && b->hex && read_exact(f, b->times, F * sizeof(double)) &&
             read_exact(f, b->xyz, F * V * 3 * sizeof(double)) &&
             read_exact(f, b->hex, (size_t)b->hexes * 8 * sizeof(uint32_t));
        for (a = 0; ok && a < b->num_arrays; a++) {
            uint32_t len;
            ok = read_exact(f, &len, 4) && len < sizeof(b->names[a]) &&
                 read_exact(f, b->names[a], len) && read_exact(f, &b->comps[a], 4) &&
                 b->comps[a] >= 1 && b->comps[a] <= STM_ARRAY_MAX_COMPONENTS;
            if (ok) {
                size_t n = F * V * b->comps[a];
                b->names[a][len] = 0;
                b->values[a] = (double *)malloc(n * sizeof(double));
                ok = b->values[a] && read_exact(f, b->values[a], n * sizeof(double));
            }
        }
    }
    fclose(f);
    return ok;
}

/* Encodes the positions and, with array >= 0, that array within `rel` of `range`. */
static stm_status encode_file(const beam *b, const uint8_t *types, const uint32_t *offsets,
                              int array, double rel, double range, membuf *out)
{
    stm_encoder *enc = NULL;
    stm_status st = stm_encoder_create(&enc, NULL);
    uint32_t idx = 0;
    out->size = 0;
    if (st == STM_OK)
        st = stm_encoder_set_mesh(enc, b->points, b->hexes, types, offsets, b->hex);
    if (st == STM_OK && array >= 0)
        st = stm_encoder_add_array(enc, b->names[array], STM_POINT_DATA, STM_DTYPE_FLOAT64,
                                   b->comps[array], 0, &idx);
    if (st == STM_OK && array >= 0)
        st = stm_encoder_set_array_bound(enc, idx, 0, rel, range);
    if (st == STM_OK)
        st = stm_encoder_open_callback(enc, membuf_write, out);
    if (st == STM_OK && array >= 0)
        st = stm_encoder_push_array(enc, idx, b->values[array], b->frames);
    if (st == STM_OK)
        st = stm_encoder_push_frames_f64(enc, b->xyz, b->frames, b->times);
    if (st == STM_OK)
        st = stm_encoder_finish(enc);
    if (st != STM_OK && enc)
        fprintf(stderr, "encode: %s (%s)\n", stm_status_string(st), stm_encoder_error_detail(enc));
    stm_encoder_free(enc);
    return st;
}

/* 1 if every value of `got` (n values) is within bound of `want`. */
static int within(const double *want, const double *got, size_t n, double bound)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (!(fabs(got[i] - want[i]) <= bound))
            return 0;
    return 1;
}

/* Decodes every frame of the file's one array, frame by frame; the seconds, -1 on an
 * error or a value outside the bound. */
static double decode_file(const beam *b, int a, const membuf *file, double bound, double *frame)
{
    stm_decoder *dec = NULL;
    size_t row = (size_t)b->points * b->comps[a];
    uint32_t f, idx = 0;
    double t0, secs = -1;
    int ok = stm_decoder_create(&dec, NULL) == STM_OK &&
             stm_decoder_open_memory(dec, file->data, file->size) == STM_OK &&
             stm_decoder_find_array(dec, b->names[a], STM_POINT_DATA, &idx) == STM_OK;
    t0 = cpu_now();
    for (f = 0; ok && f < b->frames; f++)
        ok = stm_decoder_read_array(dec, idx, f, 1, frame + f * row) == STM_OK;
    if (ok)
        secs = cpu_now() - t0;
    if (ok && !within(b->values[a], frame, row * b->frames, bound)) {
        fprintf(stderr, "%s: a value outside its bound (file)\n", b->names[a]);
        secs = -1;
    }
    stm_decoder_free(dec);
    return secs;
}

/* The block coder alone: encode (models mask) and decode every frame; -1 on an error
 * or a miss.  *model gets the block's residual model (its header's byte 4). */
static int block_run(const stm__mem *mem, const stm__array_shape *shape, const double *values,
                     double bound, unsigned models, double *frames, double *enc_s,
                     double *dec_s, size_t *bytes, unsigned *model)
{
    stm__buf out;
    stm__array_figures fig;
    stm__array_cursor cur;
    char detail[256] = "";
    size_t row = (size_t)shape->num_tuples * shape->components;
    uint32_t f;
    double t0 = cpu_now();
    stm_status st;
    stm__buf_init(&out, mem);
    st = stm__array_encode_models(mem, shape, values, bound, models, &out, &fig, detail);
    *enc_s = cpu_now() - t0;
    if (st != STM_OK || fig.mismatch) {
        fprintf(stderr, "block encode: %s %s\n", stm_status_string(st), detail);
        stm__buf_free(&out);
        return 0;
    }
    *bytes = out.size;
    *model = out.data[4];
    t0 = cpu_now();
    st = stm__array_cursor_start(&cur, mem, shape, out.data, out.size, detail);
    for (f = 0; st == STM_OK && f < shape->num_frames; f++)
        st = stm__array_cursor_next(&cur, frames + f * row, detail);
    *dec_s = cpu_now() - t0;
    stm__array_cursor_free(&cur);
    stm__buf_free(&out);
    if (st != STM_OK) {
        fprintf(stderr, "block decode: %s %s\n", stm_status_string(st), detail);
        return 0;
    }
    if (!within(values, frames, row * shape->num_frames, bound)) {
        fprintf(stderr, "a value outside its bound (block)\n");
        return 0;
    }
    return 1;
}

int main(int argc, char **argv)
{
    static const double rels[2] = {1e-3, 1e-5};
    beam b;
    int repeats = argc > 2 ? atoi(argv[2]) : 5;
    const char *out_dir = argc > 3 && strcmp(argv[3], "-") ? argv[3] : NULL;
    const char *only = argc > 4 ? argv[4] : NULL;
    uint8_t *types;
    uint32_t *offsets, h, a, r;
    double *frames, *pos_t, pos_ms;
    membuf file = {NULL, 0, 0};
    stm__mem mem;
    stm__graph graph;
    stm__array_mesh amesh;
    stm__cells cells;
    size_t most = 0;
    int ri;
    double wall = now();
    if (argc < 2 || repeats < 1 || !load(argv[1], &b)) {
        fprintf(stderr, "usage: bench_arrays BEAM.raw [REPEATS [OUT_DIR]] (bench/fields/beam_raw.py)\n");
        return 2;
    }
    types = (uint8_t *)malloc(b.hexes);
    offsets = (uint32_t *)malloc(((size_t)b.hexes + 1) * sizeof(uint32_t));
    for (h = 0; h < b.hexes; h++) {
        types[h] = STM_CELL_HEXAHEDRON;
        offsets[h] = 8 * h;
    }
    offsets[b.hexes] = 8 * b.hexes;
    for (a = 0; a < b.num_arrays; a++)
        if (b.comps[a] > most)
            most = b.comps[a];
    frames = (double *)malloc((size_t)b.frames * b.points * most * sizeof(double));
    pos_t = (double *)malloc((size_t)repeats * sizeof(double));
    /* The mesh order of the block coder, as the encoder builds it (no reordering). */
    stm__mem_init(&mem, NULL);
    memset(&graph, 0, sizeof(graph));
    if (stm__graph_build(&mem, &graph, b.points, b.hexes, types, offsets, b.hex) != STM_OK)
        return 1;
    cells.num_vertices = b.points;
    cells.num_cells = b.hexes;
    cells.types = types;
    cells.offsets = offsets;
    cells.points = b.hex;
    if (stm__array_mesh_build(&mem, &graph, &cells, &amesh) != STM_OK)
        return 1;

    for (ri = 0; ri < repeats && !only; ri++) {
        double t0 = cpu_now();
        if (encode_file(&b, types, offsets, -1, 0, 0, &file) != STM_OK)
            return 1;
        pos_t[ri] = cpu_now() - t0;
    }
    pos_ms = only ? 0 : 1e3 * median(pos_t, repeats);
    printf("# %s, %u steps, %u points; libstm %s; medians of %d, ms; pos (positions alone) %.1f\n",
           argv[1], b.frames, b.points, stm_version_string(), repeats, pos_ms);
    printf("%-6s %-6s %9s %9s %9s | %8s %8s %5s %8s %8s %8s\n", "array", "bound", "file_enc",
           "file_dec", "bytes", "blk_enc", "blk_dec", "model", "blk_b", "m0_enc", "m0_dec");
    for (a = 0; a < b.num_arrays; a++) {
        size_t n = (size_t)b.frames * b.points * b.comps[a], i;
        double lo = b.values[a][0], hi = b.values[a][0];
        stm__array_shape shape;
        if (only && strcmp(only, b.names[a]))
            continue;
        for (i = 1; i < n; i++) {
            lo = b.values[a][i] < lo ? b.values[a][i] : lo;
            hi = b.values[a][i] > hi ? b.values[a][i] : hi;
        }
        shape.dtype = STM_DTYPE_FLOAT64;
        shape.components = b.comps[a];
        shape.num_tuples = b.points;
        shape.num_frames = b.frames;
        shape.mesh = &amesh;
        for (r = 0; r < 2; r++) {
            double bound = rels[r] * (hi - lo);
            double *fe = (double *)malloc(6 * (size_t)repeats * sizeof(double));
            double *fd = fe + repeats, *be = fd + repeats, *bd = be + repeats,
                   *me = bd + repeats, *md = me + repeats;
            size_t bytes = 0, bb = 0, mb = 0;
            unsigned model = 0, m0 = 0;
            for (ri = 0; ri < repeats; ri++) {
                double t0 = cpu_now();
                if (only) {
                    fe[ri] = fd[ri] = me[ri] = md[ri] = 0;
                    if (!block_run(&mem, &shape, b.values[a], bound, STM__ARRAY_MODELS_ALL,
                                   frames, &be[ri], &bd[ri], &bb, &model))
                        return 1;
                    continue;
                }
                if (encode_file(&b, types, offsets, (int)a, rels[r], hi - lo, &file) != STM_OK)
                    return 1;
                fe[ri] = cpu_now() - t0;
                bytes = file.size;
                if (out_dir && ri == 0) {
                    char path[1024];
                    FILE *f;
                    snprintf(path, sizeof(path), "%s/%s_%.0e.stm", out_dir, b.names[a], rels[r]);
                    f = fopen(path, "wb");
                    if (!f || fwrite(file.data, 1, file.size, f) != file.size)
                        return 1;
                    fclose(f);
                }
                fd[ri] = decode_file(&b, (int)a, &file, bound, frames);
                if (fd[ri] < 0)
                    return 1;
                if (!block_run(&mem, &shape, b.values[a], bound, STM__ARRAY_MODELS_ALL, frames,
                               &be[ri], &bd[ri], &bb, &model) ||
                    !block_run(&mem, &shape, b.values[a], bound, STM__ARRAY_MODELS_BASIC, frames,
                               &me[ri], &md[ri], &mb, &m0))
                    return 1;
            }
            printf("%-6s %-6.0e %9.1f %9.2f %9zu | %8.1f %8.2f %5u %8zu %8.1f %8.2f\n",
                   b.names[a], rels[r], 1e3 * median(fe, repeats), 1e3 * median(fd, repeats),
                   bytes, 1e3 * median(be, repeats), 1e3 * median(bd, repeats), model, bb,
                   1e3 * median(me, repeats), 1e3 * median(md, repeats));
            if (only) /* median() sorted them: the fastest repeats, less hit by the load */
                printf("#      fastest: blk_enc %.1f blk_dec %.2f\n", 1e3 * be[0], 1e3 * bd[0]);
            fflush(stdout);
            free(fe);
        }
    }
    printf("# %.1f s of wall clock in all\n", now() - wall);
    stm__array_mesh_free(&mem, &amesh);
    stm__graph_free(&mem, &graph);
    free(file.data);
    free(frames);
    free(pos_t);
    free(types);
    free(offsets);
    for (a = 0; a < b.num_arrays; a++)
        free(b.values[a]);
    free(b.times);
    free(b.xyz);
    free(b.hex);
    return 0;
}
