/*
 * cmd_encode.c - `stm encode`: a PC2/MDD cache (with the faces of --mesh) or a
 * sequence of OBJ frames, read batch by batch and pushed to the streaming encoder.
 */
#include "cli_common.h"
#include "cli_blas.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
    {"--target-kg", STM_PARAM_TARGET_KG, "X",
     "trajectory codec: target KG error, percent (0 = the visual default)"},
    {"--target-motion", STM_PARAM_TARGET_MOTION, "X",
     "trajectory codec, KG target or the default: target motion error, percent (0 = none)"},
    {"--target-sted", STM_PARAM_TARGET_STED, "X", "trajectory codec: target STED (a fraction)"},
    {"--target-normal", STM_PARAM_TARGET_NORMAL, "DEG",
     "trajectory codec: mean vertex-normal error, degrees (0 = the default's, 1)"},
    {"--target-normal-p95", STM_PARAM_TARGET_NORMAL_P95, "DEG",
     "the same for its 95th percentile (0 = the default's, 3)"},
    {"--step", STM_PARAM_STEP, "D", "trajectory codec: fixed step (0 = rate control)"},
    {"--max-error", STM_PARAM_MAX_ERROR, "E", "trajectory codec: bound on every coordinate"},
    {"--long-block", STM_PARAM_LONG_BLOCK_FRAMES, "N", "frames per block in long mode"},
    {"--buffer-mb", STM_PARAM_BUFFER_MB, "N", "memory budget of the long-block buffer, MiB"},
    {"--quant-bits", STM_PARAM_QUANT_BITS, "N", "0 = float32 payload; 8..24 = quantized"},
    {"--block", STM_PARAM_BLOCK_FRAMES, "N", "frames per block in fixed mode"},
    {"--threads", STM_PARAM_THREADS, "N", "worker threads of the encoder"},
    {"--zlib-level", STM_PARAM_ZLIB_LEVEL, "N", "zlib level of the payload (Eq. 6)"},
    {"--reorder", STM_PARAM_REORDER, "N",
     "order of vertices and cells: 0 as given; 1 the file's\n"
     "                         own (a traversal: about 2 bits per triangle for the\n"
     "                         connectivity, format 1.4); 2 the same, and the input ids\n"
     "                         kept as the arrays stm_original_point_ids and\n"
     "                         stm_original_cell_ids"},
};
#define NUM_PARAM_FLAGS (sizeof param_flags / sizeof param_flags[0])

void print_encode_help(FILE *out)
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
            "By default the file looks like the original: every segment of the trajectory\n"
            "codec, as decoded, has STED at most 0.01, vertex normals within 1 degree on\n"
            "average and 3 degrees at the 95th percentile, a KG error at most 0.5 %% and the\n"
            "motion error within --target-motion (STED needs edges, the normals faces; a\n"
            "point cloud gets KG and motion alone).  The encoder checks each promise on what\n"
            "it wrote: a miss is a warning and exit status 3.  --target-kg, --target-sted,\n"
            "--step and --max-error[-rel] replace it (0.5.0's default was --target-kg 0.5:\n"
            "smaller files whose shading is visibly rough).\n"
            "\n"
            "options:\n"
            "  -o, --output OUT.stm   output file (written as a temporary\n"
            "                         OUT.stm.XXXXXXXX.partial, renamed when complete)\n"
            "  --mesh REST.obj        faces of a PC2/MDD input\n"
            "  --codec trajectory|paper|quantized\n"
            "                         payload: trajectory (the default: trajectory PCA, tied\n"
            "                         quantization, spatial prediction, range coding;\n"
            "                         docs/codec.md; 'libstm' is its former name), paper\n"
            "                         (float32 PCA + zlib, Section 4.4) or quantized (the\n"
            "                         same, --quant-bits, default 16)\n"
            "  --mode long|adaptive|fixed\n"
            "                         segmentation: long blocks (the default, best for the\n"
            "                         trajectory codec), adaptive (Sections 4.1-4.5) or fixed\n"
            "                         blocks of --block frames (Section 5.3.1); the paper's\n"
            "                         pipeline is --codec paper --mode adaptive\n"
            "  --max-error-rel X      trajectory codec: --max-error as a fraction of the\n"
            "                         bounding-box diagonal of the whole input (read once\n"
            "                         first; recorded as the file's reference extent)\n");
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
    fprintf(out, "  --accept-miss          a file that misses a target (KG, motion, bound, STED,\n"
                 "                         normals) is kept with a warning and exit status 0\n"
                 "                         (else 3)\n");
}

