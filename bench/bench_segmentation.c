/*
 * bench_segmentation.c - rate, distortion and speed of libstm's adaptive
 * spatio-temporal segmentation (STM_PARAM_MODE 1) against fixed temporal blocks
 * (MODE 0, the paper's "Adapted PCA" baseline), on the shared data sets.
 *
 * Part A, the paper's Table 1 rows for Samba and Horse (w, gamma_init, gamma_max, N_g;
 * omega 0.99 as the paper states for Table 1):
 *  - adaptive: bpvf of the whole stream (connectivity included) and without the CONN
 *    chunk, KG error (%), STED (fraction; x100 for the paper's %), segments, average
 *    segment length, histogram of the segmentation cases, average groups per segment;
 *  - encode time with THREADS 1 and THREADS 2 (median of REPEAT runs), full decode
 *    time (open_memory + read_frames of everything, median of REPEAT runs);
 *  - fixed blocks of round(average adaptive segment length) frames at the same omega:
 *    bpvf and KG; then the fixed-block bpvf at equal KG: omega of MODE 0 bisected on
 *    log10(1 - omega) in [log10(1e-6), log10(0.5)] until the KG is within 1 % (relative)
 *    of the adaptive KG, at most BISECT_STEPS encodes.
 * Part B, every data set with the library's default parameters: adaptive bpvf, KG,
 *  encode time (THREADS 1, median), fixed blocks of round(avg |tau|) and of 25 frames at
 *  equal KG (bisection as above), and the ratios adaptive / fixed.
 *
 * Encode timing: encoder create .. finish, frames pushed 16 at a time into an in-memory
 * callback.  The animation is loaded once and not timed.  Run with
 * OPENBLAS_NUM_THREADS=1 (bench/run_bench_segmentation.sh does).
 *
 * Usage: bench_segmentation [--repeat N] [--json OUT.json] [--data DIR]
 *                           [--skip-table1] [--skip-datasets] [NAME ...]
 * NAME restricts part B to those data sets.
 */
#include "anim_io.h"
#include "stm.h"
#include "bench_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define BISECT_STEPS 14
#define BISECT_TOL 0.01
#define MAX_DATA 16

/* CPU time of the whole process (all threads): less sensitive to other loads than the
 * wall time; for a single-threaded encode it is close to what a quiet machine shows. */
static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static double last_encode_cpu; /* CPU seconds of the last encode() */

static void die(const char *what, const char *detail)
{
    fprintf(stderr, "bench_segmentation: %s: %s\n", what, detail);
    exit(2);
}

/* One animation, loaded once. */
typedef struct anim {
    const char *name;
    stm_aio_mesh mesh;
    uint32_t V;
    uint64_t F;
    float *xyz, *out; /* original, decoded scratch (3*V*F floats each) */
} anim;

static void anim_load(const char *dir, const char *name, anim *a)
{
    char path[4096], err[512];
    stm_aio_reader *rd;
    size_t got;
    memset(a, 0, sizeof(*a));
    a->name = name;
    snprintf(path, sizeof(path), "%s/%s/%s.obj", dir, name, name);
    if (stm_aio_read_obj(path, &a->mesh, err, sizeof(err)) != STM_AIO_OK)
        die(path, err);
    snprintf(path, sizeof(path), "%s/%s/%s.pc2", dir, name, name);
    if (stm_aio_reader_open(&rd, path, STM_AIO_FORMAT_PC2, err, sizeof(err)) != STM_AIO_OK)
        die(path, err);
    a->V = stm_aio_reader_num_vertices(rd);
    a->F = stm_aio_reader_num_frames(rd);
    a->xyz = (float *)malloc(3 * (size_t)a->V * a->F * sizeof(float));
    a->out = (float *)malloc(3 * (size_t)a->V * a->F * sizeof(float));
    if (!a->xyz || !a->out)
        die(name, "out of memory");
    if (stm_aio_reader_read(rd, a->xyz, a->F, &got, err, sizeof(err)) != STM_AIO_OK)
        die(path, err);
    if (got != a->F)
        die(path, "short read");
    stm_aio_reader_close(rd);
}

static void anim_free(anim *a)
{
    free(a->xyz);
    free(a->out);
    stm_aio_mesh_free(&a->mesh);
}

/* Encoder settings; a negative value leaves the library's default. */
typedef struct settings {
    int mode, block, w, gamma_init, gamma_max, groups, threads;
    double omega;
} settings;

