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
            "frames.\n"
            "\n"
            "options:\n"
            "  -o, --output PATH   output\n"
            "  --frame T           decode only frame T (counted from 0)\n"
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

int cmd_decode(int argc, char **argv)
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
        warning("%s is truncated (no valid index): decoding its %llu complete frames", input,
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
            warning("the frame times of %s are not evenly spaced; PC2 stores start %g and "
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
