/*
 * cmd_decode.c - `stm decode`: a .stm file, or one frame of it, to a PC2 cache, a
 * directory of OBJ frames or one OBJ file.
 */
#include "cli_common.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void print_decode_help(FILE *out)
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
            "frames.  Point and cell arrays (format 1.3) are not written to PC2 or OBJ:\n"
            "a warning names them (pystm, ParaView and pvd2stm read them).\n"
            "\n"
            "options:\n"
            "  -o, --output PATH   output\n"
            "  --frame T           decode only frame T (counted from 0)\n"
            "  --threads N         worker threads of the decoder (default 1): the vertex\n"
            "                      groups of a segment and the frames of a batch in\n"
            "                      parallel; the frames are the same bit for bit\n"
            "  --quiet             no progress line\n");
}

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

typedef struct decode_options {
    const char *input, *output;
    const char *frame_arg; /* --frame as given; NULL: every frame */
    uint64_t first;        /* the frame of --frame, else 0 */
    uint64_t threads;      /* --threads, default 1 */
    int quiet;
    int help_shown;        /* --help: the help is printed, nothing else is done */
} decode_options;

/* One decoding: the file, the frames to write, and the writer. */
typedef struct decode_job {
    stm_decoder *dec;
    output_kind kind;
    uint32_t num_vertices;
    uint64_t num_frames;        /* every readable frame of the file */
    uint64_t first, count;      /* the frames written */
    double *times;              /* the times of every frame */
    cells c;                    /* the cells, for OBJ outputs */
    stm_aio_pc2_writer *pw;     /* a PC2 output */
    stm_aio_obj_dir_writer *dw; /* a directory of OBJ frames; neither: one OBJ file */
} decode_job;

/* The whole command line; 0 with o->help_shown after --help. */
static int parse_decode_args(int argc, char **argv, decode_options *o)
{
    args a;
    int rc;
    memset(o, 0, sizeof *o);
    o->threads = 1;
    args_init(&a, "decode", argc, argv);
    while (args_next(&a)) {
        if (a.positional) {
            if (o->input)
                return report(EXIT_USAGE, "decode: one input expected, got '%s' and '%s'",
                              o->input, a.positional);
            o->input = a.positional;
        } else if (args_is(&a, "--help", "-h")) {
            print_decode_help(stdout);
            o->help_shown = 1;
            return 0;
        } else if (args_is(&a, "--quiet", "-q")) {
            if ((rc = reject_inline_value(&a)) != 0)
                return rc;
            o->quiet = 1;
        } else if (args_is(&a, "--output", "-o")) {
            if (!(o->output = args_value(&a)))
                return EXIT_USAGE;
        } else if (args_is(&a, "--threads", NULL)) {
            const char *v = args_value(&a);
            if (!v)
                return EXIT_USAGE;
            if (!parse_u64(v, &o->threads) || o->threads < 1 || o->threads > 256)
                return report(EXIT_USAGE, "decode: --threads expects a thread count from 1 "
                                          "to 256, not '%s'",
                              v);
        } else if (args_is(&a, "--frame", NULL)) {
            if (!(o->frame_arg = args_value(&a)))
                return EXIT_USAGE;
            if (!parse_u64(o->frame_arg, &o->first))
                return report(EXIT_USAGE, "decode: --frame expects a frame number (from 0), "
                                          "not '%s'",
                              o->frame_arg);
        } else {
            return unknown_option(&a);
        }
    }
    if (!o->input)
        return report(EXIT_USAGE, "decode: no input given (see 'stm decode --help')");
    if (!o->output)
        return report(EXIT_USAGE, "decode: no output given: use -o OUT.pc2 or -o DIR/");
    return 0;
}

/* The frames to write: --frame's one, or all; an .obj output holds one frame only. */
static int choose_frames(const decode_options *o, decode_job *job)
{
    uint64_t F = job->num_frames;
    job->first = o->first;
    if (o->frame_arg) {
        if (job->first >= F)
            return report(EXIT_USAGE, "decode: --frame %llu is out of range (%s has frames 0 "
                                      "to %llu)",
                          (unsigned long long)job->first, o->input,
                          (unsigned long long)(F - 1));
        job->count = 1;
    } else {
        job->count = F;
    }
    if (job->kind == OUT_OBJ_FILE && job->count != 1)
        return report(EXIT_USAGE, "decode: an .obj output holds one frame: add --frame T, or "
                                  "give a directory (%s/) for every frame",
                      o->output);
    return 0;
}

/* Open the .stm file, choose the frames, and read the frame times and (for OBJ
 * outputs) the cells. */
/* PC2 and OBJ hold positions (and OBJ faces) only: a file's arrays are named, never
 * left out in silence. */