static settings defaults(void)
{
    settings s = {-1, -1, -1, -1, -1, -1, 1, -1.0};
    return s;
}

static void set(stm_encoder *enc, stm_param p, double v, const char *name)
{
    if (v < 0)
        return;
    if (stm_encoder_set_param(enc, p, v) != STM_OK)
        die(name, stm_encoder_error_detail(enc));
}

/* Encode the whole animation into m (reset first); returns the wall time. */
static double encode(const anim *a, const settings *s, membuf *m)
{
    stm_encoder *enc;
    size_t ff = 3 * (size_t)a->V;
    uint64_t f;
    double t0, c0;
    m->size = 0;
    c0 = cpu_now();
    t0 = now();
    if (stm_encoder_create(&enc, NULL) != STM_OK)
        die(a->name, "encoder create");
    set(enc, STM_PARAM_MODE, s->mode, a->name);
    set(enc, STM_PARAM_BLOCK_FRAMES, s->block, a->name);
    set(enc, STM_PARAM_W, s->w, a->name);
    set(enc, STM_PARAM_GAMMA_INIT, s->gamma_init, a->name);
    set(enc, STM_PARAM_GAMMA_MAX, s->gamma_max, a->name);
    set(enc, STM_PARAM_GROUPS, s->groups, a->name);
    set(enc, STM_PARAM_OMEGA, s->omega, a->name);
    set(enc, STM_PARAM_THREADS, s->threads, a->name);
    if (stm_encoder_set_mesh(enc, a->V, a->mesh.num_cells, a->mesh.cell_types,
                             a->mesh.cell_offsets, a->mesh.connectivity) != STM_OK ||
        stm_encoder_open_callback(enc, membuf_write, m) != STM_OK)
        die(a->name, stm_encoder_error_detail(enc));
    for (f = 0; f < a->F; f += 16) {
        size_t n = a->F - f < 16 ? (size_t)(a->F - f) : 16;
        if (stm_encoder_push_frames(enc, a->xyz + f * ff, n, NULL) != STM_OK)
            die(a->name, stm_encoder_error_detail(enc));
    }
    if (stm_encoder_finish(enc) != STM_OK)
        die(a->name, stm_encoder_error_detail(enc));
    stm_encoder_free(enc);
    t0 = now() - t0;
    last_encode_cpu = cpu_now() - c0;
    return t0;
}

/* What one encoded stream gives. */
typedef struct stream_stats {
    size_t bytes;
    uint64_t conn_bytes;
    double bpvf, bpvf_noconn, kg;
    uint32_t num_segments;
    double avg_len, avg_groups;
    uint32_t cases[5]; /* 0 fixed, 1..4 cases I..IV */
    double decode_s;   /* one decode (open + read all) */
} stream_stats;

/* Decode m fully into a->out (timed: open_memory + read_frames) and gather stats. */
static void analyse(anim *a, const membuf *m, stream_stats *st)
{
    stm_decoder *dec;
    double t0;
    uint32_t s;
    uint64_t groups = 0;
    memset(st, 0, sizeof(*st));
    t0 = now();
    if (stm_decoder_create(&dec, NULL) != STM_OK ||
        stm_decoder_open_memory(dec, m->data, m->size) != STM_OK)
        die(a->name, "decoder open");
    if (stm_decoder_read_frames(dec, 0, a->F, a->out) != STM_OK)
        die(a->name, stm_decoder_error_detail(dec));
    st->decode_s = now() - t0;
    st->bytes = m->size;
    st->conn_bytes = stm_decoder_connectivity_bytes(dec);
    st->bpvf = stm_metric_bpvf(m->size, a->V, a->F);
    st->bpvf_noconn = stm_metric_bpvf(m->size - st->conn_bytes, a->V, a->F);
    st->num_segments = stm_decoder_num_segments(dec);
    for (s = 0; s < st->num_segments; s++) {
        uint32_t c = 0, g = 0;
        if (stm_decoder_segment_info(dec, s, NULL, NULL, NULL, &c, NULL, &g) != STM_OK)
            die(a->name, stm_decoder_error_detail(dec));
        if (c < 5)
            st->cases[c]++;
        groups += g;
    }
    st->avg_len = st->num_segments ? (double)a->F / st->num_segments : 0;
    st->avg_groups = st->num_segments ? (double)groups / st->num_segments : 0;
    stm_decoder_free(dec);
    if (stm_metric_kg_error(a->V, a->F, a->xyz, a->out, &st->kg) != STM_OK)
        die(a->name, "kg");
}

