/*
 * bench_core.c - speed and memory of libstm's core on every shared data set.
 *
 * For each animation (../shared/data/NAME/NAME.{obj,pc2}) and a codec and mode
 * (--codec trajectory|paper, default libstm: codec 3 at its default, the visual default
 * of stm.h, or at --target-kg X;
 * --mode long|fixed|adaptive, default long; paper means codec 1 with omega 0.99,
 * float32 payload; fixed means blocks of 25 frames), it measures:
 *  - encode throughput: MB/s of float32 input, pushing 16 frames at a time into an
 *    in-memory callback (the PC2 is loaded first and not timed);
 *  - full decode throughput: MB/s of float32 output of stm_decoder_read_frames over
 *    the whole sequence, from a freshly opened in-memory decoder (open included);
 *  - one-frame latency, cold: open done, then the first frame of a segment not yet
 *    decoded (inflate + reconstruct), over every segment; warm: the next frame of the
 *    segment just decoded;
 *  - metadata: what `stm info` asks, from a freshly opened in-memory decoder (open
 *    included): every segment's facts and every group's vertices and components,
 *    which read and check each segment's chunk but decode no payload; reported in ms
 *    and as a fraction of the full decode's time (issue 13: at most 1/10);
 *  - quality: the KG error, STED (stm_metric_sted) and the vertex-normal error (mean
 *    and 95th percentile in degrees, stm_metric_normal_error on the OBJ's triangles)
 *    of the decoded frames;
 *  - encode time: the median wall time of one encode, in seconds (the same runs as
 *    the encode throughput);
 *  - encoder peak memory: the largest number of bytes live through the encoder's
 *    allocator hook (so it counts exactly libstm's heap; LAPACK's and zlib's internal
 *    workspaces that bypass the hook are not in it - zlib's are routed through it),
 *    compared with one block of frames (block * 3V * 4 bytes) plus the connectivity.
 * Each timing is the median of REPEAT runs.  Run with OPENBLAS_NUM_THREADS=1 for
 * single-threaded figures (bench/run_bench_core.sh does).
 *
 * The memory reference is the frames the encoder buffers: 25 (fixed), 50
 * (adaptive: max(gamma_init, gamma_max)) or min(F, 512) (long).
 *
 * Usage: bench_core [--repeat N] [--json OUT.json] [--data DIR] [--target-kg X]
 *                   [--mode long|fixed|adaptive] [--codec trajectory|paper]
 *                   [--reorder 1] [NAME ...]
 * --reorder 1: the file reorders vertices and cells (STM_PARAM_REORDER, issue 18); the
 * quality figures are taken after putting the decoded frames back in input order.
 */
#if defined(__linux__) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE /* sync_file_range */
#endif
#include "anim_io.h"
#include "stm.h"
#include "bench_util.h"

#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

typedef struct counting {
    size_t live, peak;
} counting;

/* Each block carries its size in a 16-byte prefix so that free can subtract it. */
static void *count_alloc(void *opaque, size_t size)
{
    counting *c = (counting *)opaque;
    unsigned char *p = (unsigned char *)malloc(size + 16);
    if (!p)
        return NULL;
    memcpy(p, &size, sizeof(size));
    c->live += size;
    if (c->live > c->peak)
        c->peak = c->live;
    return p + 16;
}

static void count_free(void *opaque, void *ptr)
{
    counting *c = (counting *)opaque;
    size_t size;
    unsigned char *p;
    if (!ptr)
        return;
    p = (unsigned char *)ptr - 16;
    memcpy(&size, p, sizeof(size));
    c->live -= size;
    free(p);
}

typedef struct result {
    const char *name;
    uint32_t V;
    uint64_t F;
    size_t bytes;
    double bpvf, kg, sted, normal_mean, normal_p95, enc_s;
    double enc_mbs, dec_mbs, cold_ms, warm_ms, info_ms, info_ratio;
    /* Issue 18: the full decode on 2 decoder threads, a memcpy of the same output
     * bytes, the decode written to a PC2 file as `stm decode` writes it, and the same
     * bytes written raw (both through a temporary file, synced, renamed). */
    double dec2_mbs, copy_mbs, pc2_ms, pc2t_ms, raw_ms;
    size_t peak, block_bytes, conn_bytes;
} result;

