/*
 * stm_cli.c - the `stm` command-line tool: encode, decode, info, compare.
 *
 * Exit status: 0 success, 1 usage error (bad command line, parameter out of range),
 * 2 data or I/O error (missing or malformed input, corrupt .stm, write failure).
 * Errors are one line on stderr starting with "stm: error: ".  Outputs are never left
 * half-written: the encoder writes OUT.stm.partial and renames it on success (and
 * removes it when freed unfinished); the writers of anim_io do the same.
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#ifndef _FILE_OFFSET_BITS
#define _FILE_OFFSET_BITS 64
#endif

#include "anim_io.h"
#include "stm.h"

#include <ctype.h>
#include <dlfcn.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

enum { EXIT_USAGE = 1, EXIT_DATA = 2 };

/* Frames handed to the encoder (and decoded) per batch, and the memory cap of a batch. */
#define BATCH_FRAMES 16
#define BATCH_BYTES ((size_t)64 << 20)

#if defined(__GNUC__)
#define CLI_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define CLI_PRINTF(a, b)
#endif

/* ---------------------------------------------------------------------------------
 * Messages
 * ------------------------------------------------------------------------------ */

static int report(int code, const char *fmt, ...) CLI_PRINTF(2, 3);
static void warn(const char *fmt, ...) CLI_PRINTF(1, 2);