static double decode_median(anim *a, const membuf *m, int repeat)
{
    double *t = (double *)calloc((size_t)repeat, sizeof(double)), r;
    int i;
    for (i = 0; i < repeat; i++) {
        stm_decoder *dec;
        double t0 = now();
        if (stm_decoder_create(&dec, NULL) != STM_OK ||
            stm_decoder_open_memory(dec, m->data, m->size) != STM_OK ||
            stm_decoder_read_frames(dec, 0, a->F, a->out) != STM_OK)
            die(a->name, "decode");
        t[i] = now() - t0;
        stm_decoder_free(dec);
    }
    r = median(t, repeat);
    free(t);
    return r;
}

/* Median wall time of `repeat` encodes; *cpu gets the median CPU time. */
static double encode_median(const anim *a, const settings *s, membuf *m, int repeat,
                            double *cpu)
{
    double *t = (double *)calloc((size_t)repeat, sizeof(double)), r;
    double *c = (double *)calloc((size_t)repeat, sizeof(double));
    int i;
    for (i = 0; i < repeat; i++) {
        t[i] = encode(a, s, m);
        c[i] = last_encode_cpu;
    }
    r = median(t, repeat);
    *cpu = median(c, repeat);
    free(t);
    free(c);
    return r;
}

/* Fixed blocks at equal KG: bisection on x = log10(1 - omega). */
typedef struct trace_pt {
    double omega, kg, bpvf;
} trace_pt;

typedef struct equal_kg {
    int block;
    double target_kg;
    int converged, steps, have_below, have_above;
    double omega, kg, bpvf, bpvf_noconn; /* the closest point found */
    trace_pt below, above;               /* tightest bracket: KG < target, KG >= target */
    double bpvf_equal;                   /* the figure used at equal KG, see method */
    const char *method;                  /* "converged": the closest point, within the
                                            tolerance; "interpolated": bpvf linear in KG
                                            between the bracket (KG is a step function
                                            of omega); "nearest": no bracket */
    trace_pt trace[BISECT_STEPS];
} equal_kg;

static void fixed_at_kg(anim *a, int block, double target, membuf *m, equal_kg *r)
{
    double lo = log10(1e-6), hi = log10(0.5);
    double best_err = 1e300;
    int i;
    memset(r, 0, sizeof(*r));
    r->block = block;
    r->target_kg = target;
    for (i = 0; i < BISECT_STEPS; i++) {
        settings s = defaults();
        stream_stats st;
        double x = 0.5 * (lo + hi), err;
        s.mode = 0;
        s.block = block;
        s.omega = 1.0 - pow(10.0, x);
        encode(a, &s, m);
        analyse(a, m, &st);
        r->trace[i].omega = s.omega;
        r->trace[i].kg = st.kg;
        r->trace[i].bpvf = st.bpvf;
        r->steps = i + 1;
        err = fabs(st.kg - target) / target;
        if (err < best_err) {
            best_err = err;
            r->omega = s.omega;
            r->kg = st.kg;
            r->bpvf = st.bpvf;
            r->bpvf_noconn = st.bpvf_noconn;
        }
        if (st.kg < target) { /* too accurate: lower omega, larger 1-omega */
            lo = x;
            r->below = r->trace[i];
            r->have_below = 1;
        } else {
            hi = x;
            r->above = r->trace[i];
            r->have_above = 1;
        }
        if (err <= BISECT_TOL) {
            r->converged = 1;
            break;
        }
        /* The bracket has shrunk onto one step of KG(omega): a component of some block
         * appears or disappears there; no omega in between gives another KG. */
        if (r->have_below && r->have_above && hi - lo < 1e-3)
            break;
    }
    if (r->converged) {
        r->bpvf_equal = r->bpvf;
        r->method = "converged";
    } else if (r->have_below && r->have_above && r->above.kg > r->below.kg) {
        r->bpvf_equal = r->below.bpvf + (r->above.bpvf - r->below.bpvf) *
                                            (target - r->below.kg) /
                                            (r->above.kg - r->below.kg);
        r->method = "interpolated";
    } else {
        r->bpvf_equal = r->bpvf;
        r->method = "nearest";
    }
}

