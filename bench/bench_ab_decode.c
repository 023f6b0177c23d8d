/*
 * bench_ab_decode: an interleaved A/B of two builds of libstm's decoder (issue 18).
 *
 *   bench_ab_decode A/libstm.so B/libstm.so REPEATS FILE.stm...
 *   (environment: COLD=1 times the first frame of a freshly opened decoder instead of
 *   every frame; CELLS=1 times stm_decoder_get_cells instead, the connectivity's decoding
 *   alone, which the first frame also pays but among the first segment's costs; an
 *   argument A.stm=B.stm gives each build its own file of the same animation, for a
 *   build that cannot read the other's format version)
 *
 * Both shared libraries are loaded into this one process (dlmopen, each in a namespace
 * of its own, so that two builds with the same soname stay apart) and every repeat
 * decodes each file with A and with B in turn, A first on even repeats and B first on
 * odd ones.  A decode is what an application does: create a decoder, open the file's
 * bytes from memory, read every frame (or the first) into one buffer, free the
 * decoder; the bytes are read from disk once, before any timing.  Two builds timed in
 * separate runs on this shared 2-core machine differed by up to 2x between runs; timed
 * pair by pair they see the same load, so the ratio of each pair is what is reported:
 * per file the medians of A's and B's wall-clock times and the median of the per-pair
 * ratios A / B (above 1: B is faster).  The decoded floats of A and B are compared
 * byte for byte ("same" or "DIFF"); a build change meant to be bit-exact must say
 * "same" (with CELLS=1: the cell types, offsets and point ids).  Not a test.
 */
#define _GNU_SOURCE /* dlmopen */
#include "stm.h"

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct build {
    stm_status (*create)(stm_decoder **, const stm_allocator *);
    stm_status (*open_memory)(stm_decoder *, const void *, size_t);
    uint32_t (*num_vertices)(const stm_decoder *);
    uint64_t (*num_frames)(const stm_decoder *);
    size_t (*num_cells)(const stm_decoder *);
    size_t (*connectivity_size)(const stm_decoder *);
    stm_status (*get_cells)(const stm_decoder *, uint8_t *, uint32_t *, uint32_t *);
    stm_status (*read_frames)(stm_decoder *, uint64_t, uint64_t, float *);
    void (*destroy)(stm_decoder *);
} build;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof(double), cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* dlsym's object pointer to a function pointer (POSIX allows it; C99 has no cast). */
static void sym(void *lib, const char *name, void *fn)
{
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "bench_ab_decode: %s: %s\n", name, dlerror());
        exit(2);
    }
    memcpy(fn, &p, sizeof(p));
}

static void load(build *b, const char *path)
{
    void *lib = dlmopen(LM_ID_NEWLM, path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "bench_ab_decode: %s\n", dlerror());
        exit(2);
    }
    sym(lib, "stm_decoder_create", &b->create);
    sym(lib, "stm_decoder_open_memory", &b->open_memory);
    sym(lib, "stm_decoder_num_vertices", &b->num_vertices);
    sym(lib, "stm_decoder_num_frames", &b->num_frames);
    sym(lib, "stm_decoder_read_frames", &b->read_frames);
    sym(lib, "stm_decoder_num_cells", &b->num_cells);
    sym(lib, "stm_decoder_connectivity_size", &b->connectivity_size);
    sym(lib, "stm_decoder_get_cells", &b->get_cells);
    sym(lib, "stm_decoder_free", &b->destroy);
}

/* The whole file, or exit. */
static unsigned char *read_file(const char *path, size_t *size)
{
    FILE *fp = fopen(path, "rb");
    long n = -1;
    unsigned char *bytes = NULL;
    if (fp && fseek(fp, 0, SEEK_END) == 0 && (n = ftell(fp)) > 0 && fseek(fp, 0, SEEK_SET) == 0)
        bytes = (unsigned char *)malloc((size_t)n);
    if (!bytes || fread(bytes, 1, (size_t)n, fp) != (size_t)n) {
        fprintf(stderr, "bench_ab_decode: cannot read %s\n", path);
        exit(2);
    }
    fclose(fp);
    *size = (size_t)n;
    return bytes;
}

/* One decode; the time in seconds, or -1 on an error.  frames 0: the cells, into out as
 * num_cells + 1 offsets, the point ids, then the types. */