static void warn_arrays_left(const char *input, const stm_decoder *dec)
{
    uint32_t n = stm_decoder_num_arrays(dec), i;
    char names[256];
    size_t used = 0;
    if (!n)
        return;
    names[0] = 0;
    for (i = 0; i < n && used + 8 < sizeof names; i++) {
        stm_array_info info;
        int k;
        if (stm_decoder_array_info(dec, i, &info) != STM_OK)
            continue;
        k = snprintf(names + used, sizeof names - used, "%s%s", i ? ", " : "", info.name);
        used = k > 0 && (size_t)k < sizeof names - used ? used + (size_t)k : sizeof names - 1;
    }
    warning("%s holds %lu point/cell arrays (%s%s) that PC2 and OBJ cannot hold: they are not "
            "written; read them with pystm (Reader.point_data, Reader.cell_data), ParaView or "
            "pvd2stm",
            input, (unsigned long)n, names, i < n ? ", ..." : "");
}

static int open_decode_input(const decode_options *o, decode_job *job)
{
    stm_status st;
    int rc;
    if ((rc = open_decoder(o->input, &job->dec)) != 0)
        return rc;
    stm_decoder_set_threads(job->dec, (uint32_t)o->threads); /* 1..256: cannot fail */
    job->num_vertices = stm_decoder_num_vertices(job->dec);
    job->num_frames = stm_decoder_num_frames(job->dec);
    if (stm_decoder_is_truncated(job->dec))
        warning("%s is truncated (no valid index): decoding its %llu complete frames",
                o->input, (unsigned long long)job->num_frames);
    if (job->num_frames == 0)
        return report(EXIT_DATA, "%s holds no complete frame", o->input);
    warn_arrays_left(o->input, job->dec);
    if ((rc = choose_frames(o, job)) != 0)
        return rc;
    /* Before any buffer is sized from the header's vertex count. */
    if ((rc = check_segments(job->dec, o->input, job->first, job->count)) != 0)
        return rc;
    job->times = (double *)malloc((size_t)job->num_frames * sizeof(double));
    if (!job->times)
        return report(EXIT_DATA, "out of memory");
    st = stm_decoder_get_times(job->dec, job->times);
    if (st != STM_OK)
        return report(EXIT_DATA, "%s: %s", o->input,
                      detail_or_status(stm_decoder_error_detail(job->dec), st));
    if (job->kind != OUT_PC2 && !cells_from_decoder(&job->c, job->dec))
        return report(EXIT_DATA, "%s: cannot read the cells: %s", o->input,
                      detail_or_status(stm_decoder_error_detail(job->dec), STM_ERROR_OUT_OF_MEMORY));
    return 0;
}

/* The PC2 writer.  PC2 stores start + i * rate: take the rate over the whole file,
 * and warn when the times written are not evenly spaced. */
static int open_pc2_output(const decode_options *o, decode_job *job)
{
    const double *times = job->times;
    uint64_t F = job->num_frames, i;
    double start_d = times[job->first];
    double rate_d = F > 1 ? (times[F - 1] - times[0]) / (double)(F - 1) : 1.0;
    float start, rate;
    double worst = 0;
    char err[1024];
    /* The writer refuses a start or rate outside float32 (which the PC2 reader would
     * refuse), so they are rounded to float only once it has taken them. */
    if (stm_aio_pc2_writer_open(&job->pw, o->output, job->num_vertices, job->count, start_d,
                                rate_d, err, sizeof err) != STM_AIO_OK)
        return report(EXIT_DATA, "%s", err);
    interrupt_set_file(stm_aio_pc2_writer_temporary_path(job->pw));
    start = (float)start_d;
    rate = (float)rate_d;
    for (i = 0; i < job->count; ++i) {
        double expect = (double)start + (double)i * (double)rate;
        double d = fabs(times[job->first + i] - expect);
        if (d > worst)
            worst = d;
    }
    if (worst > 1e-4 * (fabs((double)rate) > 1 ? fabs((double)rate) : 1.0))
        warning("the frame times of %s are not evenly spaced; PC2 stores start %g and "
                "rate %g (off by up to %g)",
                o->input, (double)start, (double)rate, worst);
    return 0;
}

/* The writer of the output: PC2, a directory of OBJ frames, or none (one OBJ file is
 * written at once).  Its temporary output is named to the interruption handler with
 * the signals held, so that none comes between its creation and its naming. */
static int open_output(const decode_options *o, decode_job *job)
{
    char err[1024];
    int rc = 0;
    interrupt_hold();
    if (job->kind == OUT_PC2)
        rc = open_pc2_output(o, job);
    else if (job->kind == OUT_OBJ_DIR &&
             stm_aio_obj_dir_writer_open(&job->dw, o->output, job->num_vertices,
                                         job->c.num_cells, job->c.types, job->c.offsets,
                                         job->c.conn, job->first, err,
                                         sizeof err) != STM_AIO_OK)
        rc = report(EXIT_DATA, "%s", err);
    interrupt_set_dir_writer(job->dw);
    interrupt_release();
    return rc;
}