static void json_pt(FILE *f, const trace_pt *p)
{
    fprintf(f, "{\"omega\": %.9f, \"kg_percent\": %.5f, \"bpvf\": %.5f}", p->omega, p->kg,
            p->bpvf);
}

static void json_equal_kg(FILE *f, const equal_kg *r)
{
    int i;
    fprintf(f,
            "{\"block_frames\": %d, \"target_kg_percent\": %.5f, \"converged\": %s, "
            "\"method\": \"%s\", \"bpvf_at_equal_kg\": %.5f, \"steps\": %d, "
            "\"nearest\": {\"omega\": %.9f, \"kg_percent\": %.5f, \"bpvf\": %.5f, "
            "\"bpvf_no_connectivity\": %.5f}, \"bracket_below\": ",
            r->block, r->target_kg, r->converged ? "true" : "false", r->method, r->bpvf_equal,
            r->steps, r->omega, r->kg, r->bpvf, r->bpvf_noconn);
    if (r->have_below)
        json_pt(f, &r->below);
    else
        fprintf(f, "null");
    fprintf(f, ", \"bracket_above\": ");
    if (r->have_above)
        json_pt(f, &r->above);
    else
        fprintf(f, "null");
    fprintf(f, ", \"trace\": [");
    for (i = 0; i < r->steps; i++) {
        if (i)
            fprintf(f, ", ");
        json_pt(f, &r->trace[i]);
    }
    fprintf(f, "]}");
}

static void json_stats(FILE *f, const stream_stats *st)
{
    fprintf(f,
            "\"bytes\": %zu, \"connectivity_bytes\": %llu, \"bpvf\": %.5f, "
            "\"bpvf_no_connectivity\": %.5f, \"kg_percent\": %.5f, \"segments\": %u, "
            "\"avg_segment_frames\": %.4f, \"avg_groups\": %.4f, "
            "\"cases\": {\"fixed\": %u, \"I\": %u, \"II\": %u, \"III\": %u, \"IV\": %u}",
            st->bytes, (unsigned long long)st->conn_bytes, st->bpvf, st->bpvf_noconn, st->kg,
            st->num_segments, st->avg_len, st->avg_groups, st->cases[0], st->cases[1],
            st->cases[2], st->cases[3], st->cases[4]);
}

/* ---------------------------------------------------------------------------------
 * Part A: Table 1 rows
 * ------------------------------------------------------------------------------ */
typedef struct t1row {
    const char *data;
    int w, gamma_init, gamma_max, groups;
} t1row;

static const t1row table1[] = {
    {"horse-gallop", 3, 9, 20, 4},  {"horse-gallop", 3, 12, 20, 4},
    {"horse-gallop", 3, 12, 30, 4}, {"horse-gallop", 3, 12, 20, 8},
    {"samba", 5, 15, 50, 4},        {"samba", 5, 20, 50, 4},
    {"samba", 5, 20, 100, 4},       {"samba", 5, 20, 50, 8},
};
#define NUM_T1 (sizeof(table1) / sizeof(table1[0]))
#define T1_OMEGA 0.99

typedef struct t1res {
    stream_stats ad;
    double sted, sted_s, sted_t;
    double enc_s, enc_p, dec, enc_s_cpu, enc_p_cpu;
    int block;
    stream_stats fx;
    equal_kg eq;
} t1res;