static double decode(const build *b, const void *bytes, size_t size, uint64_t frames,
                     float *out)
{
    stm_decoder *d = NULL;
    stm_status st;
    double t = now();
    if (b->create(&d, NULL) != STM_OK)
        return -1;
    st = b->open_memory(d, bytes, size);
    if (st == STM_OK && frames == 0) {
        uint32_t *offsets = (uint32_t *)(void *)out, *ids = offsets + b->num_cells(d) + 1;
        st = b->get_cells(d, (uint8_t *)(ids + b->connectivity_size(d)), offsets, ids);
    } else if (st == STM_OK) {
        st = b->read_frames(d, 0, frames, out);
    }
    b->destroy(d);
    return st == STM_OK ? now() - t : -1;
}

int main(int argc, char **argv)
{
    build a, b;
    int repeats, f, r, cold = getenv("COLD") != NULL, cells = getenv("CELLS") != NULL,
                       failed = 0;
    if (argc < 5 || (repeats = atoi(argv[3])) < 1) {
        fprintf(stderr, "usage: bench_ab_decode A.so B.so REPEATS FILE.stm...\n");
        return 1;
    }
    load(&a, argv[1]);
    load(&b, argv[2]);
    printf("%-28s %10s %10s %10s  %s\n", "file", "A ms", "B ms", "A/B",
           cells ? "(cells)" : cold ? "(first frame)" : "(every frame)");
    for (f = 4; f < argc; f++) {
        char path_a[4096], *path_b;
        size_t size_a, size_b;
        unsigned char *bytes_a, *bytes_b;
        stm_decoder *d = NULL;
        uint64_t frames;
        size_t floats;
        float *out_a, *out_b;
        double *ta, *tb, *ratio;
        snprintf(path_a, sizeof path_a, "%s", argv[f]);
        path_b = strchr(path_a, '=');
        if (path_b)
            *path_b++ = '\0';
        else
            path_b = path_a;
        bytes_a = read_file(path_a, &size_a);
        bytes_b = read_file(path_b, &size_b);
        if (a.create(&d, NULL) != STM_OK || a.open_memory(d, bytes_a, size_a) != STM_OK) {
            fprintf(stderr, "bench_ab_decode: A cannot open %s\n", path_a);
            return 2;
        }
        frames = cells ? 0 : cold ? 1 : a.num_frames(d);
        floats = (size_t)a.num_vertices(d) * 3 * (size_t)frames;
        if (cells) /* 4-byte words: the offsets, the ids, the types (rounded up) */
            floats = a.num_cells(d) + 1 + a.connectivity_size(d) + a.num_cells(d) / 4 + 1;
        a.destroy(d);
        out_a = (float *)calloc(floats, sizeof(float));
        out_b = (float *)calloc(floats, sizeof(float));
        ta = (double *)malloc((size_t)repeats * sizeof(double));
        tb = (double *)malloc((size_t)repeats * sizeof(double));
        ratio = (double *)malloc((size_t)repeats * sizeof(double));
        if (!out_a || !out_b || !ta || !tb || !ratio) {
            fprintf(stderr, "bench_ab_decode: out of memory\n");
            return 2;
        }
        for (r = 0; r < repeats; r++) {
            if (r % 2 == 0) {
                ta[r] = decode(&a, bytes_a, size_a, frames, out_a);
                tb[r] = decode(&b, bytes_b, size_b, frames, out_b);
            } else {
                tb[r] = decode(&b, bytes_b, size_b, frames, out_b);
                ta[r] = decode(&a, bytes_a, size_a, frames, out_a);
            }
            if (ta[r] < 0 || tb[r] < 0) {
                fprintf(stderr, "bench_ab_decode: %s does not decode with %s\n", argv[f],
                        ta[r] < 0 ? "A" : "B");
                return 2;
            }
            ratio[r] = ta[r] / tb[r];
        }
        {
            const int same = memcmp(out_a, out_b, floats * sizeof(float)) == 0;
            printf("%-28s %10.3f %10.3f %10.3f  %s\n", argv[f], 1e3 * median(ta, repeats),
                   1e3 * median(tb, repeats), median(ratio, repeats), same ? "same" : "DIFF");
            failed |= !same;
        }
        free(bytes_a);
        free(bytes_b);
        free(out_a);
        free(out_b);
        free(ta);
        free(tb);
        free(ratio);
    }
    return failed ? 3 : 0;
}