/* Print "stm: error: ..." and return `code`. */
static int report(int code, const char *fmt, ...)
{
    va_list ap;
    fflush(stdout);
    fputs("stm: error: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    return code;
}

static void warn(const char *fmt, ...)
{
    va_list ap;
    fflush(stdout);
    fputs("stm: warning: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

/* The library's detail message if it has one, else the status string. */
static const char *detail_or_status(const char *detail, stm_status st)
{
    return detail && *detail ? detail : stm_status_string(st);
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}


static int is_directory(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0 && S_ISDIR(sb.st_mode);
}

/* Shortest %g form of x that reads back as the same double. */
static void format_double(char *buf, size_t size, double x)
{
    int prec;
    if (x == floor(x) && fabs(x) < 1e15) {
        snprintf(buf, size, "%.0f", x);
        return;
    }
    for (prec = 1; prec <= 17; ++prec) {
        snprintf(buf, size, "%.*g", prec, x);
        if (strtod(buf, NULL) == x)
            return;
    }
}

/* ---------------------------------------------------------------------------------
 * Command-line parsing: options anywhere, "--name value" or "--name=value",
 * "-o value", and "--" ending the options.
 * ------------------------------------------------------------------------------ */

typedef struct args {
    int argc;
    char **argv;
    int i;
    int options_done;
    const char *command;
    /* current item */
    const char *name;   /* option name ("--omega", "-o") or NULL for a positional */
    const char *inline_value;
    const char *positional;
} args;

/* Advance; returns 0 at the end. */
static int args_next(args *a)
{
    const char *s;
    a->name = a->inline_value = a->positional = NULL;
    if (a->i >= a->argc)
        return 0;
    s = a->argv[a->i++];
    if (!a->options_done && strcmp(s, "--") == 0) {
        a->options_done = 1;
        return args_next(a);
    }
    if (!a->options_done && s[0] == '-' && s[1] != '\0') {
        static char namebuf[64];
        const char *eq = strchr(s, '=');
        if (s[1] == '-' && eq && (size_t)(eq - s) < sizeof namebuf) {
            memcpy(namebuf, s, (size_t)(eq - s));
            namebuf[eq - s] = '\0';
            a->name = namebuf;
            a->inline_value = eq + 1;
        } else {
            a->name = s;
        }
        return 1;
    }
    a->positional = s;
    return 1;
}

/* Value of the current option: inline or the next argument.  NULL (after printing a
 * usage error) if missing. */
static const char *args_value(args *a)
{
    if (a->inline_value)
        return a->inline_value;
    if (a->i < a->argc)
        return a->argv[a->i++];
    report(EXIT_USAGE, "%s: option %s needs a value (see 'stm %s --help')", a->command,
           a->name, a->command);
    return NULL;
}

static int args_is(const args *a, const char *long_name, const char *short_name)
{
    if (!a->name)
        return 0;
    return strcmp(a->name, long_name) == 0 ||
           (short_name && strcmp(a->name, short_name) == 0);
}

static int unknown_option(const args *a)
{
    return report(EXIT_USAGE, "%s: unknown option %s (see 'stm %s --help')", a->command,
                  a->name, a->command);
}

static int reject_inline_value(const args *a)
{
    if (a->inline_value)
        return report(EXIT_USAGE, "%s: option %s takes no value", a->command, a->name);
    return 0;
}

static int parse_number(const char *s, double *out)
{
    char *end;
    double d;
    if (!s || !*s || isspace((unsigned char)*s))
        return 0;
    d = strtod(s, &end);
    if (end == s || *end != '\0' || !isfinite(d))
        return 0;
    *out = d;
    return 1;
}

static int parse_u64(const char *s, uint64_t *out)
{
    uint64_t v = 0;
    if (!s || !*s)
        return 0;
    for (; *s; ++s) {
        if (!isdigit((unsigned char)*s))
            return 0;
        if (v > (UINT64_MAX - 9) / 10)
            return 0;
        v = v * 10 + (uint64_t)(*s - '0');
    }
    *out = v;
    return 1;
}

/* ---------------------------------------------------------------------------------
 * Help
 * ------------------------------------------------------------------------------ */

/* Encoder parameter flags, named after the paper's symbols. */
typedef struct param_flag {
    const char *flag;
    stm_param param;
    const char *metavar;
    const char *help;
} param_flag;

static const param_flag param_flags[] = {
    {"--w", STM_PARAM_W, "N", "w, smoothing window of the initial temporal cut (4.1)"},
    {"--gamma-init", STM_PARAM_GAMMA_INIT, "N", "gamma_init, range of the initial cut (4.1)"},
    {"--gamma-max", STM_PARAM_GAMMA_MAX, "N", "gamma_max, longest temporal segment (4.3)"},
    {"--groups", STM_PARAM_GROUPS, "N", "N_g, maximal number of vertex groups (4.2.2)"},
    {"--omega", STM_PARAM_OMEGA, "X", "omega, information persistence rate (4.3-4.4)"},
    {"--rho", STM_PARAM_RHO, "X", "rho, fraction of edges labelled rigid (4.2.1)"},
    {"--eta", STM_PARAM_ETA, "N", "eta, rings of overlap per vertex group (4.4)"},
    {"--lambda", STM_PARAM_LAMBDA, "X", "lambda, kernel parameter of Eq. 3 (0 = auto)"},
    {"--target-kg", STM_PARAM_TARGET_KG, "X", "codec libstm: target KG error, percent"},
    {"--target-sted", STM_PARAM_TARGET_STED, "X", "codec libstm: target STED (a fraction)"},
    {"--step", STM_PARAM_STEP, "D", "codec libstm: fixed quantization step (0 = rate control)"},
    {"--max-error", STM_PARAM_MAX_ERROR, "E", "codec libstm: bound on every coordinate's error"},
    {"--long-block", STM_PARAM_LONG_BLOCK_FRAMES, "N", "frames per block in long mode"},
    {"--buffer-mb", STM_PARAM_BUFFER_MB, "N", "memory budget of the long-block buffer, MiB"},
    {"--quant-bits", STM_PARAM_QUANT_BITS, "N", "0 = float32 payload; 8..24 = quantized"},
    {"--block", STM_PARAM_BLOCK_FRAMES, "N", "frames per block in fixed mode"},
    {"--threads", STM_PARAM_THREADS, "N", "worker threads of the encoder"},
    {"--zlib-level", STM_PARAM_ZLIB_LEVEL, "N", "zlib level of the payload (Eq. 6)"},
};
#define NUM_PARAM_FLAGS (sizeof param_flags / sizeof param_flags[0])

static void print_main_help(FILE *out)
{
    fprintf(out,
            "usage: stm COMMAND [ARGS]\n"
            "\n"
            "Compress deforming mesh animations into .stm files (libstm %s).\n"
            "\n"
            "commands:\n"
            "  encode   compress a PC2/MDD point cache or a sequence of OBJ frames\n"
            "  decode   decompress a .stm file to PC2 or OBJ frames\n"
            "  info     describe a .stm file (header, segments, sizes)\n"
            "  compare  measure the error between two animations (KG, STED, max error)\n"
            "  help     show this help, or 'stm help COMMAND'\n"
            "\n"
            "options: --version, --help\n"
            "Exit status: 0 success, 1 usage error, 2 data or I/O error.\n",
            stm_version_string());
}

static void print_encode_help(FILE *out)
{
    size_t k;
    fprintf(out,
            "usage: stm encode --mesh REST.obj IN.pc2 -o OUT.stm [options]\n"
            "       stm encode --mesh REST.obj IN.mdd -o OUT.stm [options]\n"
            "       stm encode FRAMES_DIR/ -o OUT.stm [options]\n"
            "       stm encode 'frames/*.obj' -o OUT.stm [options]\n"
            "\n"
            "The rest mesh (--mesh) gives the faces of a PC2/MDD cache, whose vertex order\n"
            "it must share.  OBJ frames (all *.obj of a directory, or a glob pattern, in\n"
            "natural order) carry their own faces, which must be the same in every frame.\n"
            "PC2 frame times are start + i * rate, MDD times come from the file.\n"
            "\n"
            "options:\n"
            "  -o, --output OUT.stm   output file (written as OUT.stm.partial until done)\n"
            "  --mesh REST.obj        faces of a PC2/MDD input\n"
            "  --codec libstm|paper|quantized\n"
            "                         payload: libstm (the default: trajectory PCA, tied\n"
            "                         quantization, spatial prediction, range coding;\n"
            "                         docs/codec.md), paper (float32 PCA + zlib, Section\n"
            "                         4.4) or quantized (the same, --quant-bits, default 16)\n"
            "  --mode long|adaptive|fixed\n"
            "                         segmentation: long blocks (the default, best for the\n"
            "                         libstm codec), adaptive (Sections 4.1-4.5) or fixed\n"
            "                         blocks of --block frames (Section 5.3.1); the paper's\n"
            "                         pipeline is --codec paper --mode adaptive\n"
            "  --max-error-rel X      codec libstm: --max-error as a fraction of the bounding-\n"
            "                         box diagonal of the whole input (read once first)\n");
    for (k = 0; k < NUM_PARAM_FLAGS; ++k) {
        double lo, hi, def;
        char flag[40], d[32], l[32], h[32];
        snprintf(flag, sizeof flag, "%s %s", param_flags[k].flag, param_flags[k].metavar);
        if (stm_param_bounds(param_flags[k].param, &lo, &hi, &def) == STM_OK) {
            format_double(d, sizeof d, def);
            format_double(l, sizeof l, lo);
            format_double(h, sizeof h, hi);
            fprintf(out, "  %-22s %s\n  %-22s default %s, range %s..%s\n", flag,
                    param_flags[k].help, "", d, l, h);
        } else {
            fprintf(out, "  %-22s %s\n", flag, param_flags[k].help);
        }
    }
    fprintf(out, "  --quiet                no progress line\n");
}

static void print_decode_help(FILE *out)
{
    fprintf(out,
            "usage: stm decode IN.stm -o OUT.pc2 [--frame T]\n"
            "       stm decode IN.stm -o OUT_DIR/ [--frame T]\n"
            "       stm decode IN.stm -o OUT.obj --frame T\n"
            "\n"
            "Writes a PC2 point cache (path ending in .pc2), a directory of OBJ frames\n"
            "frame_00000.obj, ... (a path ending in '/', an existing directory, or a path\n"
            "without extension; the directory must not exist or be empty), or with\n"
            "--frame one OBJ file.  A truncated .stm gives a warning and its complete\n"
            "frames.\n"
            "\n"
            "options:\n"
            "  -o, --output PATH   output\n"
            "  --frame T           decode only frame T (counted from 0)\n"
            "  --quiet             no progress line\n");
}

static void print_info_help(FILE *out)
{
    fprintf(out,
            "usage: stm info IN.stm [--json]\n"
            "\n"
            "Prints the header (vertices, cells, frames, format version, recorded\n"
            "parameters), every segment (frames, case, codec, groups, bytes), the total\n"
            "size and the bits per vertex per frame.  --json prints one JSON object\n"
            "(keys documented in tools/README.md).\n");
}

static void print_compare_help(FILE *out)
{
    fprintf(out,
            "usage: stm compare A B [--mesh REST.obj] [--json]\n"
            "\n"
            "A is the reference (original), B the approximation.  Each is a .stm file, a\n"
            "PC2/MDD cache, or a directory/glob of OBJ frames; both need the same vertex\n"
            "and frame counts.  Prints the KG error (percent), STED (a fraction; its\n"
            "edges come from --mesh, else from the cells of A, else of B; unavailable\n"
            "without any) and the largest absolute coordinate error, also relative to\n"
            "the bounding-box diagonal of A.\n"
            "\n"
            "options:\n"
            "  --mesh REST.obj   faces for STED (also needed for nothing else)\n"
            "  --json            one JSON object (keys in tools/README.md)\n");
}

/* ---------------------------------------------------------------------------------
 * Progress line
 * ------------------------------------------------------------------------------ */

typedef struct progress {
    int mode; /* 0 off, 1 carriage-return updates (TTY), 2 a line per 10% (logs) */
    const char *verb;
    uint64_t total;
    double last_time;
    int last_decile;
} progress;

static void progress_init(progress *p, const char *verb, uint64_t total, int quiet)
{
    p->verb = verb;
    p->total = total;
    p->last_time = 0;
    p->last_decile = 0;
    if (quiet || total == 0)
        p->mode = 0;
    else if (isatty(STDERR_FILENO))
        p->mode = 1;
    else
        p->mode = total > 1000 ? 2 : 0;
}

static void progress_update(progress *p, uint64_t done)
{
    double t;
    int pct = (int)(100.0 * (double)done / (double)p->total);
    if (p->mode == 1) {
        t = now_seconds();
        if (done < p->total && t - p->last_time < 0.1)
            return;
        p->last_time = t;
        fprintf(stderr, "\r%s: frame %llu/%llu (%d%%)", p->verb, (unsigned long long)done,
                (unsigned long long)p->total, pct);
        fflush(stderr);
    } else if (p->mode == 2) {
        int decile = pct / 10;
        if (decile > p->last_decile) {
            p->last_decile = decile;
            fprintf(stderr, "%s: frame %llu/%llu (%d%%)\n", p->verb,
                    (unsigned long long)done, (unsigned long long)p->total, pct);
        }
    }
}

/* End the carriage-return line (also before an error message). */
static void progress_end(progress *p)
{
    if (p->mode == 1 && p->last_time > 0)
        fputc('\n', stderr);
    p->mode = 0;
}

/* ---------------------------------------------------------------------------------
 * Inputs
 * ------------------------------------------------------------------------------ */

static const unsigned char stm_magic[8] = {0x89, 'S', 'T', 'M', 0x0d, 0x0a, 0x1a, 0x0a};

static int file_has_stm_magic(const char *path)
{
    unsigned char m[8];
    int yes = 0;
    FILE *fp;
    if (is_directory(path))
        return 0;
    fp = fopen(path, "rb");
    if (fp) {
        yes = fread(m, 1, 8, fp) == 8 && memcmp(m, stm_magic, 8) == 0;
        fclose(fp);
    }
    return yes;
}

static int is_stm_path(const char *path)
{
    return stm_aio_ends_with_ci(path, ".stm") || file_has_stm_magic(path);
}

/* Open an animation (not .stm) for streaming; prints the error and returns the exit
 * code on failure. */
static int open_animation(const char *path, stm_aio_reader **reader)
{
    char err[1024];
    stm_aio_status st = stm_aio_reader_open(reader, path, STM_AIO_FORMAT_AUTO, err,
                                            sizeof err);
    if (st != STM_AIO_OK)
        return report(EXIT_DATA, "%s", err);
    return 0;
}

/* Cells owned by the CLI (copies). */
typedef struct cells {
    int present;
    size_t num_cells;
    uint8_t *types;
    uint32_t *offsets;
    uint32_t *conn;
} cells;

static void cells_free(cells *c)
{
    free(c->types);
    free(c->offsets);
    free(c->conn);
    memset(c, 0, sizeof *c);
}

static int cells_from_mesh(cells *c, const stm_aio_mesh *m)
{
    size_t nconn = m->cell_offsets[m->num_cells];
    memset(c, 0, sizeof *c);
    c->types = (uint8_t *)malloc(m->num_cells ? m->num_cells : 1);
    c->offsets = (uint32_t *)malloc((m->num_cells + 1) * sizeof(uint32_t));
    c->conn = (uint32_t *)malloc((nconn ? nconn : 1) * sizeof(uint32_t));
    if (!c->types || !c->offsets || !c->conn) {
        cells_free(c);
        return 0;
    }
    memcpy(c->types, m->cell_types, m->num_cells);
    memcpy(c->offsets, m->cell_offsets, (m->num_cells + 1) * sizeof(uint32_t));
    memcpy(c->conn, m->connectivity, nconn * sizeof(uint32_t));
    c->num_cells = m->num_cells;
    c->present = 1;
    return 1;
}

static int cells_from_decoder(cells *c, const stm_decoder *dec)
{
    size_t n = stm_decoder_num_cells(dec), k = stm_decoder_connectivity_size(dec);
    memset(c, 0, sizeof *c);
    c->types = (uint8_t *)malloc(n ? n : 1);
    c->offsets = (uint32_t *)malloc((n + 1) * sizeof(uint32_t));
    c->conn = (uint32_t *)malloc((k ? k : 1) * sizeof(uint32_t));
    if (!c->types || !c->offsets || !c->conn ||
        stm_decoder_get_cells(dec, c->types, c->offsets, c->conn) != STM_OK) {
        cells_free(c);
        return 0;
    }
    c->num_cells = n;
    c->present = 1;
    return 1;
}

/* Frames per batch for frames of V vertices. */
static size_t batch_frames(uint32_t num_vertices)
{
    size_t per = (size_t)num_vertices * 3 * sizeof(float);
    size_t n = BATCH_FRAMES;
    while (n > 1 && per * n > BATCH_BYTES)
        n /= 2;
    return n;
}

/* ---------------------------------------------------------------------------------
 * encode
 * ------------------------------------------------------------------------------ */

/* The bounding-box diagonal of every frame of an animation file (a separate pass). */
static int animation_diagonal(const char *path, double *diag)
{
    stm_aio_reader *r = NULL;
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    uint32_t V;
    size_t batch, got, i;
    uint64_t F, done = 0;
    float *buf;
    char err[1024];
    int rc, a;
    if ((rc = open_animation(path, &r)) != 0)
        return rc;
    V = stm_aio_reader_num_vertices(r);
    F = stm_aio_reader_num_frames(r);
    batch = batch_frames(V);
    buf = (float *)malloc(batch * (size_t)V * 3 * sizeof(float));
    if (!buf) {
        stm_aio_reader_close(r);
        return report(EXIT_DATA, "out of memory for %lu frames of %lu vertices",
                      (unsigned long)batch, (unsigned long)V);
    }
    while (done < F) {
        if (stm_aio_reader_read(r, buf, batch, &got, err, sizeof err) != STM_AIO_OK || !got) {
            free(buf);
            stm_aio_reader_close(r);
            return report(EXIT_DATA, "%s", got ? err : "the input ended early");
        }
        for (i = 0; i < got * (size_t)V; i++)
            for (a = 0; a < 3; a++) {
                double x = buf[3 * i + a];
                lo[a] = x < lo[a] ? x : lo[a];
                hi[a] = x > hi[a] ? x : hi[a];
            }
        done += got;
    }
    free(buf);
    stm_aio_reader_close(r);
    *diag = 0;
    for (a = 0; a < 3 && F > 0; a++)
        *diag += (hi[a] - lo[a]) * (hi[a] - lo[a]);
    *diag = sqrt(*diag);
    return 0;
}

static int cmd_encode(int argc, char **argv)
{
    args a = {0, NULL, 0, 0, "encode", NULL, NULL, NULL};
    const char *input = NULL, *output = NULL, *mesh_path = NULL;
    int quiet = 0, rc = 0;
    size_t k;
    stm_status st;
    stm_encoder *enc = NULL;
    stm_aio_reader *reader = NULL;
    stm_aio_mesh mesh;
    const stm_aio_mesh *faces;
    uint32_t V;
    uint64_t F, done = 0, f;
    size_t batch;
    float *buf = NULL;
    double *times = NULL;
    int use_times = 0;
    double t0, max_error_rel = 0;
    progress prog;
    char err[1024];

    memset(&mesh, 0, sizeof mesh);
    a.argc = argc;
    a.argv = argv;
    if (stm_encoder_create(&enc, NULL) != STM_OK)
        return report(EXIT_DATA, "out of memory");

    while (args_next(&a)) {
        const char *v;
        if (a.positional) {
            if (input) {
                rc = report(EXIT_USAGE, "encode: one input expected, got '%s' and '%s'",
                            input, a.positional);
                goto out;
            }
            input = a.positional;
        } else if (args_is(&a, "--help", "-h")) {
            print_encode_help(stdout);
            goto out;
        } else if (args_is(&a, "--quiet", "-q")) {
            if ((rc = reject_inline_value(&a)) != 0)
                goto out;
            quiet = 1;
        } else if (args_is(&a, "--output", "-o")) {
            if (!(output = args_value(&a))) {
                rc = EXIT_USAGE;
                goto out;
            }
        } else if (args_is(&a, "--mesh", NULL)) {
            if (!(mesh_path = args_value(&a))) {
                rc = EXIT_USAGE;
                goto out;
            }
        } else if (args_is(&a, "--codec", NULL)) {
            double codec;
            if (!(v = args_value(&a))) {
                rc = EXIT_USAGE;
                goto out;
            }
            if (strcmp(v, "libstm") == 0)
                codec = 3;
            else if (strcmp(v, "paper") == 0)
                codec = 1;
            else if (strcmp(v, "quantized") == 0)
                codec = 2;
            else {
                rc = report(EXIT_USAGE, "encode: --codec must be 'libstm', 'paper' or "
                                        "'quantized', not '%s'",
                            v);
                goto out;
            }
            st = stm_encoder_set_param(enc, STM_PARAM_CODEC, codec);
            if (st != STM_OK) {
                rc = report(EXIT_USAGE, "encode: --codec %s: %s", v,
                            detail_or_status(stm_encoder_error_detail(enc), st));
                goto out;
            }
        } else if (args_is(&a, "--max-error-rel", NULL)) {
            if (!(v = args_value(&a))) {
                rc = EXIT_USAGE;
                goto out;
            }
            if (!parse_number(v, &max_error_rel) || !(max_error_rel > 0 && max_error_rel <= 1)) {
                rc = report(EXIT_USAGE, "encode: --max-error-rel expects a number in (0, 1], "
                                        "not '%s'", v);
                goto out;
            }
        } else if (args_is(&a, "--mode", NULL)) {
            double mode;
            if (!(v = args_value(&a))) {
                rc = EXIT_USAGE;
                goto out;
            }
            if (strcmp(v, "fixed") == 0)
                mode = 0;
            else if (strcmp(v, "adaptive") == 0)
                mode = 1;
            else if (strcmp(v, "long") == 0)
                mode = 2;
            else {
                rc = report(EXIT_USAGE, "encode: --mode must be 'long', 'adaptive' or "
                                        "'fixed', not '%s'",
                            v);
                goto out;
            }
            st = stm_encoder_set_param(enc, STM_PARAM_MODE, mode);
            if (st != STM_OK) {
                rc = report(EXIT_USAGE, "encode: --mode %s: %s", v,
                            detail_or_status(stm_encoder_error_detail(enc), st));
                goto out;
            }
        } else {
            const param_flag *pf = NULL;
            double value;
            for (k = 0; k < NUM_PARAM_FLAGS; ++k)
                if (args_is(&a, param_flags[k].flag, NULL))
                    pf = &param_flags[k];
            if (!pf) {
                rc = unknown_option(&a);
                goto out;
            }
            if (!(v = args_value(&a))) {
                rc = EXIT_USAGE;
                goto out;
            }
            if (!parse_number(v, &value)) {
                rc = report(EXIT_USAGE, "encode: %s expects a number, not '%s'", pf->flag, v);
                goto out;
            }
            st = stm_encoder_set_param(enc, pf->param, value);
            if (st != STM_OK) {
                rc = report(EXIT_USAGE, "encode: %s %s: %s", pf->flag, v,
                            detail_or_status(stm_encoder_error_detail(enc), st));
                goto out;
            }
        }
    }
    if (!input) {
        rc = report(EXIT_USAGE, "encode: no input given (see 'stm encode --help')");
        goto out;
    }
    if (!output) {
        rc = report(EXIT_USAGE, "encode: no output given: use -o OUT.stm");
        goto out;
    }

    if (is_directory(output)) {
        rc = report(EXIT_DATA, "encode: the output %s is a directory", output);
        goto out;
    }
    if ((rc = open_animation(input, &reader)) != 0)
        goto out;
    V = stm_aio_reader_num_vertices(reader);
    F = stm_aio_reader_num_frames(reader);
    if (stm_aio_reader_format(reader) == STM_AIO_FORMAT_OBJ_SEQUENCE) {
        if (mesh_path) {
            rc = report(EXIT_USAGE, "encode: --mesh is for PC2/MDD inputs; the OBJ frames "
                                    "of %s carry their own faces",
                        input);
            goto out;
        }
        faces = stm_aio_reader_mesh(reader);
    } else {
        if (!mesh_path) {
            rc = report(EXIT_USAGE, "encode: %s holds no faces: give the rest mesh with "
                                    "--mesh REST.obj",
                        input);
            goto out;
        }
        if (stm_aio_read_obj(mesh_path, &mesh, err, sizeof err) != STM_AIO_OK) {
            rc = report(EXIT_DATA, "%s", err);
            goto out;
        }
        if (mesh.num_vertices != V) {
            rc = report(EXIT_DATA, "the mesh %s has %lu vertices but %s has %lu", mesh_path,
                        (unsigned long)mesh.num_vertices, input, (unsigned long)V);
            goto out;
        }
        faces = &mesh;
    }
    if (F == 0) {
        rc = report(EXIT_DATA, "%s holds no frame", input);
        goto out;
    }

    /* Frame times: the file's own, when they increase strictly. */
    if (stm_aio_reader_has_times(reader)) {
        use_times = 1;
        for (f = 1; f < F && use_times; ++f)
            if (!(stm_aio_reader_frame_time(reader, f) >
                  stm_aio_reader_frame_time(reader, f - 1)))
                use_times = 0;
        if (!use_times)
            warn("the frame times of %s do not increase (frame %llu: %g after %g); using "
                 "0, 1, 2, ... instead",
                 input, (unsigned long long)(f - 1), stm_aio_reader_frame_time(reader, f - 1),
                 stm_aio_reader_frame_time(reader, f - 2));
    }

    if (max_error_rel > 0) {
        /* Relative to the whole input's bounding box: one pass over the frames first. */
        double diag = 0, bound;
        if ((rc = animation_diagonal(input, &diag)) != 0)
            goto out;
        bound = max_error_rel * diag;
        st = stm_encoder_set_param(enc, STM_PARAM_MAX_ERROR, bound);
        if (st != STM_OK || !(bound > 0)) {
            rc = report(EXIT_DATA, "encode: --max-error-rel %g of the diagonal %g: %s",
                        max_error_rel, diag,
                        st != STM_OK ? detail_or_status(stm_encoder_error_detail(enc), st)
                                     : "the bound is 0 (every frame is one point)");
            goto out;
        }
    }
    st = stm_encoder_set_mesh(enc, V, faces->num_cells, faces->cell_types,
                              faces->cell_offsets, faces->connectivity);
    if (st != STM_OK) {
        rc = report(EXIT_DATA, "%s: %s", mesh_path ? mesh_path : input,
                    detail_or_status(stm_encoder_error_detail(enc), st));
        goto out;
    }
    batch = batch_frames(V);
    buf = (float *)malloc(batch * (size_t)V * 3 * sizeof(float));
    times = (double *)malloc(batch * sizeof(double));
    if (!buf || !times) {
        rc = report(EXIT_DATA, "out of memory for %lu frames of %lu vertices",
                    (unsigned long)batch, (unsigned long)V);
        goto out;
    }
    st = stm_encoder_open_file(enc, output);
    if (st != STM_OK) {
        rc = report(EXIT_DATA, "%s: %s", output,
                    detail_or_status(stm_encoder_error_detail(enc), st));
        goto out;
    }

    t0 = now_seconds();
    progress_init(&prog, "encoding", F, quiet);
    while (done < F) {
        size_t got = 0, i;
        if (stm_aio_reader_read(reader, buf, batch, &got, err, sizeof err) != STM_AIO_OK) {
            progress_end(&prog);
            rc = report(EXIT_DATA, "%s", err);
            goto out;
        }
        if (got == 0)
            break;
        for (i = 0; i < got; ++i)
            times[i] = stm_aio_reader_frame_time(reader, done + i);
        st = stm_encoder_push_frames(enc, buf, got, use_times ? times : NULL);
        if (st != STM_OK) {
            progress_end(&prog);
            rc = report(EXIT_DATA, "encoding frames %llu..%llu: %s",
                        (unsigned long long)done, (unsigned long long)(done + got - 1),
                        detail_or_status(stm_encoder_error_detail(enc), st));
            goto out;
        }
        done += got;
        progress_update(&prog, done);
    }
    progress_end(&prog);
    if (done != F) {
        rc = report(EXIT_DATA, "%s: read %llu of %llu frames", input,
                    (unsigned long long)done, (unsigned long long)F);
        goto out;
    }
    st = stm_encoder_finish(enc);
    if (st != STM_OK) {
        rc = report(EXIT_DATA, "%s: %s", output,
                    detail_or_status(stm_encoder_error_detail(enc), st));
        goto out;
    }
    {
        uint64_t bytes = stm_encoder_bytes_written(enc);
        printf("encoded %s -> %s: %llu frames, %lu vertices, %llu bytes, %.4f bpvf, %.2f s\n",
               input, output, (unsigned long long)F, (unsigned long)V,
               (unsigned long long)bytes, stm_metric_bpvf(bytes, V, F), now_seconds() - t0);
    }

out:
    stm_encoder_free(enc); /* removes OUT.stm.partial if unfinished */
    stm_aio_reader_close(reader);
    stm_aio_mesh_free(&mesh);
    free(buf);
    free(times);
    return rc;
}

/* ---------------------------------------------------------------------------------
 * decode
 * ------------------------------------------------------------------------------ */

typedef enum output_kind { OUT_PC2, OUT_OBJ_FILE, OUT_OBJ_DIR, OUT_UNKNOWN } output_kind;

static output_kind classify_output(const char *path)
{
    const char *base = strrchr(path, '/');
    size_t n = strlen(path);
    base = base ? base + 1 : path;
    if (n > 0 && path[n - 1] == '/')
        return OUT_OBJ_DIR;
    if (is_directory(path))
        return OUT_OBJ_DIR;
    if (stm_aio_ends_with_ci(path, ".pc2"))
        return OUT_PC2;
    if (stm_aio_ends_with_ci(path, ".obj"))
        return OUT_OBJ_FILE;
    if (strchr(base, '.') && base[0] != '.')
        return OUT_UNKNOWN;
    return OUT_OBJ_DIR;
}

static int open_decoder(const char *path, stm_decoder **dec)
{
    stm_status st;
    if (stm_decoder_create(dec, NULL) != STM_OK)
        return report(EXIT_DATA, "out of memory");
    st = stm_decoder_open_file(*dec, path);
    if (st != STM_OK) {
        int rc = report(EXIT_DATA, "%s: %s", path,
                        detail_or_status(stm_decoder_error_detail(*dec), st));
        stm_decoder_free(*dec);
        *dec = NULL;
        return rc;
    }
    return 0;
}

static int cmd_decode(int argc, char **argv)
{
    args a = {0, NULL, 0, 0, "decode", NULL, NULL, NULL};
    const char *input = NULL, *output = NULL, *frame_arg = NULL;
    int quiet = 0, rc = 0;
    stm_decoder *dec = NULL;
    stm_status st;
    output_kind kind;
    uint32_t V;
    uint64_t F, first = 0, count, done = 0;
    double *times = NULL;
    float *buf = NULL;
    cells c;
    size_t batch;
    stm_aio_pc2_writer *pw = NULL;
    stm_aio_obj_dir_writer *dw = NULL;
    char err[1024];
    progress prog;

    memset(&c, 0, sizeof c);
    a.argc = argc;
    a.argv = argv;
    while (args_next(&a)) {
        if (a.positional) {
            if (input)
                return report(EXIT_USAGE, "decode: one input expected, got '%s' and '%s'",
                              input, a.positional);
            input = a.positional;
        } else if (args_is(&a, "--help", "-h")) {
            print_decode_help(stdout);
            return 0;
        } else if (args_is(&a, "--quiet", "-q")) {
            if ((rc = reject_inline_value(&a)) != 0)
                return rc;
            quiet = 1;
        } else if (args_is(&a, "--output", "-o")) {
            if (!(output = args_value(&a)))
                return EXIT_USAGE;
        } else if (args_is(&a, "--frame", NULL)) {
            if (!(frame_arg = args_value(&a)))
                return EXIT_USAGE;
            if (!parse_u64(frame_arg, &first))
                return report(EXIT_USAGE, "decode: --frame expects a frame number (from 0), "
                                          "not '%s'",
                              frame_arg);
        } else {
            return unknown_option(&a);
        }
    }
    if (!input)
        return report(EXIT_USAGE, "decode: no input given (see 'stm decode --help')");
    if (!output)
        return report(EXIT_USAGE, "decode: no output given: use -o OUT.pc2 or -o DIR/");
    kind = classify_output(output);
    if (kind == OUT_UNKNOWN)
        return report(EXIT_USAGE, "decode: cannot tell the output format of '%s' (use .pc2, "
                                  ".obj with --frame, or a directory ending in '/')",
                      output);

    if ((rc = open_decoder(input, &dec)) != 0)
        return rc;
    V = stm_decoder_num_vertices(dec);
    F = stm_decoder_num_frames(dec);
    if (stm_decoder_is_truncated(dec))
        warn("%s is truncated (no valid index): decoding its %llu complete frames", input,
             (unsigned long long)F);
    if (F == 0) {
        rc = report(EXIT_DATA, "%s holds no complete frame", input);
        goto out;
    }
    if (frame_arg) {
        if (first >= F) {
            rc = report(EXIT_USAGE, "decode: --frame %llu is out of range (%s has frames 0 "
                                    "to %llu)",
                        (unsigned long long)first, input, (unsigned long long)(F - 1));
            goto out;
        }
        count = 1;
    } else {
        count = F;
    }
    if (kind == OUT_OBJ_FILE && count != 1) {
        rc = report(EXIT_USAGE, "decode: an .obj output holds one frame: add --frame T, or "
                                "give a directory (%s/) for every frame",
                    output);
        goto out;
    }
    times = (double *)malloc((size_t)F * sizeof(double));
    if (!times) {
        rc = report(EXIT_DATA, "out of memory");
        goto out;
    }
    st = stm_decoder_get_times(dec, times);
    if (st != STM_OK) {
        rc = report(EXIT_DATA, "%s: %s", input,
                    detail_or_status(stm_decoder_error_detail(dec), st));
        goto out;
    }
    if (kind != OUT_PC2 && !cells_from_decoder(&c, dec)) {
        rc = report(EXIT_DATA, "%s: cannot read the cells", input);
        goto out;
    }

    if (kind == OUT_PC2) {
        /* PC2 stores start + i * rate: take the rate over the whole file. */
        float start = (float)times[first];
        float rate = F > 1 ? (float)((times[F - 1] - times[0]) / (double)(F - 1)) : 1.0f;
        uint64_t i;
        double worst = 0;
        for (i = 0; i < count; ++i) {
            double expect = (double)start + (double)i * (double)rate;
            double d = fabs(times[first + i] - expect);
            if (d > worst)
                worst = d;
        }
        if (worst > 1e-4 * (fabs((double)rate) > 1 ? fabs((double)rate) : 1.0))
            warn("the frame times of %s are not evenly spaced; PC2 stores start %g and "
                 "rate %g (off by up to %g)",
                 input, (double)start, (double)rate, worst);
        if (stm_aio_pc2_writer_open(&pw, output, V, count, start, rate, err, sizeof err) !=
            STM_AIO_OK) {
            rc = report(EXIT_DATA, "%s", err);
            goto out;
        }
    } else if (kind == OUT_OBJ_DIR) {
        if (stm_aio_obj_dir_writer_open(&dw, output, V, c.num_cells, c.types, c.offsets,
                                        c.conn, first, err, sizeof err) != STM_AIO_OK) {
            rc = report(EXIT_DATA, "%s", err);
            goto out;
        }
    }

    batch = batch_frames(V);
    buf = (float *)malloc(batch * (size_t)V * 3 * sizeof(float));
    if (!buf) {
        rc = report(EXIT_DATA, "out of memory");
        goto out;
    }
    progress_init(&prog, "decoding", count, quiet);
    while (done < count) {
        uint64_t n = count - done < batch ? count - done : batch;
        stm_aio_status ws = STM_AIO_OK;
        st = stm_decoder_read_frames(dec, first + done, n, buf);
        if (st != STM_OK) {
            progress_end(&prog);
            rc = report(EXIT_DATA, "%s: frames %llu..%llu: %s", input,
                        (unsigned long long)(first + done),
                        (unsigned long long)(first + done + n - 1),
                        detail_or_status(stm_decoder_error_detail(dec), st));
            goto out;
        }
        if (pw)
            ws = stm_aio_pc2_writer_write(pw, buf, (size_t)n, err, sizeof err);
        else if (dw)
            ws = stm_aio_obj_dir_writer_write(dw, buf, (size_t)n, err, sizeof err);
        else
            ws = stm_aio_write_obj(output, V, buf, c.num_cells, c.types, c.offsets, c.conn,
                                   err, sizeof err);
        if (ws != STM_AIO_OK) {
            progress_end(&prog);
            rc = report(EXIT_DATA, "%s", err);
            goto out;
        }
        done += n;
        progress_update(&prog, done);
    }
    progress_end(&prog);
    if (pw) {
        stm_aio_status ws = stm_aio_pc2_writer_close(pw, err, sizeof err);
        pw = NULL;
        if (ws != STM_AIO_OK) {
            rc = report(EXIT_DATA, "%s", err);
            goto out;
        }
    } else if (dw) {
        stm_aio_status ws = stm_aio_obj_dir_writer_close(dw, err, sizeof err);
        dw = NULL;
        if (ws != STM_AIO_OK) {
            rc = report(EXIT_DATA, "%s", err);
            goto out;
        }
    }
    if (frame_arg)
        printf("decoded %s frame %llu -> %s\n", input, (unsigned long long)first, output);
    else
        printf("decoded %s -> %s: %llu frames, %lu vertices\n", input, output,
               (unsigned long long)count, (unsigned long)V);

out:
    stm_aio_pc2_writer_abort(pw);
    stm_aio_obj_dir_writer_abort(dw);
    stm_decoder_free(dec);
    cells_free(&c);
    free(times);
    free(buf);
    return rc;
}

/* ---------------------------------------------------------------------------------
 * JSON output (hand-written)
 * ------------------------------------------------------------------------------ */

static void json_string(FILE *out, const char *s)
{
    const unsigned char *p = (const unsigned char *)s;
    fputc('"', out);
    while (*p) {
        unsigned char ch = *p;
        if (ch == '"' || ch == '\\') {
            fputc('\\', out);
            fputc(ch, out);
            ++p;
        } else if (ch < 0x20) {
            fprintf(out, "\\u%04x", ch);
            ++p;
        } else if (ch < 0x80) {
            fputc(ch, out);
            ++p;
        } else {
            /* Pass valid UTF-8 through; replace invalid bytes by U+FFFD. */
            int len = ch >= 0xf0 && ch <= 0xf4 ? 4 : ch >= 0xe0 ? 3 : ch >= 0xc2 ? 2 : 0;
            int k, ok = len > 0 && ch < 0xf5;
            for (k = 1; ok && k < len; ++k)
                ok = (p[k] & 0xc0) == 0x80;
            if (ok) {
                fwrite(p, 1, (size_t)len, out);
                p += len;
            } else {
                fputs("\\ufffd", out);
                ++p;
            }
        }
    }
    fputc('"', out);
}

static void json_number(FILE *out, double x)
{
    char buf[40];
    if (!isfinite(x)) {
        fputs("null", out);
        return;
    }
    if (x == floor(x) && fabs(x) < 9007199254740992.0) {
        fprintf(out, "%.0f", x);
        return;
    }
    format_double(buf, sizeof buf, x);
    fputs(buf, out);
}

/* ---------------------------------------------------------------------------------
 * info
 * ------------------------------------------------------------------------------ */

typedef struct segment_row {
    uint64_t first_frame;
    uint32_t num_frames;
    uint64_t bytes;
    uint32_t seg_case, codec, num_groups;
    uint32_t *group_vertices;
    uint32_t *group_components;
} segment_row;

static int cmd_info(int argc, char **argv)
{
    args a = {0, NULL, 0, 0, "info", NULL, NULL, NULL};
    const char *input = NULL;
    int json = 0, rc = 0, p;
    stm_decoder *dec = NULL;
    stm_status st;
    uint32_t V, S, s, g;
    uint64_t F, file_size, conn_bytes;
    size_t num_cells, conn_size;
    unsigned fv;
    segment_row *rows = NULL;
    struct stat sb;
    double *times = NULL;
    double bpvf, bpvf_nc = 0;

    a.argc = argc;
    a.argv = argv;
    while (args_next(&a)) {
        if (a.positional) {
            if (input)
                return report(EXIT_USAGE, "info: one input expected, got '%s' and '%s'",
                              input, a.positional);
            input = a.positional;
        } else if (args_is(&a, "--help", "-h")) {
            print_info_help(stdout);
            return 0;
        } else if (args_is(&a, "--json", NULL)) {
            if ((rc = reject_inline_value(&a)) != 0)
                return rc;
            json = 1;
        } else {
            return unknown_option(&a);
        }
    }
    if (!input)
        return report(EXIT_USAGE, "info: no input given (see 'stm info --help')");
    if ((rc = open_decoder(input, &dec)) != 0)
        return rc;
    if (stat(input, &sb) != 0) {
        rc = report(EXIT_DATA, "cannot stat %s: %s", input, strerror(errno));
        goto out;
    }
    file_size = (uint64_t)sb.st_size;
    V = stm_decoder_num_vertices(dec);
    F = stm_decoder_num_frames(dec);
    S = stm_decoder_num_segments(dec);
    num_cells = stm_decoder_num_cells(dec);
    conn_size = stm_decoder_connectivity_size(dec);
    fv = stm_decoder_format_version(dec);
    conn_bytes = stm_decoder_connectivity_bytes(dec);
    bpvf = stm_metric_bpvf(file_size, V, F);
    if (conn_bytes)
        bpvf_nc = stm_metric_bpvf(file_size - conn_bytes, V, F);
    times = (double *)malloc((F ? (size_t)F : 1) * sizeof(double));
    rows = (segment_row *)calloc(S ? S : 1, sizeof *rows);
    if (!times || !rows) {
        rc = report(EXIT_DATA, "out of memory");
        goto out;
    }
    if (F && (st = stm_decoder_get_times(dec, times)) != STM_OK) {
        rc = report(EXIT_DATA, "%s: %s", input,
                    detail_or_status(stm_decoder_error_detail(dec), st));
        goto out;
    }
    for (s = 0; s < S; ++s) {
        segment_row *r = &rows[s];
        st = stm_decoder_segment_info(dec, s, &r->first_frame, &r->num_frames, &r->bytes,
                                      &r->seg_case, &r->codec, &r->num_groups);
        if (st == STM_OK) {
            r->group_vertices = (uint32_t *)calloc(r->num_groups + 1, sizeof(uint32_t));
            r->group_components = (uint32_t *)calloc(r->num_groups + 1, sizeof(uint32_t));
            if (!r->group_vertices || !r->group_components) {
                rc = report(EXIT_DATA, "out of memory");
                goto out;
            }
            for (g = 0; g < r->num_groups && st == STM_OK; ++g)
                st = stm_decoder_segment_group(dec, s, g, &r->group_vertices[g],
                                               &r->group_components[g]);
        }
        if (st != STM_OK) {
            rc = report(EXIT_DATA, "%s: segment %lu: %s", input, (unsigned long)s,
                        detail_or_status(stm_decoder_error_detail(dec), st));
            goto out;
        }
    }

    if (json) {
        FILE *o = stdout;
        int first_param = 1;
        fputs("{\n  \"file\": ", o);
        json_string(o, input);
        fprintf(o, ",\n  \"format_version\": \"%u.%u\"", fv >> 8, fv & 0xffu);
        fprintf(o, ",\n  \"vertices\": %lu", (unsigned long)V);
        fprintf(o, ",\n  \"cells\": %llu", (unsigned long long)num_cells);
        fprintf(o, ",\n  \"connectivity_size\": %llu", (unsigned long long)conn_size);
        fprintf(o, ",\n  \"frames\": %llu", (unsigned long long)F);
        fputs(",\n  \"first_time\": ", o);
        json_number(o, F ? times[0] : NAN);
        fputs(",\n  \"last_time\": ", o);
        json_number(o, F ? times[F - 1] : NAN);
        fprintf(o, ",\n  \"truncated\": %s", stm_decoder_is_truncated(dec) ? "true" : "false");
        fprintf(o, ",\n  \"bytes\": %llu", (unsigned long long)file_size);
        fputs(",\n  \"connectivity_bytes\": ", o);
        if (conn_bytes)
            fprintf(o, "%llu", (unsigned long long)conn_bytes);
        else
            fputs("null", o);
        fputs(",\n  \"bpvf\": ", o);
        json_number(o, bpvf);
        fputs(",\n  \"bpvf_without_connectivity\": ", o);
        json_number(o, conn_bytes ? bpvf_nc : NAN);
        fputs(",\n  \"params\": {", o);
        for (p = 1; p < 256; ++p) {
            const char *name = stm_param_name((stm_param)p);
            double value;
            if (!name || stm_decoder_get_param(dec, (stm_param)p, &value) != STM_OK)
                continue;
            fputs(first_param ? "\n    " : ",\n    ", o);
            first_param = 0;
            json_string(o, name);
            fputs(": ", o);
            json_number(o, value);
        }
        fputs(first_param ? "}" : "\n  }", o);
        fprintf(o, ",\n  \"segments\": [");
        for (s = 0; s < S; ++s) {
            const segment_row *r = &rows[s];
            fprintf(o,
                    "%s\n    {\"index\": %lu, \"first_frame\": %llu, \"last_frame\": %llu, "
                    "\"frames\": %lu, \"bytes\": %llu, \"case\": %lu, \"codec\": %lu, "
                    "\"groups\": [",
                    s ? "," : "", (unsigned long)s, (unsigned long long)r->first_frame,
                    (unsigned long long)(r->first_frame + r->num_frames - 1),
                    (unsigned long)r->num_frames, (unsigned long long)r->bytes,
                    (unsigned long)r->seg_case, (unsigned long)r->codec);
            for (g = 0; g < r->num_groups; ++g)
                fprintf(o, "%s{\"vertices\": %lu, \"components\": %lu}", g ? ", " : "",
                        (unsigned long)r->group_vertices[g],
                        (unsigned long)r->group_components[g]);
            fputs("]}", o);
        }
        fputs(S ? "\n  ]\n}\n" : "]\n}\n", o);
    } else {
        uint64_t seg_bytes = 0;
        printf("file:            %s\n", input);
        printf("format version:  %u.%u\n", fv >> 8, fv & 0xffu);
        printf("vertices:        %lu\n", (unsigned long)V);
        printf("cells:           %llu (%llu point ids)\n", (unsigned long long)num_cells,
               (unsigned long long)conn_size);
        if (F)
            printf("frames:          %llu (times %g .. %g)\n", (unsigned long long)F,
                   times[0], times[F - 1]);
        else
            printf("frames:          0\n");
        printf("truncated:       %s\n", stm_decoder_is_truncated(dec) ? "yes" : "no");
        printf("parameters:\n");
        for (p = 1; p < 256; ++p) {
            const char *name = stm_param_name((stm_param)p);
            double value;
            char vb[40];
            if (!name || stm_decoder_get_param(dec, (stm_param)p, &value) != STM_OK)
                continue;
            format_double(vb, sizeof vb, value);
            printf("  %-12s %s\n", name, vb);
        }
        printf("segments:        %lu\n", (unsigned long)S);
        printf("  %5s  %-17s %4s %5s %6s %10s  %s\n", "#", "frames", "case", "codec",
               "groups", "bytes", "vertices/components per group");
        for (s = 0; s < S; ++s) {
            const segment_row *r = &rows[s];
            char range[48];
            snprintf(range, sizeof range, "%llu-%llu", (unsigned long long)r->first_frame,
                     (unsigned long long)(r->first_frame + r->num_frames - 1));
            printf("  %5lu  %-17s %4lu %5lu %6lu %10llu  ", (unsigned long)s, range,
                   (unsigned long)r->seg_case, (unsigned long)r->codec,
                   (unsigned long)r->num_groups, (unsigned long long)r->bytes);
            for (g = 0; g < r->num_groups; ++g)
                printf("%s%lu/%lu", g ? " " : "", (unsigned long)r->group_vertices[g],
                       (unsigned long)r->group_components[g]);
            printf("\n");
            seg_bytes += r->bytes;
        }
        printf("total bytes:     %llu (segments %llu", (unsigned long long)file_size,
               (unsigned long long)seg_bytes);
        if (conn_bytes)
            printf(", connectivity %llu", (unsigned long long)conn_bytes);
        printf(")\n");
        printf("bpvf:            %.4f", bpvf);
        if (conn_bytes)
            printf(" (%.4f without connectivity)", bpvf_nc);
        printf("\n");
    }

out:
    if (rows)
        for (s = 0; s < S; ++s) {
            free(rows[s].group_vertices);
            free(rows[s].group_components);
        }
    free(rows);
    free(times);
    stm_decoder_free(dec);
    return rc;
}

/* ---------------------------------------------------------------------------------
 * compare
 * ------------------------------------------------------------------------------ */

typedef struct animation {
    uint32_t num_vertices;
    uint64_t num_frames;
    float *xyz;
    cells c;
} animation;

static void animation_free(animation *an)
{
    free(an->xyz);
    cells_free(&an->c);
    memset(an, 0, sizeof *an);
}

static int alloc_frames(animation *an, const char *path)
{
    uint64_t n = (uint64_t)an->num_vertices * 3u;
    if (an->num_frames && n > (uint64_t)((size_t)-1) / sizeof(float) / an->num_frames)
        return report(EXIT_DATA, "%s: too large to hold in memory", path);
    an->xyz = (float *)malloc(an->num_frames ? (size_t)(n * an->num_frames) * sizeof(float)
                                             : 1);
    if (!an->xyz)
        return report(EXIT_DATA, "%s: out of memory for %llu frames of %lu vertices", path,
                      (unsigned long long)an->num_frames, (unsigned long)an->num_vertices);
    return 0;
}

/* Load a whole animation (.stm or any input format). */
static int load_animation(const char *path, animation *an)
{
    int rc;
    memset(an, 0, sizeof *an);
    if (is_stm_path(path)) {
        stm_decoder *dec = NULL;
        stm_status st;
        if ((rc = open_decoder(path, &dec)) != 0)
            return rc;
        if (stm_decoder_is_truncated(dec))
            warn("%s is truncated (no valid index): using its %llu complete frames", path,
                 (unsigned long long)stm_decoder_num_frames(dec));
        an->num_vertices = stm_decoder_num_vertices(dec);
        an->num_frames = stm_decoder_num_frames(dec);
        if ((rc = alloc_frames(an, path)) != 0) {
            stm_decoder_free(dec);
            return rc;
        }
        if (!cells_from_decoder(&an->c, dec)) {
            stm_decoder_free(dec);
            return report(EXIT_DATA, "%s: cannot read the cells", path);
        }
        if (an->num_frames &&
            (st = stm_decoder_read_frames(dec, 0, an->num_frames, an->xyz)) != STM_OK) {
            rc = report(EXIT_DATA, "%s: %s", path,
                        detail_or_status(stm_decoder_error_detail(dec), st));
            stm_decoder_free(dec);
            return rc;
        }
        if (an->c.num_cells == 0)
            cells_free(&an->c); /* a point cloud: no edges for STED */
        stm_decoder_free(dec);
    } else {
        stm_aio_reader *r = NULL;
        char err[1024];
        size_t got = 0;
        const stm_aio_mesh *m;
        if ((rc = open_animation(path, &r)) != 0)
            return rc;
        an->num_vertices = stm_aio_reader_num_vertices(r);
        an->num_frames = stm_aio_reader_num_frames(r);
        if ((rc = alloc_frames(an, path)) != 0) {
            stm_aio_reader_close(r);
            return rc;
        }
        if (stm_aio_reader_read(r, an->xyz, (size_t)an->num_frames, &got, err, sizeof err) !=
            STM_AIO_OK) {
            stm_aio_reader_close(r);
            return report(EXIT_DATA, "%s", err);
        }
        m = stm_aio_reader_mesh(r);
        if (m && m->num_cells > 0 && !cells_from_mesh(&an->c, m)) {
            stm_aio_reader_close(r);
            return report(EXIT_DATA, "out of memory");
        }
        stm_aio_reader_close(r);
    }
    if (an->num_frames == 0)
        return report(EXIT_DATA, "%s holds no frame", path);
    return 0;
}

static int cmd_compare(int argc, char **argv)
{
    args a = {0, NULL, 0, 0, "compare", NULL, NULL, NULL};
    const char *inputs[2] = {NULL, NULL}, *mesh_path = NULL, *sted_source = NULL;
    int json = 0, rc = 0, n_inputs = 0;
    animation A, B;
    cells mesh_cells;
    const cells *sc = NULL;
    stm_aio_mesh mesh;
    stm_status kg_st, max_st, sted_st = STM_ERROR_INVALID_ARGUMENT;
    double kg = NAN, max_abs = NAN, diag = NAN, sted = NAN, sted_s = NAN, sted_t = NAN;
    char err[1024];

    memset(&A, 0, sizeof A);
    memset(&B, 0, sizeof B);
    memset(&mesh_cells, 0, sizeof mesh_cells);
    memset(&mesh, 0, sizeof mesh);
    a.argc = argc;
    a.argv = argv;
    while (args_next(&a)) {
        if (a.positional) {
            if (n_inputs == 2)
                return report(EXIT_USAGE, "compare: two inputs expected, got a third: '%s'",
                              a.positional);
            inputs[n_inputs++] = a.positional;
        } else if (args_is(&a, "--help", "-h")) {
            print_compare_help(stdout);
            return 0;
        } else if (args_is(&a, "--json", NULL)) {
            if ((rc = reject_inline_value(&a)) != 0)
                return rc;
            json = 1;
        } else if (args_is(&a, "--mesh", NULL)) {
            if (!(mesh_path = args_value(&a)))
                return EXIT_USAGE;
        } else {
            return unknown_option(&a);
        }
    }
    if (n_inputs != 2)
        return report(EXIT_USAGE, "compare: two inputs expected (see 'stm compare --help')");

    if ((rc = load_animation(inputs[0], &A)) != 0)
        goto out;
    if ((rc = load_animation(inputs[1], &B)) != 0)
        goto out;
    if (A.num_vertices != B.num_vertices) {
        rc = report(EXIT_DATA, "%s has %lu vertices but %s has %lu", inputs[0],
                    (unsigned long)A.num_vertices, inputs[1], (unsigned long)B.num_vertices);
        goto out;
    }
    if (A.num_frames != B.num_frames) {
        rc = report(EXIT_DATA, "%s has %llu frames but %s has %llu", inputs[0],
                    (unsigned long long)A.num_frames, inputs[1],
                    (unsigned long long)B.num_frames);
        goto out;
    }
    if (mesh_path) {
        if (stm_aio_read_obj(mesh_path, &mesh, err, sizeof err) != STM_AIO_OK) {
            rc = report(EXIT_DATA, "%s", err);
            goto out;
        }
        if (mesh.num_vertices != A.num_vertices) {
            rc = report(EXIT_DATA, "the mesh %s has %lu vertices but %s has %lu", mesh_path,
                        (unsigned long)mesh.num_vertices, inputs[0],
                        (unsigned long)A.num_vertices);
            goto out;
        }
        if (mesh.num_cells > 0) {
            if (!cells_from_mesh(&mesh_cells, &mesh)) {
                rc = report(EXIT_DATA, "out of memory");
                goto out;
            }
            sc = &mesh_cells;
            sted_source = mesh_path;
        }
    } else if (A.c.present) {
        sc = &A.c;
        sted_source = inputs[0];
    } else if (B.c.present) {
        sc = &B.c;
        sted_source = inputs[1];
    }

    kg_st = stm_metric_kg_error(A.num_vertices, A.num_frames, A.xyz, B.xyz, &kg);
    max_st = stm_metric_max_error(A.num_vertices, A.num_frames, A.xyz, B.xyz, &max_abs, &diag);
    if (sc)
        sted_st = stm_metric_sted(A.num_vertices, A.num_frames, A.xyz, B.xyz, sc->num_cells,
                                  sc->types, sc->offsets, sc->conn, NULL, &sted, &sted_s,
                                  &sted_t);
    if (kg_st != STM_OK)
        kg = NAN;
    if (max_st != STM_OK)
        max_abs = diag = NAN;
    if (!sc || sted_st != STM_OK)
        sted = sted_s = sted_t = NAN;

    if (json) {
        FILE *o = stdout;
        fputs("{\n  \"reference\": ", o);
        json_string(o, inputs[0]);
        fputs(",\n  \"test\": ", o);
        json_string(o, inputs[1]);
        fprintf(o, ",\n  \"vertices\": %lu,\n  \"frames\": %llu", (unsigned long)A.num_vertices,
                (unsigned long long)A.num_frames);
        fputs(",\n  \"kg_percent\": ", o);
        json_number(o, kg);
        fputs(",\n  \"sted\": ", o);
        json_number(o, sted);
        fputs(",\n  \"sted_spatial\": ", o);
        json_number(o, sted_s);
        fputs(",\n  \"sted_temporal\": ", o);
        json_number(o, sted_t);
        fputs(",\n  \"sted_edges_from\": ", o);
        if (sted_source)
            json_string(o, sted_source);
        else
            fputs("null", o);
        fputs(",\n  \"max_abs_error\": ", o);
        json_number(o, max_abs);
        fputs(",\n  \"bbox_diagonal\": ", o);
        json_number(o, diag);
        fputs(",\n  \"max_rel_error\": ", o);
        json_number(o, diag > 0 ? max_abs / diag : NAN);
        fputs("\n}\n", o);
    } else {
        printf("reference:  %s\n", inputs[0]);
        printf("test:       %s\n", inputs[1]);
        printf("vertices:   %lu, frames: %llu\n", (unsigned long)A.num_vertices,
               (unsigned long long)A.num_frames);
        if (kg_st == STM_OK)
            printf("KG error:   %.6g %%\n", kg);
        else if (kg_st == STM_ERROR_INVALID_ARGUMENT)
            printf("KG error:   undefined (the reference never leaves its frame centroids)\n");
        else
            printf("KG error:   unavailable (%s)\n", stm_status_string(kg_st));
        if (!sc)
            printf("STED:       unavailable (no cells: give --mesh REST.obj)\n");
        else if (sted_st != STM_OK)
            printf("STED:       unavailable (%s)\n", stm_status_string(sted_st));
        else
            printf("STED:       %.6g (spatial %.6g, temporal %.6g; edges from %s)\n", sted,
                   sted_s, sted_t, sted_source);
        if (max_st == STM_OK)
            printf("max error:  %.6g (%.6g of the bbox diagonal %.6g)\n", max_abs,
                   diag > 0 ? max_abs / diag : 0.0, diag);
        else
            printf("max error:  unavailable (%s)\n", stm_status_string(max_st));
    }

out:
    animation_free(&A);
    animation_free(&B);
    cells_free(&mesh_cells);
    stm_aio_mesh_free(&mesh);
    return rc;
}

/* ---------------------------------------------------------------------------------
 * main
 * ------------------------------------------------------------------------------ */

static int show_help_for(const char *command)
{
    if (strcmp(command, "encode") == 0)
        print_encode_help(stdout);
    else if (strcmp(command, "decode") == 0)
        print_decode_help(stdout);
    else if (strcmp(command, "info") == 0)
        print_info_help(stdout);
    else if (strcmp(command, "compare") == 0)
        print_compare_help(stdout);
    else if (strcmp(command, "help") == 0 || strcmp(command, "--help") == 0 ||
             strcmp(command, "-h") == 0)
        print_main_help(stdout);
    else
        return report(EXIT_USAGE, "unknown command '%s' (see 'stm help')", command);
    return 0;
}

/*
 * libstm's LAPACK and BLAS calls work on small matrices (frames x frames, a few
 * thousand rows), where a multi-threaded OpenBLAS spends more time waking and
 * spinning its threads than computing (samba encode, 2 cores: 0.45-2 s instead of
 * 0.38 s).  The library cannot change that (it would be global state); the tool is an
 * application and asks OpenBLAS, when it is the BLAS in use, for one thread unless the
 * user chose a count through OPENBLAS_NUM_THREADS or OMP_NUM_THREADS.  libstm's own
 * threads (--threads) are separate.
 */
static void prefer_single_threaded_blas(void)
{
    void *sym;
    void (*set_threads)(int);
    if (getenv("OPENBLAS_NUM_THREADS") || getenv("OMP_NUM_THREADS"))
        return;
    sym = dlsym(RTLD_DEFAULT, "openblas_set_num_threads");
    if (!sym)
        return;
    memcpy(&set_threads, &sym, sizeof(set_threads)); /* object to function pointer */
    set_threads(1);
}

int main(int argc, char **argv)
{
    const char *cmd;
    prefer_single_threaded_blas();
    if (argc < 2)
        return report(EXIT_USAGE, "no command given (see 'stm help')");
    cmd = argv[1];
    if (strcmp(cmd, "--version") == 0 || strcmp(cmd, "-V") == 0 ||
        strcmp(cmd, "version") == 0) {
        printf("stm %d.%d.%d (libstm %s, .stm format %d.%d)\n", STM_VERSION_MAJOR,
               STM_VERSION_MINOR, STM_VERSION_PATCH, stm_version_string(),
               STM_FORMAT_VERSION_MAJOR, STM_FORMAT_VERSION_MINOR);
        if (stm_version_number() != STM_VERSION_NUMBER)
            warn("built against libstm %d.%d.%d but running with %s", STM_VERSION_MAJOR,
                 STM_VERSION_MINOR, STM_VERSION_PATCH, stm_version_string());
        return 0;
    }
    if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0) {
        print_main_help(stdout);
        return 0;
    }
    if (strcmp(cmd, "help") == 0) {
        if (argc > 2)
            return show_help_for(argv[2]);
        print_main_help(stdout);
        return 0;
    }
    if (strcmp(cmd, "encode") == 0)
        return cmd_encode(argc - 2, argv + 2);
    if (strcmp(cmd, "decode") == 0)
        return cmd_decode(argc - 2, argv + 2);
    if (strcmp(cmd, "info") == 0)
        return cmd_info(argc - 2, argv + 2);
    if (strcmp(cmd, "compare") == 0)
        return cmd_compare(argc - 2, argv + 2);
    if (cmd[0] == '-')
        return report(EXIT_USAGE, "unknown option %s (see 'stm help')", cmd);
    return report(EXIT_USAGE, "unknown command '%s' (see 'stm help')", cmd);
}