static void run_table1(const char *dir, int repeat, int threads_par, t1res *res)
{
    anim a;
    const char *loaded = NULL;
    membuf m = {NULL, 0, 0};
    size_t i;
    memset(&a, 0, sizeof(a));
    printf("Part A: Table 1 rows, omega %.2f, median of %d runs; encode s = THREADS 1, "
           "sp = THREADS %d\n",
           T1_OMEGA, repeat, threads_par);
    printf("%-13s %2s %3s %3s %2s | %6s %6s %6s %7s %4s %6s %7s %7s %6s | %4s %6s %6s | "
           "%6s %6s %2s %6s\n",
           "data", "w", "gi", "gm", "Ng", "bpvf", "nocon", "KG%", "STED%", "seg", "|tau|",
           "s", "sp", "sd", "blk", "bpvf", "KG%", "eqKGb", "ratio", "ok", "omega");
    for (i = 0; i < NUM_T1; i++) {
        const t1row *row = &table1[i];
        t1res *r = &res[i];
        settings s = defaults();
        if (!loaded || strcmp(loaded, row->data)) {
            if (loaded)
                anim_free(&a);
            anim_load(dir, row->data, &a);
            loaded = row->data;
        }
        s.mode = 1;
        s.w = row->w;
        s.gamma_init = row->gamma_init;
        s.gamma_max = row->gamma_max;
        s.groups = row->groups;
        s.omega = T1_OMEGA;
        s.threads = threads_par;
        r->enc_p = encode_median(&a, &s, &m, repeat, &r->enc_p_cpu);
        s.threads = 1;
        r->enc_s = encode_median(&a, &s, &m, repeat, &r->enc_s_cpu);
        r->dec = decode_median(&a, &m, repeat);
        analyse(&a, &m, &r->ad);
        if (stm_metric_sted(a.V, a.F, a.xyz, a.out, a.mesh.num_cells, a.mesh.cell_types,
                            a.mesh.cell_offsets, a.mesh.connectivity, NULL, &r->sted,
                            &r->sted_s, &r->sted_t) != STM_OK)
            die(a.name, "sted");
        r->block = (int)floor(r->ad.avg_len + 0.5);
        if (r->block < 1)
            r->block = 1;
        s = defaults();
        s.mode = 0;
        s.block = r->block;
        s.omega = T1_OMEGA;
        encode(&a, &s, &m);
        analyse(&a, &m, &r->fx);
        fixed_at_kg(&a, r->block, r->ad.kg, &m, &r->eq);
        printf("%-13s %2d %3d %3d %2d | %6.2f %6.2f %6.2f %7.3f %4u %6.2f %7.3f %7.3f %6.3f | "
               "%4d %6.2f %6.2f | %6.2f %6.3f %2c %.6f\n",
               row->data, row->w, row->gamma_init, row->gamma_max, row->groups, r->ad.bpvf,
               r->ad.bpvf_noconn, r->ad.kg, 100 * r->sted, r->ad.num_segments, r->ad.avg_len,
               r->enc_s, r->enc_p, r->dec, r->block, r->fx.bpvf, r->fx.kg, r->eq.bpvf_equal,
               r->ad.bpvf / r->eq.bpvf_equal, r->eq.method[0], r->eq.omega);
        fflush(stdout);
    }
    if (loaded)
        anim_free(&a);
    free(m.data);
}

/* ---------------------------------------------------------------------------------
 * Part B: every data set, default parameters
 * ------------------------------------------------------------------------------ */
typedef struct dsres {
    const char *name;
    uint32_t V;
    uint64_t F;
    stream_stats ad;
    double enc_s, enc_s_cpu;
    int block;
    stream_stats fx_avg, fx_25; /* at the default omega */
    equal_kg eq_avg, eq_25;
} dsres;

static void run_datasets(const char *dir, const char **names, int num, int repeat,
                         dsres *res)
{
    membuf m = {NULL, 0, 0};
    int i;
    printf("\nPart B: every data set, default parameters; encode = THREADS 1, median of %d\n",
           repeat);
    printf("%-13s %5s %4s | %6s %6s %4s %6s %7s | %4s %7s %6s %2s | %7s %6s %2s\n", "data",
           "V", "F", "bpvf", "KG%", "seg", "|tau|", "enc s", "blk", "fixbpvf", "ratio", "ok",
           "fix25", "ratio", "ok");
    for (i = 0; i < num; i++) {
        anim a;
        dsres *r = &res[i];
        settings s = defaults();
        anim_load(dir, names[i], &a);
        r->name = names[i];
        r->V = a.V;
        r->F = a.F;
        s.mode = 1;
        r->enc_s = encode_median(&a, &s, &m, repeat, &r->enc_s_cpu);
        analyse(&a, &m, &r->ad);
        r->block = (int)floor(r->ad.avg_len + 0.5);
        if (r->block < 1)
            r->block = 1;
        s = defaults();
        s.mode = 0;
        s.block = r->block;
        encode(&a, &s, &m);
        analyse(&a, &m, &r->fx_avg);
        s.block = 25;
        encode(&a, &s, &m);
        analyse(&a, &m, &r->fx_25);
        fixed_at_kg(&a, r->block, r->ad.kg, &m, &r->eq_avg);
        fixed_at_kg(&a, 25, r->ad.kg, &m, &r->eq_25);
        printf("%-13s %5u %4llu | %6.2f %6.2f %4u %6.2f %7.3f | %4d %7.2f %6.3f %2c | %7.2f "
               "%6.3f %2c\n",
               r->name, r->V, (unsigned long long)r->F, r->ad.bpvf, r->ad.kg,
               r->ad.num_segments, r->ad.avg_len, r->enc_s, r->block, r->eq_avg.bpvf_equal,
               r->ad.bpvf / r->eq_avg.bpvf_equal, r->eq_avg.method[0], r->eq_25.bpvf_equal,
               r->ad.bpvf / r->eq_25.bpvf_equal, r->eq_25.method[0]);
        fflush(stdout);
        anim_free(&a);
    }
    free(m.data);
}