/* The bounding-box diagonal of every frame of an animation file (a separate pass). */
static int animation_diagonal(const char *path, double *diag)
{
    stm_aio_reader *r = NULL;
    double box[6] = {HUGE_VAL, HUGE_VAL, HUGE_VAL, -HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    uint32_t V;
    size_t batch, got = 0;
    uint64_t F, done = 0;
    float *buf;
    char err[1024];
    int rc;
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
    *diag = 0;
    while (done < F) {
        if (stm_aio_reader_read(r, buf, batch, &got, err, sizeof err) != STM_AIO_OK || !got) {
            free(buf);
            stm_aio_reader_close(r);
            return report(EXIT_DATA, "%s", err[0] ? err : "the input ended early");
        }
        if (stm_metric_bbox(V, got, buf, box, diag) != STM_OK) {
            free(buf);
            stm_aio_reader_close(r);
            return report(EXIT_DATA, "%s: a coordinate in frames %llu..%llu is not finite",
                          path, (unsigned long long)done,
                          (unsigned long long)(done + got - 1));
        }
        done += got;
    }
    free(buf);
    stm_aio_reader_close(r);
    return 0;
}

/* What the command line asks for besides the encoder parameters, which are set on the
 * encoder as they are parsed (the library checks each one in command-line order). */
typedef struct encode_options {
    const char *input, *output, *mesh_path;
    int quiet;
    int accept_miss;      /* --accept-miss: a missed target is a warning, exit 0 */
    int help_shown;       /* --help: the help is printed, nothing else is done */
    double max_error_rel; /* 0 when not given */
} encode_options;

/* The input being encoded. */
typedef struct encode_input {
    stm_aio_reader *reader;
    stm_aio_mesh mesh;         /* the --mesh of a PC2/MDD input */
    const stm_aio_mesh *faces; /* &mesh, or the first frame of OBJ frames */
    uint32_t num_vertices;
    uint64_t num_frames;
    int use_times;             /* pass the file's frame times to the encoder */
} encode_input;

/* Set one encoder parameter given on the command line as `flag text`. */
static int set_param(stm_encoder *enc, const char *flag, const char *text, stm_param param,
                     double value)
{
    stm_status st = stm_encoder_set_param(enc, param, value);
    if (st != STM_OK)
        return report(EXIT_USAGE, "encode: %s %s: %s", flag, text,
                      detail_or_status(stm_encoder_error_detail(enc), st));
    return 0;
}

/* --codec NAME: the names of stm_codec_name(), and 'libstm', the trajectory codec's
 * former name. */
static int set_codec(stm_encoder *enc, const char *v)
{
    int id;
    if (strcmp(v, "libstm") == 0)
        return set_param(enc, "--codec", v, STM_PARAM_CODEC, STM_CODEC_TRAJECTORY);
    for (id = STM_CODEC_PAPER; id <= STM_CODEC_TRAJECTORY; id++)
        if (strcmp(v, stm_codec_name((stm_codec)id)) == 0)
            return set_param(enc, "--codec", v, STM_PARAM_CODEC, id);
    return report(EXIT_USAGE, "encode: --codec must be 'trajectory', 'paper' or 'quantized', "
                              "not '%s'",
                  v);
}

/* --mode NAME: the names of stm_mode_name(). */
static int set_mode(stm_encoder *enc, const char *v)
{
    int id;
    for (id = STM_MODE_FIXED; id <= STM_MODE_LONG; id++)
        if (strcmp(v, stm_mode_name((stm_mode)id)) == 0)
            return set_param(enc, "--mode", v, STM_PARAM_MODE, id);
    return report(EXIT_USAGE, "encode: --mode must be 'long', 'adaptive' or 'fixed', not '%s'",
                  v);
}

/* One of the numeric parameter flags of param_flags, or an unknown option. */
static int set_param_flag(stm_encoder *enc, args *a)
{
    const param_flag *pf = NULL;
    const char *v;
    double value;
    size_t k;
    for (k = 0; k < NUM_PARAM_FLAGS; ++k)
        if (args_is(a, param_flags[k].flag, NULL))
            pf = &param_flags[k];
    if (!pf)
        return unknown_option(a);
    if (!(v = args_value(a)))
        return EXIT_USAGE;
    if (!parse_number(v, &value))
        return report(EXIT_USAGE, "encode: %s expects a number, not '%s'", pf->flag, v);
    return set_param(enc, pf->flag, v, pf->param, value);
}

/* The current option, one that takes a value: sets the parameter on `enc` or the
 * field of `o`. */
static int parse_encode_option(args *a, stm_encoder *enc, encode_options *o)
{
    const char *v;
    if (args_is(a, "--output", "-o")) {
        o->output = args_value(a);
        return o->output ? 0 : EXIT_USAGE;
    }
    if (args_is(a, "--mesh", NULL)) {
        o->mesh_path = args_value(a);
        return o->mesh_path ? 0 : EXIT_USAGE;
    }
    if (args_is(a, "--codec", NULL)) {
        v = args_value(a);
        return v ? set_codec(enc, v) : EXIT_USAGE;
    }
    if (args_is(a, "--mode", NULL)) {
        v = args_value(a);
        return v ? set_mode(enc, v) : EXIT_USAGE;
    }
    if (args_is(a, "--max-error-rel", NULL)) {
        if (!(v = args_value(a)))
            return EXIT_USAGE;
        if (!parse_number(v, &o->max_error_rel) ||
            !(o->max_error_rel > 0 && o->max_error_rel <= 1))
            return report(EXIT_USAGE, "encode: --max-error-rel expects a number in (0, 1], "
                                      "not '%s'",
                          v);
        return 0;
    }
    return set_param_flag(enc, a);
}

/* The whole command line; 0 with o->help_shown after --help. */
static int parse_encode_args(int argc, char **argv, stm_encoder *enc, encode_options *o)
{
    args a;
    int rc;
    memset(o, 0, sizeof *o);
    args_init(&a, "encode", argc, argv);
    while (args_next(&a)) {
        if (a.positional) {
            if (o->input)
                return report(EXIT_USAGE, "encode: one input expected, got '%s' and '%s'",
                              o->input, a.positional);
            o->input = a.positional;
        } else if (args_is(&a, "--help", "-h")) {
            print_encode_help(stdout);
            o->help_shown = 1;
            return 0;
        } else if (args_is(&a, "--quiet", "-q")) {
            if ((rc = reject_inline_value(&a)) != 0)
                return rc;
            o->quiet = 1;
        } else if (args_is(&a, "--accept-miss", NULL)) {
            if ((rc = reject_inline_value(&a)) != 0)
                return rc;
            o->accept_miss = 1;
        } else if ((rc = parse_encode_option(&a, enc, o)) != 0) {
            return rc;
        }
    }
    if (!o->input)
        return report(EXIT_USAGE, "encode: no input given (see 'stm encode --help')");
    if (!o->output)
        return report(EXIT_USAGE, "encode: no output given: use -o OUT.stm");
    return 0;
}

/* Open the input and find its faces: an OBJ sequence's own, or those of --mesh. */
static int open_encode_input(const encode_options *o, encode_input *in)
{
    char err[1024];
    int rc;
    if ((rc = open_animation(o->input, &in->reader)) != 0)
        return rc;
    in->num_vertices = stm_aio_reader_num_vertices(in->reader);
    in->num_frames = stm_aio_reader_num_frames(in->reader);
    if (stm_aio_reader_format(in->reader) == STM_AIO_FORMAT_OBJ_SEQUENCE) {
        if (o->mesh_path)
            return report(EXIT_USAGE, "encode: --mesh is for PC2/MDD inputs; the OBJ frames "
                                      "of %s carry their own faces",
                          o->input);
        in->faces = stm_aio_reader_mesh(in->reader);
    } else {
        if (!o->mesh_path)
            return report(EXIT_USAGE, "encode: %s holds no faces: give the rest mesh with "
                                      "--mesh REST.obj",
                          o->input);
        if (is_directory(o->mesh_path))
            return report(EXIT_DATA, "encode: --mesh %s is a directory, not an OBJ file (the "
                                     "rest mesh REST.obj)",
                          o->mesh_path);
        if (stm_aio_read_obj(o->mesh_path, &in->mesh, err, sizeof err) != STM_AIO_OK)
            return report(EXIT_DATA, "%s", err);
        if (in->mesh.num_vertices != in->num_vertices)
            return report(EXIT_DATA, "the mesh %s has %lu vertices but %s has %lu",
                          o->mesh_path, (unsigned long)in->mesh.num_vertices, o->input,
                          (unsigned long)in->num_vertices);
        in->faces = &in->mesh;
    }
    if (in->num_frames == 0)
        return report(EXIT_DATA, "%s holds no frame", o->input);
    return 0;
}

/* The output must not be an input: the rename at the end would replace it.  Before
 * opening anything, the input and the mesh as given; once the input is open, each file
 * it reads (the frames of a directory or a glob). */
static int refuse_output_is_input(const encode_options *o, const stm_aio_reader *reader)
{
    size_t k, n = stm_aio_reader_num_files(reader);
    if (!reader && same_file(o->output, o->input))
        return report(EXIT_USAGE, "encode: the output %s is the input %s (refusing to "
                                  "replace it)",
                      o->output, o->input);
    if (!reader && o->mesh_path && same_file(o->output, o->mesh_path))
        return report(EXIT_USAGE, "encode: the output %s is the mesh %s (refusing to "
                                  "replace it)",
                      o->output, o->mesh_path);
    for (k = 0; k < n; ++k)
        if (same_file(o->output, stm_aio_reader_file(reader, k)))
            return report(EXIT_USAGE, "encode: the output %s is the input frame %s "
                                      "(refusing to replace it)",
                          o->output, stm_aio_reader_file(reader, k));
    return 0;
}

/* Frame times: the file's own, when it has them and they increase strictly. */
static int use_file_times(stm_aio_reader *reader, const char *input)
{
    uint64_t F = stm_aio_reader_num_frames(reader), f;
    int use_times;
    if (!stm_aio_reader_has_times(reader))
        return 0;
    use_times = 1;
    for (f = 1; f < F && use_times; ++f)
        if (!(stm_aio_reader_frame_time(reader, f) > stm_aio_reader_frame_time(reader, f - 1)))
            use_times = 0;
    if (!use_times)
        warning("the frame times of %s do not increase (frame %llu: %g after %g); using "
                "0, 1, 2, ... instead",
                input, (unsigned long long)(f - 1), stm_aio_reader_frame_time(reader, f - 1),
                stm_aio_reader_frame_time(reader, f - 2));
    return use_times;
}

/* --max-error-rel: relative to the whole input's bounding box, so one pass over the
 * frames first; its diagonal is declared as the reference extent (stm.h). */
static int set_max_error_rel(stm_encoder *enc, const char *input, double max_error_rel)
{
    double diag = 0;
    stm_status st;
    int rc;
    if ((rc = animation_diagonal(input, &diag)) != 0)
        return rc;
    if (!(diag > 0))
        return report(EXIT_DATA, "encode: --max-error-rel %g of the diagonal %g: the bound "
                                 "is 0 (every frame is one point)",
                      max_error_rel, diag);
    st = stm_encoder_set_param(enc, STM_PARAM_REFERENCE_EXTENT, diag);
    if (st == STM_OK)
        st = stm_encoder_set_param(enc, STM_PARAM_MAX_ERROR_REL, max_error_rel);
    if (st != STM_OK)
        return report(EXIT_DATA, "encode: --max-error-rel %g of the diagonal %g: %s",
                      max_error_rel, diag, detail_or_status(stm_encoder_error_detail(enc), st));
    return 0;
}

/* Read the input batch by batch and push every frame to the encoder. */
static int push_all_frames(stm_encoder *enc, encode_input *in, const encode_options *o,
                           float *buf, double *times, size_t batch)
{
    uint64_t F = in->num_frames, done = 0;
    progress prog;
    char err[1024];
    stm_status st;
    progress_init(&prog, "encoding", F, o->quiet);
    while (done < F) {
        size_t got = 0, i;
        if (stm_aio_reader_read(in->reader, buf, batch, &got, err, sizeof err) != STM_AIO_OK) {
            progress_end(&prog);
            return report(EXIT_DATA, "%s", err);
        }
        if (got == 0)
            break;
        for (i = 0; i < got; ++i)
            times[i] = stm_aio_reader_frame_time(in->reader, done + i);
        st = stm_encoder_push_frames(enc, buf, got, in->use_times ? times : NULL);
        if (st != STM_OK) {
            progress_end(&prog);
            return report(EXIT_DATA, "encoding frames %llu..%llu: %s",
                          (unsigned long long)done, (unsigned long long)(done + got - 1),
                          detail_or_status(stm_encoder_error_detail(enc), st));
        }
        done += got;
        progress_update(&prog, done);
    }
    progress_end(&prog);
    if (done != F)
        return report(EXIT_DATA, "%s: read %llu of %llu frames", o->input,
                      (unsigned long long)done, (unsigned long long)F);
    return 0;
}

/* Open the output, and name its temporary file to the interruption handler; with the
 * signals held, so that none comes between its creation and its naming.  The name
 * changes only at open and at finish or free (stm.h). */
static stm_status open_output(stm_encoder *enc, const char *output)
{
    stm_status st;
    interrupt_hold();
    st = stm_encoder_open_file(enc, output);
    if (st == STM_OK)
        interrupt_set_file(stm_encoder_temporary_path(enc));
    interrupt_release();
    return st;
}

/* Give the encoder the faces, the batch buffers and the output, push the frames,
 * finish, and print the summary line. */
static int run_encoder(stm_encoder *enc, encode_input *in, const encode_options *o)
{
    uint32_t V = in->num_vertices;
    size_t batch = batch_frames(V);
    float *buf = NULL;
    double *times = NULL, t0;
    stm_status st;
    int rc = 0;
    st = stm_encoder_set_mesh(enc, V, in->faces->num_cells, in->faces->cell_types,
                              in->faces->cell_offsets, in->faces->connectivity);
    if (st != STM_OK)
        return report(EXIT_DATA, "%s: %s", o->mesh_path ? o->mesh_path : o->input,
                      detail_or_status(stm_encoder_error_detail(enc), st));
    buf = (float *)malloc(batch * (size_t)V * 3 * sizeof(float));
    times = (double *)malloc(batch * sizeof(double));
    if (!buf || !times) {
        rc = report(EXIT_DATA, "out of memory for %lu frames of %lu vertices",
                    (unsigned long)batch, (unsigned long)V);
    } else if ((st = open_output(enc, o->output)) != STM_OK) {
        rc = report(EXIT_DATA, "%s: %s", o->output,
                    detail_or_status(stm_encoder_error_detail(enc), st));
    } else {
        t0 = now_seconds();
        rc = push_all_frames(enc, in, o, buf, times, batch);
        if (rc == 0) {
            st = stm_encoder_finish(enc);
            /* Renamed to the output, or removed: nothing for the handler any more (an
             * interruption from here on leaves a complete output, or none). */
            interrupt_set_file(NULL);
            if (st != STM_OK && st != STM_WARNING_TARGET_MISSED)
                rc = report(EXIT_DATA, "%s: %s", o->output,
                            detail_or_status(stm_encoder_error_detail(enc), st));
        }
        if (rc == 0) {
            uint64_t bytes = stm_encoder_bytes_written(enc);
            stm_error_stats es;
            stm_encoder_stats(enc, &es);
            printf("encoded %s -> %s: %llu frames, %lu vertices, %llu bytes, %.4f bpvf, "
                   "%.2f s\n",
                   o->input, o->output, (unsigned long long)in->num_frames,
                   (unsigned long)V, (unsigned long long)bytes,
                   stm_metric_bpvf(bytes, V, in->num_frames), now_seconds() - t0);
            printf("achieved: KG %.4g %%, motion error %.4g %%, largest error %.4g", es.kg_percent,
                   es.motion_percent, es.max_error);
            if (!isnan(es.sted))
                printf(", STED %.4g (segments on their own)", es.sted);
            {
                stm_normal_error ne;
                if (stm_encoder_normal_error(enc, &ne) == STM_OK && ne.counted)
                    printf(", vertex normals %.3g deg mean, %.3g p95 (largest segment's)",
                           ne.mean_deg, ne.p95_deg);
            }
            printf("\n");
            if (st == STM_WARNING_TARGET_MISSED) {
                /* The file is complete; a miss is never a plain success (issue 14). */
                if (o->accept_miss)
                    warning("%s: %s (kept: --accept-miss)", o->output,
                            stm_encoder_error_detail(enc));
                else
                    rc = report(EXIT_MISSED, "%s: %s; the file is kept (give --accept-miss to "
                                             "exit 0)",
                                o->output, stm_encoder_error_detail(enc));
            }
        }
    }
    free(buf);
    free(times);
    return rc;
}

int cmd_encode(int argc, char **argv)
{
    encode_options o;
    encode_input in;
    stm_encoder *enc = NULL;
    int rc;

    memset(&in, 0, sizeof in);
    if (stm_encoder_create(&enc, NULL) != STM_OK)
        return report(EXIT_DATA, "out of memory");
    rc = parse_encode_args(argc, argv, enc, &o);
    if (rc == 0 && !o.help_shown) {
        interrupt_install();
        if (is_directory(o.output))
            rc = report(EXIT_DATA, "encode: the output %s is a directory", o.output);
        else if ((rc = refuse_output_is_input(&o, NULL)) == 0 &&
                 (rc = open_encode_input(&o, &in)) == 0)
            rc = refuse_output_is_input(&o, in.reader);
        if (rc == 0) {
            in.use_times = use_file_times(in.reader, o.input);
            if (o.max_error_rel > 0)
                rc = set_max_error_rel(enc, o.input, o.max_error_rel);
        }
        if (rc == 0)
            rc = prepare_blas_for_encoder(enc); /* cli_blas.c: under a memory limit */
        if (rc == 0)
            rc = run_encoder(enc, &in, &o);
    }
    stm_encoder_free(enc); /* removes the temporary file if unfinished */
    interrupt_set_file(NULL);
    stm_aio_reader_close(in.reader);
    stm_aio_mesh_free(&in.mesh);
    return rc;
}