/* Hand n decoded frames to the writer (or write the one OBJ file). */
static stm_aio_status write_frames(const decode_options *o, decode_job *job,
                                   const float *buf, uint64_t n, char *err, size_t err_size)
{
    const cells *c = &job->c;
    stm_aio_status st;
    if (job->pw)
        return stm_aio_pc2_writer_write(job->pw, buf, (size_t)n, err, err_size);
    if (job->dw)
        return stm_aio_obj_dir_writer_write(job->dw, buf, (size_t)n, err, err_size);
    /* One frame, written and renamed at once: the signals wait until it is done (its
     * temporary file is the writer's own, unknown here). */
    interrupt_hold();
    st = stm_aio_write_obj(o->output, job->num_vertices, buf, c->num_cells, c->types,
                           c->offsets, c->conn, err, err_size);
    interrupt_release();
    return st;
}

/* Decode the frames batch by batch and write them. */
static int decode_all_frames(const decode_options *o, decode_job *job)
{
    size_t batch = batch_frames(job->num_vertices);
    float *buf = (float *)malloc(batch * (size_t)job->num_vertices * 3 * sizeof(float));
    uint64_t done = 0, first = job->first;
    progress prog;
    char err[1024];
    int rc = 0;
    if (!buf) { /* one frame at a time, then, or say what one frame needs */
        batch = 1;
        buf = alloc_frames_or_report(1, job->num_vertices, NULL);
        if (!buf)
            return EXIT_DATA;
    }
    progress_init(&prog, "decoding", job->count, o->quiet);
    while (rc == 0 && done < job->count) {
        uint64_t n = job->count - done < batch ? job->count - done : batch;
        stm_status st = stm_decoder_read_frames(job->dec, first + done, n, buf);
        if (st != STM_OK) {
            progress_end(&prog);
            rc = report(EXIT_DATA, "%s: frames %llu..%llu: %s", o->input,
                        (unsigned long long)(first + done),
                        (unsigned long long)(first + done + n - 1),
                        detail_or_status(stm_decoder_error_detail(job->dec), st));
        } else if (write_frames(o, job, buf, n, err, sizeof err) != STM_AIO_OK) {
            progress_end(&prog);
            rc = report(EXIT_DATA, "%s", err);
        } else {
            done += n;
            progress_update(&prog, done);
        }
    }
    progress_end(&prog);
    free(buf);
    return rc;
}

/* Close the writer, which renames its output into place. */
static int close_output(decode_job *job)
{
    stm_aio_status ws = STM_AIO_OK;
    char err[1024];
    /* Held: the handler must not remove what close renames, nor see a freed writer.
     * A signal that came meanwhile is handled at release, with a complete output. */
    interrupt_hold();
    interrupt_set_dir_writer(NULL);
    if (job->pw) {
        ws = stm_aio_pc2_writer_close(job->pw, err, sizeof err);
        job->pw = NULL;
    } else if (job->dw) {
        ws = stm_aio_obj_dir_writer_close(job->dw, err, sizeof err);
        job->dw = NULL;
    }
    interrupt_set_file(NULL);
    interrupt_release();
    if (ws != STM_AIO_OK)
        return report(EXIT_DATA, "%s", err);
    return 0;
}

/* After a failure: remove the temporary output (held, as close). */
static void abort_output(decode_job *job)
{
    interrupt_hold();
    interrupt_set_dir_writer(NULL);
    stm_aio_pc2_writer_abort(job->pw);
    stm_aio_obj_dir_writer_abort(job->dw);
    job->pw = NULL;
    job->dw = NULL;
    interrupt_set_file(NULL);
    interrupt_release();
}

int cmd_decode(int argc, char **argv)
{
    decode_options o;
    decode_job job;
    int rc;

    memset(&job, 0, sizeof job);
    rc = parse_decode_args(argc, argv, &o);
    if (rc != 0 || o.help_shown)
        return rc;
    /* The rename at the end would replace the input. */
    if (same_file(o.output, o.input))
        return report(EXIT_USAGE, "decode: the output %s is the input %s (refusing to "
                                  "replace it)",
                      o.output, o.input);
    job.kind = classify_output(o.output);
    if (job.kind == OUT_UNKNOWN)
        return report(EXIT_USAGE, "decode: cannot tell the output format of '%s' (use .pc2, "
                                  ".obj with --frame, or a directory ending in '/')",
                      o.output);
    interrupt_install();
    rc = open_decode_input(&o, &job);
    if (rc == 0)
        rc = open_output(&o, &job);
    if (rc == 0)
        rc = decode_all_frames(&o, &job);
    if (rc == 0)
        rc = close_output(&job);
    if (rc == 0 && o.frame_arg)
        printf("decoded %s frame %llu -> %s\n", o.input, (unsigned long long)job.first,
               o.output);
    else if (rc == 0)
        printf("decoded %s -> %s: %llu frames, %lu vertices\n", o.input, o.output,
               (unsigned long long)job.count, (unsigned long)job.num_vertices);
    abort_output(&job);
    stm_decoder_free(job.dec);
    cells_free(&job.c);
    free(job.times);
    return rc;
}