static void cpu_model(char *buf, size_t size)
{
    FILE *f = fopen("/proc/cpuinfo", "r");
    char line[1024];
    snprintf(buf, size, "unknown");
    if (!f)
        return;
    while (fgets(line, sizeof(line), f)) {
        if (!strncmp(line, "model name", 10)) {
            char *p = strchr(line, ':'), *e;
            if (!p)
                break;
            p++;
            while (*p == ' ' || *p == '\t')
                p++;
            e = p + strlen(p);
            while (e > p && (e[-1] == '\n' || e[-1] == ' '))
                *--e = 0;
            snprintf(buf, size, "%s", p);
            break;
        }
    }
    fclose(f);
}

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"' || *s == '\\')
            fputc('\\', f);
        if ((unsigned char)*s >= 0x20)
            fputc(*s, f);
    }
    fputc('"', f);
}

int main(int argc, char **argv)
{
    static const char *all[] = {"bone", "chicken", "cow", "horse-gallop", "robot-dance",
                                "samba", "vellum-cloth"};
    const char *names[MAX_DATA];
    int num_names = 0, repeat = 5, i, do_t1 = 1, do_ds = 1, threads_par = 2;
    const char *json = NULL, *dir = STM_SHARED_DATA_DIR, *blas;
    static t1res t1[NUM_T1];
    static dsres ds[MAX_DATA];
    double t_start = now();
    char cpu[256], date[64];
    time_t tt = time(NULL);
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    FILE *jf;
    double dflt[4];

    for (i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--repeat") && i + 1 < argc)
            repeat = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--json") && i + 1 < argc)
            json = argv[++i];
        else if (!strcmp(argv[i], "--data") && i + 1 < argc)
            dir = argv[++i];
        else if (!strcmp(argv[i], "--threads") && i + 1 < argc)
            threads_par = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--skip-table1"))
            do_t1 = 0;
        else if (!strcmp(argv[i], "--skip-datasets"))
            do_ds = 0;
        else if (num_names < MAX_DATA)
            names[num_names++] = argv[i];
    }
    if (repeat < 1)
        repeat = 1;
    if (threads_par < 1)
        threads_par = 1;
    if (num_names == 0)
        for (i = 0; i < 7; i++)
            names[num_names++] = all[i];
    cpu_model(cpu, sizeof(cpu));
    strftime(date, sizeof(date), "%Y-%m-%dT%H:%M:%SZ", gmtime(&tt));
    blas = getenv("OPENBLAS_NUM_THREADS");
    stm_param_bounds(STM_PARAM_W, NULL, NULL, &dflt[0]);
    stm_param_bounds(STM_PARAM_GAMMA_INIT, NULL, NULL, &dflt[1]);
    stm_param_bounds(STM_PARAM_GAMMA_MAX, NULL, NULL, &dflt[2]);
    stm_param_bounds(STM_PARAM_GROUPS, NULL, NULL, &dflt[3]);
    printf("libstm %s bench_segmentation; %s, %ld CPUs; OPENBLAS_NUM_THREADS=%s\n",
           stm_version_string(), cpu, ncpu, blas ? blas : "(unset)");

    if (do_t1)
        run_table1(dir, repeat, threads_par, t1);
    if (do_ds)
        run_datasets(dir, names, num_names, repeat, ds);
    printf("\ntotal %.1f s\n", now() - t_start);

    if (!json)
        return 0;
    jf = fopen(json, "w");
    if (!jf)
        die(json, "cannot write");
    fprintf(jf, "{\n  \"library_version\": \"%s\",\n  \"date\": \"%s\",\n", stm_version_string(),
            date);
    fprintf(jf, "  \"machine\": {\"nproc\": %ld, \"cpu_model\": ", ncpu);
    json_string(jf, cpu);
    fprintf(jf, ", \"openblas_num_threads\": ");
    json_string(jf, blas ? blas : "");
    fprintf(jf, "},\n");
    fprintf(jf,
            "  \"repeat\": %d,\n  \"parallel_threads\": %d,\n  \"bisection\": {\"variable\": "
            "\"log10(1-omega)\", \"one_minus_omega_range\": [1e-6, 0.5], \"max_steps\": %d, "
            "\"relative_kg_tolerance\": %.3f},\n",
            repeat, threads_par, BISECT_STEPS, BISECT_TOL);
    fprintf(jf,
            "  \"defaults\": {\"w\": %g, \"gamma_init\": %g, \"gamma_max\": %g, \"groups\": %g},\n",
            dflt[0], dflt[1], dflt[2], dflt[3]);
    fprintf(jf, "  \"total_seconds\": %.2f,\n", now() - t_start);
    fprintf(jf, "  \"table1\": [");
    if (do_t1)
        for (i = 0; i < (int)NUM_T1; i++) {
            const t1row *row = &table1[i];
            const t1res *r = &t1[i];
            fprintf(jf,
                    "%s\n    {\"data\": \"%s\", \"w\": %d, \"gamma_init\": %d, \"gamma_max\": "
                    "%d, \"groups\": %d, \"omega\": %.4f,\n     \"adaptive\": {",
                    i ? "," : "", row->data, row->w, row->gamma_init, row->gamma_max,
                    row->groups, T1_OMEGA);
            json_stats(jf, &r->ad);
            fprintf(jf,
                    ", \"sted\": %.6f, \"sted_percent\": %.5f, \"sted_s\": %.6f, "
                    "\"sted_t\": %.6f, \"encode_s\": %.5f, \"encode_parallel_s\": %.5f, "
                    "\"decode_s\": %.5f, \"encode_cpu_s\": %.5f, \"encode_parallel_cpu_s\": %.5f},\n"
                    "     \"fixed_same_omega\": {\"block_frames\": %d, ",
                    r->sted, 100 * r->sted, r->sted_s, r->sted_t, r->enc_s, r->enc_p, r->dec,
                    r->enc_s_cpu, r->enc_p_cpu, r->block);
            json_stats(jf, &r->fx);
            fprintf(jf, "},\n     \"fixed_equal_kg\": ");
            json_equal_kg(jf, &r->eq);
            fprintf(jf, ",\n     \"ratio_adaptive_over_fixed_equal_kg\": %.5f}",
                    r->ad.bpvf / r->eq.bpvf_equal);
        }
    fprintf(jf, "\n  ],\n  \"datasets\": [");
    if (do_ds)
        for (i = 0; i < num_names; i++) {
            const dsres *r = &ds[i];
            fprintf(jf,
                    "%s\n    {\"data\": \"%s\", \"vertices\": %u, \"frames\": %llu,\n"
                    "     \"adaptive\": {",
                    i ? "," : "", r->name, r->V, (unsigned long long)r->F);
            json_stats(jf, &r->ad);
            fprintf(jf, ", \"encode_s\": %.5f, \"encode_cpu_s\": %.5f},\n"
                        "     \"fixed_avg_same_omega\": {\"block_frames\": %d, ",
                    r->enc_s, r->enc_s_cpu, r->block);
            json_stats(jf, &r->fx_avg);
            fprintf(jf, "},\n     \"fixed_25_same_omega\": {\"block_frames\": 25, ");
            json_stats(jf, &r->fx_25);
            fprintf(jf, "},\n     \"fixed_avg_equal_kg\": ");
            json_equal_kg(jf, &r->eq_avg);
            fprintf(jf, ",\n     \"fixed_25_equal_kg\": ");
            json_equal_kg(jf, &r->eq_25);
            fprintf(jf,
                    ",\n     \"ratio_adaptive_over_fixed_avg_equal_kg\": %.5f, "
                    "\"ratio_adaptive_over_fixed_25_equal_kg\": %.5f}",
                    r->ad.bpvf / r->eq_avg.bpvf_equal, r->ad.bpvf / r->eq_25.bpvf_equal);
        }
    fprintf(jf, "\n  ]\n}\n");
    fclose(jf);
    return 0;
}