static int die(const char *what, const char *detail)
{
    fprintf(stderr, "bench_core: %s: %s\n", what, detail);
    exit(2);
}

static int buffered_frames(int mode, uint64_t F)
{
    return mode == 1 ? 50 : mode == 0 ? 25 : (int)(F < 512 ? F : 512);
}

static int bench_fsync(FILE *fp)
{
    return fsync(fileno(fp));
}

/* Decodes the whole stream into `out` on `threads` decoder threads, open included. */
static double time_decode(const membuf *m, uint64_t F, uint32_t threads, float *out,
                          const char *name)
{
    stm_decoder *dec;
    double t0 = now(), t;
    if (stm_decoder_create(&dec, NULL) != STM_OK || stm_decoder_set_threads(dec, threads) ||
        stm_decoder_open_memory(dec, m->data, m->size) != STM_OK)
        die(name, "open");
    if (stm_decoder_read_frames(dec, 0, F, out) != STM_OK)
        die(name, stm_decoder_error_detail(dec));
    t = now() - t0;
    stm_decoder_free(dec);
    return t;
}

/* The frames per batch of `stm decode` (tools/cli_common.c batch_frames: 16, halved
 * while a batch exceeds 64 MiB). */
static size_t decode_batch(uint32_t V)
{
    size_t n = 16;
    while (n > 1 && (size_t)V * 12u * n > ((size_t)64 << 20))
        n /= 2;
    return n;
}

/* What `stm decode IN.stm -o OUT.pc2 [--threads N]` does once its input is open:
 * frames decoded in batches (decode_batch) into one buffer and written by anim_io's PC2 writer (a
 * temporary file whose bytes go to the disk as they come, synced and renamed into
 * place).  The file is removed after. */
static double time_decode_to_pc2(const membuf *m, uint32_t V, uint64_t F, uint32_t threads,
                                 float *buf, const char *path, const char *name)
{
    stm_decoder *dec;
    stm_aio_pc2_writer *w;
    char err[512];
    uint64_t f;
    size_t batch = decode_batch(V);
    double t0 = now(), t;
    if (stm_decoder_create(&dec, NULL) != STM_OK || stm_decoder_set_threads(dec, threads) ||
        stm_decoder_open_memory(dec, m->data, m->size) != STM_OK)
        die(name, "open");
    if (stm_aio_pc2_writer_open(&w, path, V, F, 0, 1, err, sizeof err) != STM_AIO_OK)
        die(path, err);
    for (f = 0; f < F; f += batch) {
        size_t n = F - f < batch ? (size_t)(F - f) : batch;
        if (stm_decoder_read_frames(dec, f, n, buf) != STM_OK)
            die(name, stm_decoder_error_detail(dec));
        if (stm_aio_pc2_writer_write(w, buf, n, err, sizeof err) != STM_AIO_OK)
            die(path, err);
    }
    if (stm_aio_pc2_writer_close(w, err, sizeof err) != STM_AIO_OK)
        die(path, err);
    t = now() - t0;
    stm_decoder_free(dec);
    remove(path);
    return t;
}

/* The baseline: the same bytes (the PC2's 32-byte header and the frames, from memory)
 * written as the writer writes them: a temporary file, one fwrite per batch, the
 * disk's writing started every MiB (sync_file_range on Linux, as anim_io's
 * stm_aio__start_writeback), flushed, synced, closed, renamed and the folder synced;
 * removed after. */
