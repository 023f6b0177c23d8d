/*
 * cmd_encode.c - `stm encode`: a PC2/MDD cache (with the faces of --mesh) or a
 * sequence of OBJ frames, read batch by batch and pushed to the streaming encoder.
 */
#include "cli_common.h"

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

int cmd_encode(int argc, char **argv)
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
            warning("the frame times of %s do not increase (frame %llu: %g after %g); using "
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
