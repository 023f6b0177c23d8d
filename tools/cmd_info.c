/*
 * cmd_info.c - `stm info`: the header, segments and sizes of a .stm file, as text or
 * as the JSON object documented in tools/README.md.
 */
#include "cli_common.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

void print_info_help(FILE *out)
{
    fprintf(out,
            "usage: stm info IN.stm [--json]\n"
            "\n"
            "Prints the header (vertices, cells, frames, format version, recorded\n"
            "parameters), every segment (frames, case, codec, groups, bytes), the total\n"
            "size and the bits per vertex per frame.  --json prints one JSON object\n"
            "(keys documented in tools/README.md).\n");
}

typedef struct segment_row {
    uint64_t first_frame;
    uint32_t num_frames;
    uint64_t bytes;
    uint32_t seg_case, codec, num_groups;
    uint32_t *group_vertices;
    uint32_t *group_components;
} segment_row;

int cmd_info(int argc, char **argv)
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