static double time_raw_write(const float *xyz, uint32_t V, uint64_t F, const char *path,
                             const char *name)
{
    char tmp[4200];
    unsigned char header[32] = {0};
    FILE *fp;
    uint64_t f, offset = 32, started = 0;
    size_t frame_floats = 3 * (size_t)V, batch = decode_batch(V);
    int dir;
    double t0 = now(), t;
    snprintf(tmp, sizeof tmp, "%s.raw.partial", path);
    fp = fopen(tmp, "wb");
    if (!fp || fwrite(header, 1, sizeof header, fp) != sizeof header)
        die(name, "cannot write the raw baseline");
    for (f = 0; f < F; f += batch) {
        size_t n = (F - f < batch ? (size_t)(F - f) : batch) * frame_floats;
        if (fwrite(xyz + f * frame_floats, sizeof(float), n, fp) != n)
            die(name, "cannot write the raw baseline");
        offset += 4 * (uint64_t)n;
        if (offset - started >= ((uint64_t)1 << 20)) {
            if (fflush(fp) != 0)
                die(name, "cannot write the raw baseline");
#if defined(__linux__) && defined(SYNC_FILE_RANGE_WRITE)
            (void)sync_file_range(fileno(fp), (off_t)started, (off_t)(offset - started),
                                  SYNC_FILE_RANGE_WRITE);
#endif
            started = offset;
        }
    }
    if (fflush(fp) != 0 || bench_fsync(fp) != 0 || fclose(fp) != 0 || rename(tmp, path) != 0)
        die(name, "cannot write the raw baseline");
    { /* the folder, as the writer syncs it after its rename */
        char folder[4200];
        char *slash;
        snprintf(folder, sizeof folder, "%s", path);
        slash = strrchr(folder, '/');
        if (slash)
            *(slash == folder ? slash + 1 : slash) = '\0';
        dir = open(slash ? folder : ".", O_RDONLY);
    }
    if (dir >= 0) {
        (void)fsync(dir);
        close(dir);
    }
    t = now() - t0;
    remove(path);
    return t;
}

/* With --reorder: the permutation the encoder chose, from a second encode with
 * STM_PARAM_REORDER 2 (its stm_original_point_ids; the same permutation as 1's, checked
 * on the decoded frames), so that the decoded frames can be compared with the input
 * in its own order.  Untimed. */
static uint32_t *original_ids(const char *name, const result *r, const stm_aio_mesh *mesh,
                              const float *xyz, int mode, double target_kg,
                              const float *decoded1)
{
    stm_encoder *enc;
    stm_decoder *dec;
    membuf m2 = {NULL, 0, 0};
    uint32_t index, *ids = (uint32_t *)malloc((size_t)r->V * sizeof(uint32_t));
    size_t n = 3 * (size_t)r->V * r->F;
    float *decoded2 = (float *)malloc(n * sizeof(float));
    if (!ids || !decoded2 || stm_encoder_create(&enc, NULL) != STM_OK)
        die(name, "out of memory");
    stm_encoder_set_param(enc, STM_PARAM_MODE, mode);
    stm_encoder_set_param(enc, STM_PARAM_REORDER, 2);
    if (target_kg > 0)
        stm_encoder_set_param(enc, STM_PARAM_TARGET_KG, target_kg);
    if (stm_encoder_set_mesh(enc, r->V, mesh->num_cells, mesh->cell_types, mesh->cell_offsets,
                             mesh->connectivity) != STM_OK ||
        stm_encoder_open_callback(enc, membuf_write, &m2) != STM_OK ||
        stm_encoder_push_frames(enc, xyz, r->F, NULL) != STM_OK ||
        stm_encoder_finish(enc) != STM_OK)
        die(name, stm_encoder_error_detail(enc));
    stm_encoder_free(enc);
    if (stm_decoder_create(&dec, NULL) != STM_OK ||
        stm_decoder_open_memory(dec, m2.data, m2.size) != STM_OK ||
        stm_decoder_find_array(dec, "stm_original_point_ids", STM_POINT_DATA, &index) !=
            STM_OK ||
        stm_decoder_read_array(dec, index, 0, 1, ids) != STM_OK ||
        stm_decoder_read_frames(dec, 0, r->F, decoded2) != STM_OK)
        die(name, "the reorder 2 file does not read back");
    stm_decoder_free(dec);
    if (memcmp(decoded1, decoded2, n * sizeof(float)) != 0)
        die(name, "reorder 1 and 2 decode to different frames: the ids do not apply");
    free(decoded2);
    free(m2.data);
    return ids;
}

static void run(const char *dir, const char *name, int repeat, int mode, int codec,
                double target_kg, int reorder, result *r)
{
    char path[4096], err[512];
    stm_aio_mesh mesh;
    stm_aio_reader *rd;
    float *xyz, *out;
    size_t frame_floats, got;
    double *t_enc, *t_dec, *t_cold, *t_warm, *t_info, *t_dec2, *t_copy, *t_pc2, *t_pc2t;
    double *t_raw;
    float *copy;
    char pc2_path[4096];
    int i;
    membuf m = {NULL, 0, 0};
    uint32_t s, nseg;
    int block;

    memset(&mesh, 0, sizeof(mesh));
    snprintf(path, sizeof(path), "%s/%s/%s.obj", dir, name, name);
    if (stm_aio_read_obj(path, &mesh, err, sizeof(err)) != STM_AIO_OK)
        die(path, err);
    snprintf(path, sizeof(path), "%s/%s/%s.pc2", dir, name, name);
    if (stm_aio_reader_open(&rd, path, STM_AIO_FORMAT_PC2, err, sizeof(err)) != STM_AIO_OK)
        die(path, err);
    r->name = name;
    r->V = stm_aio_reader_num_vertices(rd);
    r->F = stm_aio_reader_num_frames(rd);
    frame_floats = 3 * (size_t)r->V;
    xyz = (float *)malloc(frame_floats * r->F * sizeof(float));
    out = (float *)malloc(frame_floats * r->F * sizeof(float));
    copy = (float *)malloc(frame_floats * r->F * sizeof(float));
    if (!xyz || !out || !copy)
        die(name, "out of memory");
    memset(copy, 0, frame_floats * r->F * sizeof(float)); /* no page faults in the memcpy */
    if (stm_aio_reader_read(rd, xyz, r->F, &got, err, sizeof(err)) != STM_AIO_OK)
        die(path, err);
    stm_aio_reader_close(rd);
    block = buffered_frames(mode, r->F);

    t_enc = (double *)calloc((size_t)repeat, sizeof(double));
    t_dec = (double *)calloc((size_t)repeat, sizeof(double));
    t_cold = (double *)calloc((size_t)repeat, sizeof(double));
    t_warm = (double *)calloc((size_t)repeat, sizeof(double));
    t_info = (double *)calloc((size_t)repeat, sizeof(double));
    t_dec2 = (double *)calloc((size_t)repeat, sizeof(double));
    t_copy = (double *)calloc((size_t)repeat, sizeof(double));
    t_pc2 = (double *)calloc((size_t)repeat, sizeof(double));
    t_pc2t = (double *)calloc((size_t)repeat, sizeof(double));
    t_raw = (double *)calloc((size_t)repeat, sizeof(double));
    snprintf(pc2_path, sizeof pc2_path, "%s/bench_core_%s_%ld.pc2",
             getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp", name, (long)getpid());
    for (i = 0; i < repeat; i++) {
        counting c = {0, 0};
        stm_allocator alloc;
        stm_encoder *enc;
        uint64_t f;
        double t0;
        alloc.alloc = count_alloc;
        alloc.free = count_free;
        alloc.opaque = &c;
        m.size = 0;
        t0 = now();
        if (stm_encoder_create(&enc, &alloc) != STM_OK)
            die(name, "create");
        stm_encoder_set_param(enc, STM_PARAM_MODE, mode);
        stm_encoder_set_param(enc, STM_PARAM_CODEC, codec);
        if (mode == 0)
            stm_encoder_set_param(enc, STM_PARAM_BLOCK_FRAMES, 25);
        if (target_kg > 0 && codec == 3)
            stm_encoder_set_param(enc, STM_PARAM_TARGET_KG, target_kg);
        if (reorder)
            stm_encoder_set_param(enc, STM_PARAM_REORDER, reorder);
        if (stm_encoder_set_mesh(enc, r->V, mesh.num_cells, mesh.cell_types, mesh.cell_offsets,
                                 mesh.connectivity) != STM_OK ||
            stm_encoder_open_callback(enc, membuf_write, &m) != STM_OK)
            die(name, stm_encoder_error_detail(enc));
        for (f = 0; f < r->F; f += 16) {
            size_t n = r->F - f < 16 ? (size_t)(r->F - f) : 16;
            if (stm_encoder_push_frames(enc, xyz + f * frame_floats, n, NULL) != STM_OK)
                die(name, stm_encoder_error_detail(enc));
        }
        if (stm_encoder_finish(enc) != STM_OK)
            die(name, stm_encoder_error_detail(enc));
        stm_encoder_free(enc);
        t_enc[i] = now() - t0;
        r->peak = c.peak;
    }
    r->bytes = m.size;
    r->bpvf = stm_metric_bpvf(m.size, r->V, r->F);
    r->block_bytes = (size_t)block * frame_floats * sizeof(float);
    r->conn_bytes = mesh.num_cells * 5 + mesh.cell_offsets[mesh.num_cells] * 4;

    for (i = 0; i < repeat; i++) {
        stm_decoder *dec;
        double t0 = now(), cold = 0, warm = 0;
        if (stm_decoder_create(&dec, NULL) != STM_OK ||
            stm_decoder_open_memory(dec, m.data, m.size) != STM_OK)
            die(name, "open");
        if (stm_decoder_read_frames(dec, 0, r->F, out) != STM_OK)
            die(name, stm_decoder_error_detail(dec));
        t_dec[i] = now() - t0;
        stm_decoder_free(dec);

        /* Latency: a fresh decoder; for each segment, its first frame (cold: the
         * segment decoded before is another one) then the next one (warm). */
        stm_decoder_create(&dec, NULL);
        stm_decoder_open_memory(dec, m.data, m.size);
        nseg = stm_decoder_num_segments(dec);
        for (s = 0; s < nseg; s++) {
            uint64_t first;
            uint32_t n;
            stm_decoder_segment_info(dec, s, &first, &n, NULL, NULL, NULL, NULL);
            t0 = now();
            stm_decoder_read_frame(dec, first, out);
            cold += now() - t0;
            t0 = now();
            stm_decoder_read_frame(dec, first + (n > 1 ? 1 : 0), out);
            warm += now() - t0;
        }
        t_cold[i] = cold / nseg;
        t_warm[i] = warm / nseg;
        stm_decoder_free(dec);

        /* Metadata, as `stm info` reads it. */
        t0 = now();
        if (stm_decoder_create(&dec, NULL) != STM_OK ||
            stm_decoder_open_memory(dec, m.data, m.size) != STM_OK)
            die(name, "open");
        for (s = 0; s < nseg; s++) {
            uint32_t g, groups = 0, nv, k;
            if (stm_decoder_segment_info(dec, s, NULL, NULL, NULL, NULL, NULL, &groups) !=
                STM_OK)
                die(name, stm_decoder_error_detail(dec));
            for (g = 0; g < groups; g++)
                stm_decoder_segment_group(dec, s, g, &nv, &k);
        }
        stm_decoder_free(dec);
        t_info[i] = now() - t0;

        /* Issue 18's comparisons, alternating within the repeat so that the
         * machine's drift hits each alike. */
        t_dec2[i] = time_decode(&m, r->F, 2, out, name);
        t0 = now();
        memcpy(copy, out, frame_floats * r->F * sizeof(float));
        t_copy[i] = now() - t0;
        t_pc2[i] = time_decode_to_pc2(&m, r->V, r->F, 1, copy, pc2_path, name);
        t_raw[i] = time_raw_write(out, r->V, r->F, pc2_path, name);
        t_pc2t[i] = time_decode_to_pc2(&m, r->V, r->F, 2, copy, pc2_path, name);
    }
    {
        stm_decoder *dec;
        stm_decoder_create(&dec, NULL);
        stm_decoder_open_memory(dec, m.data, m.size);
        stm_decoder_read_frames(dec, 0, r->F, out);
        stm_decoder_free(dec);
        if (reorder) { /* back to the input's vertex order (copy is free by now) */
            uint32_t *ids = original_ids(name, r, &mesh, xyz, mode, target_kg, out);
            uint64_t f;
            uint32_t v;
            for (f = 0; f < r->F; f++)
                for (v = 0; v < r->V; v++)
                    memcpy(copy + f * frame_floats + 3 * (size_t)ids[v],
                           out + f * frame_floats + 3 * (size_t)v, 3 * sizeof(float));
            memcpy(out, copy, frame_floats * r->F * sizeof(float));
            free(ids);
        }
        stm_metric_kg_error(r->V, r->F, xyz, out, &r->kg);
        if (stm_metric_sted(r->V, r->F, xyz, out, mesh.num_cells, mesh.cell_types,
                            mesh.cell_offsets, mesh.connectivity, NULL, &r->sted, NULL,
                            NULL) != STM_OK)
            r->sted = NAN;
        {
            stm_normal_error ne;
            if (stm_metric_normal_error(r->V, r->F, xyz, out, mesh.num_cells, mesh.cell_types,
                                        mesh.cell_offsets, mesh.connectivity, NULL,
                                        &ne) != STM_OK)
                die(name, "normal error");
            r->normal_mean = ne.mean_deg;
            r->normal_p95 = ne.p95_deg;
        }
    }
    {
        double mb = frame_floats * r->F * sizeof(float) / 1e6;
        r->enc_mbs = mb / median(t_enc, repeat);
        r->enc_s = median(t_enc, repeat);
        r->dec_mbs = mb / median(t_dec, repeat);
        r->cold_ms = 1e3 * median(t_cold, repeat);
        r->warm_ms = 1e3 * median(t_warm, repeat);
        r->info_ms = 1e3 * median(t_info, repeat);
        r->info_ratio = median(t_info, repeat) / median(t_dec, repeat);
        r->dec2_mbs = mb / median(t_dec2, repeat);
        r->copy_mbs = mb / median(t_copy, repeat);
        r->pc2_ms = 1e3 * median(t_pc2, repeat);
        r->raw_ms = 1e3 * median(t_raw, repeat);
        r->pc2t_ms = 1e3 * median(t_pc2t, repeat);
    }
    free(t_enc);
    free(t_dec);
    free(t_cold);
    free(t_warm);
    free(t_info);
    free(t_dec2);
    free(t_copy);
    free(t_pc2);
    free(t_pc2t);
    free(t_raw);
    free(copy);
    free(m.data);
    free(xyz);
    free(out);
    stm_aio_mesh_free(&mesh);
}

int main(int argc, char **argv)
{
    static const char *all[] = {"bone", "chicken", "cow", "horse-gallop", "robot-dance",
                                "samba", "vellum-cloth"};
    const char *names[16];
    int num_names = 0, repeat = 5, i, mode = 2, codec = 3;
    double target_kg = 0;
    int reorder = 0;
    char control[64];
    const char *json = NULL, *dir = STM_SHARED_DATA_DIR;
    result res[16];
    FILE *jf;
    for (i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--repeat") && i + 1 < argc)
            repeat = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--target-kg") && i + 1 < argc)
            target_kg = atof(argv[++i]);
        else if (!strcmp(argv[i], "--reorder") && i + 1 < argc)
            reorder = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--json") && i + 1 < argc)
            json = argv[++i];
        else if (!strcmp(argv[i], "--data") && i + 1 < argc)
            dir = argv[++i];
        else if (!strcmp(argv[i], "--mode") && i + 1 < argc) {
            i++;
            mode = !strcmp(argv[i], "adaptive") ? 1 : !strcmp(argv[i], "fixed") ? 0 : 2;
        } else if (!strcmp(argv[i], "--codec") && i + 1 < argc)
            codec = !strcmp(argv[++i], "paper") ? 1 : 3;
        else if (num_names < 16)
            names[num_names++] = argv[i];
    }
    if (repeat < 1)
        repeat = 1;
    if (num_names == 0)
        for (i = 0; i < 7; i++)
            names[num_names++] = all[i];
    printf("libstm %s bench_core: %s, %s; 'x block' is against the buffered frames; "
           "median of %d runs%s\n",
           stm_version_string(),
           mode == 1 ? "adaptive segmentation" : mode == 0 ? "fixed blocks of 25"
                                                           : "long blocks of up to 512",
           codec == 1 ? "paper codec (float32 PCA + zlib, omega 0.99)"
                      : (target_kg > 0 ? (snprintf(control, sizeof control,
                                                   "trajectory codec at KG %g %%", target_kg),
                                          control)
                                       : "trajectory codec at the visual default"),
           repeat, reorder ? "; reordered (--reorder 1)" : "");
    printf("%-13s %6s %4s %9s %6s %7s %7s %6s %6s %7s %9s %9s %8s %8s %8s %6s %9s %7s\n",
           "data", "V", "F", "bytes", "bpvf", "KG%", "STED", "n.mean", "n.p95", "enc s",
           "enc MB/s", "dec MB/s", "cold ms", "warm ms", "info ms", "/dec", "peak MB",
           "x block");
    for (i = 0; i < num_names; i++) {
        result *r = &res[i];
        run(dir, names[i], repeat, mode, codec, target_kg, reorder, r);
        printf("%-13s %6u %4llu %9zu %6.2f %7.3f %7.4f %6.2f %6.2f %7.2f %9.1f %9.1f %8.3f "
               "%8.4f %8.3f %6.3f %9.2f %7.2f\n",
               r->name, r->V, (unsigned long long)r->F, r->bytes, r->bpvf, r->kg, r->sted,
               r->normal_mean, r->normal_p95, r->enc_s, r->enc_mbs,
               r->dec_mbs, r->cold_ms, r->warm_ms, r->info_ms, r->info_ratio, r->peak / 1e6,
               (double)r->peak / (double)(r->block_bytes + r->conn_bytes));
        fflush(stdout);
    }
    printf("\nDecode (issue 18), the same runs: full decode on 1 and 2 decoder threads, a "
           "memcpy of its output, decode written to PC2 (1 and 2 decoder threads) against "
           "the same bytes written raw\n");
    printf("%-13s %9s %9s %9s %8s %9s %9s %7s %9s %7s\n", "data", "dec MB/s", "2 thr",
           "memcpy", "/memcpy", "PC2 ms", "raw ms", "PC2/raw", "PC2 2thr", "/raw");
    for (i = 0; i < num_names; i++) {
        const result *r = &res[i];
        printf("%-13s %9.1f %9.1f %9.1f %8.3f %9.2f %9.2f %7.2f %9.2f %7.2f\n", r->name,
               r->dec_mbs, r->dec2_mbs, r->copy_mbs, r->dec_mbs / r->copy_mbs, r->pc2_ms,
               r->raw_ms, r->pc2_ms / r->raw_ms, r->pc2t_ms, r->pc2t_ms / r->raw_ms);
    }
    if (json) {
        jf = fopen(json, "w");
        if (!jf)
            die(json, "cannot write");
        fprintf(jf, "{\n  \"library_version\": \"%s\",\n  \"repeat\": %d,\n"
                    "  \"params\": {\"mode\": %d, \"codec\": %d, \"block_frames\": 25, "
                    "\"omega\": 0.99, \"target_kg\": %g, \"reorder\": %d},\n"
                    "  \"results\": [\n",
                stm_version_string(), repeat, mode, codec, target_kg, reorder);
        for (i = 0; i < num_names; i++) {
            result *r = &res[i];
            fprintf(jf,
                    "    {\"data\": \"%s\", \"vertices\": %u, \"frames\": %llu, \"bytes\": %zu, "
                    "\"bpvf\": %.4f, \"kg_percent\": %.5f, \"sted\": %.6f, "
                    "\"normal_mean_deg\": %.4f, "
                    "\"normal_p95_deg\": %.4f, \"encode_s\": %.4f, \"encode_mb_s\": %.2f, "
                    "\"decode_mb_s\": %.2f, \"frame_cold_ms\": %.4f, \"frame_warm_ms\": %.5f, "
                    "\"info_ms\": %.4f, \"info_over_decode\": %.4f, "
                    "\"decode_2_threads_mb_s\": %.2f, \"memcpy_mb_s\": %.2f, "
                    "\"decode_to_pc2_ms\": %.3f, \"decode_to_pc2_2_threads_ms\": %.3f, "
                    "\"raw_write_ms\": %.3f, "
                    "\"encoder_peak_bytes\": %zu, \"block_bytes\": %zu, "
                    "\"connectivity_bytes\": %zu}%s\n",
                    r->name, r->V, (unsigned long long)r->F, r->bytes, r->bpvf, r->kg, r->sted,
                    r->normal_mean, r->normal_p95, r->enc_s, r->enc_mbs, r->dec_mbs, r->cold_ms, r->warm_ms, r->info_ms, r->info_ratio,
                    r->dec2_mbs, r->copy_mbs, r->pc2_ms, r->pc2t_ms, r->raw_ms, r->peak,
                    r->block_bytes, r->conn_bytes, i + 1 < num_names ? "," : "");
        }
        fprintf(jf, "  ]\n}\n");
        fclose(jf);
    }
    return 0;
}
