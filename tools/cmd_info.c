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
            "parameters), every segment (frames, case, codec, groups, bytes), every\n"
            "point and cell array (dtype, components, static or not, the bound it was\n"
            "coded with, bytes, bits per value, the largest and RMS error the encoder\n"
            "measured), the total size and the bits per vertex per frame.  --json\n"
            "prints one JSON object (keys documented in tools/README.md).\n");
}

typedef struct segment_row {
    uint64_t first_frame;
    uint32_t num_frames;
    uint64_t bytes;
    uint32_t seg_case, codec, num_groups;
    uint32_t *group_vertices;
    uint32_t *group_components;
    stm_error_stats stats; /* what the encoder recorded (format 1.2) */
    double origin[3];
} segment_row;

/* What `stm info` prints, read from the decoder once. */
typedef struct file_info {
    const char *input;
    stm_decoder *dec; /* still open: the parameters and the truncated flag */
    uint32_t num_vertices, num_segments;
    uint64_t num_frames, file_size, conn_bytes;
    size_t num_cells, conn_size;
    uint32_t conn_encoding; /* the CONN chunk's (1..4, stm_decoder_connectivity_encoding) */
    unsigned format_version;
    double bpvf, bpvf_nc; /* the whole file; without the CONN chunk (if known) */
    double *times;        /* every frame's */
    segment_row *rows;    /* num_segments */
    stm_error_stats stats; /* the whole file's */
    unsigned precision;   /* of the input: 32 or 64 */
    uint32_t num_arrays;  /* format 1.3 */
    stm_array_info *array_info;
    stm_array_stats *array_stats;
    uint64_t array_bytes; /* all arrays' coded values */
} file_info;

static void file_info_free(file_info *fi)
{
    uint32_t s;
    if (fi->rows)
        for (s = 0; s < fi->num_segments; ++s) {
            free(fi->rows[s].group_vertices);
            free(fi->rows[s].group_components);
        }
    free(fi->rows);
    free(fi->times);
    free(fi->array_info);
    free(fi->array_stats);
    stm_decoder_free(fi->dec);
}

/* The command line; 0 with *help_shown after --help. */
static int parse_info_args(int argc, char **argv, const char **input, int *json,
                           int *help_shown)
{
    args a;
    int rc;
    args_init(&a, "info", argc, argv);
    while (args_next(&a)) {
        if (a.positional) {
            if (*input)
                return report(EXIT_USAGE, "info: one input expected, got '%s' and '%s'",
                              *input, a.positional);
            *input = a.positional;
        } else if (args_is(&a, "--help", "-h")) {
            print_info_help(stdout);
            *help_shown = 1;
            return 0;
        } else if (args_is(&a, "--json", NULL)) {
            if ((rc = reject_inline_value(&a)) != 0)
                return rc;
            *json = 1;
        } else {
            return unknown_option(&a);
        }
    }
    if (!*input)
        return report(EXIT_USAGE, "info: no input given (see 'stm info --help')");
    return 0;
}

/* The row of segment s: its header, then its groups. */
static int read_segment(file_info *fi, uint32_t s)
{
    segment_row *r = &fi->rows[s];
    uint32_t g;
    stm_status st = stm_decoder_segment_info(fi->dec, s, &r->first_frame, &r->num_frames,
                                             &r->bytes, &r->seg_case, &r->codec,
                                             &r->num_groups);
    if (st == STM_OK) {
        r->group_vertices = (uint32_t *)calloc(r->num_groups + 1, sizeof(uint32_t));
        r->group_components = (uint32_t *)calloc(r->num_groups + 1, sizeof(uint32_t));
        if (!r->group_vertices || !r->group_components)
            return report(EXIT_DATA, "out of memory");
        for (g = 0; g < r->num_groups && st == STM_OK; ++g)
            st = stm_decoder_segment_group(fi->dec, s, g, &r->group_vertices[g],
                                           &r->group_components[g]);
    }
    if (st == STM_OK)
        st = stm_decoder_segment_stats(fi->dec, s, &r->stats);
    if (st == STM_OK)
        st = stm_decoder_segment_origin(fi->dec, s, r->origin);
    if (st != STM_OK)
        return report(EXIT_DATA, "%s: segment %lu: %s", fi->input, (unsigned long)s,
                      detail_or_status(stm_decoder_error_detail(fi->dec), st));
    return 0;
}

/* Every array's declaration and recorded figures (format 1.3). */
static int read_arrays(file_info *fi)
{
    uint32_t i;
    stm_status st = STM_OK;
    fi->num_arrays = stm_decoder_num_arrays(fi->dec);
    if (!fi->num_arrays)
        return 0;
    fi->array_info = (stm_array_info *)calloc(fi->num_arrays, sizeof *fi->array_info);
    fi->array_stats = (stm_array_stats *)calloc(fi->num_arrays, sizeof *fi->array_stats);
    if (!fi->array_info || !fi->array_stats)
        return report(EXIT_DATA, "out of memory");
    for (i = 0; i < fi->num_arrays && st == STM_OK; ++i) {
        st = stm_decoder_array_info(fi->dec, i, &fi->array_info[i]);
        if (st == STM_OK)
            st = stm_decoder_array_stats(fi->dec, i, &fi->array_stats[i]);
        fi->array_bytes += fi->array_stats[i].bytes;
    }
    if (st != STM_OK)
        return report(EXIT_DATA, "%s: array %lu: %s", fi->input, (unsigned long)(i - 1),
                      detail_or_status(stm_decoder_error_detail(fi->dec), st));
    return 0;
}

/* Bits per stored value of an array. */
static double array_bits_per_value(const stm_array_stats *a)
{
    return a->num_values ? 8.0 * (double)a->bytes / (double)a->num_values : NAN;
}

/* Open the file and read everything that is printed. */
static int read_file_info(const char *input, file_info *fi)
{
    struct stat sb;
    stm_status st;
    uint32_t s;
    int rc;
    fi->input = input;
    if ((rc = open_decoder(input, &fi->dec)) != 0)
        return rc;
    if (stat(input, &sb) != 0)
        return report(EXIT_DATA, "cannot stat %s: %s", input, strerror(errno));
    fi->file_size = (uint64_t)sb.st_size;
    fi->num_vertices = stm_decoder_num_vertices(fi->dec);
    fi->num_frames = stm_decoder_num_frames(fi->dec);
    fi->num_segments = stm_decoder_num_segments(fi->dec);
    fi->num_cells = stm_decoder_num_cells(fi->dec);
    fi->conn_size = stm_decoder_connectivity_size(fi->dec);
    fi->format_version = stm_decoder_format_version(fi->dec);
    fi->conn_bytes = stm_decoder_connectivity_bytes(fi->dec);
    fi->conn_encoding = stm_decoder_connectivity_encoding(fi->dec);
    fi->bpvf = stm_metric_bpvf(fi->file_size, fi->num_vertices, fi->num_frames);
    if (fi->conn_bytes)
        fi->bpvf_nc = stm_metric_bpvf(fi->file_size - fi->conn_bytes, fi->num_vertices,
                                      fi->num_frames);
    fi->times = (double *)malloc((fi->num_frames ? (size_t)fi->num_frames : 1) *
                                 sizeof(double));
    fi->rows = (segment_row *)calloc(fi->num_segments ? fi->num_segments : 1,
                                     sizeof *fi->rows);
    if (!fi->times || !fi->rows)
        return report(EXIT_DATA, "out of memory");
    if (fi->num_frames && (st = stm_decoder_get_times(fi->dec, fi->times)) != STM_OK)
        return report(EXIT_DATA, "%s: %s", input,
                      detail_or_status(stm_decoder_error_detail(fi->dec), st));
    for (s = 0; s < fi->num_segments; ++s)
        if ((rc = read_segment(fi, s)) != 0)
            return rc;
    if (fi->num_segments && (st = stm_decoder_stats(fi->dec, &fi->stats)) != STM_OK)
        return report(EXIT_DATA, "%s: %s", input,
                      detail_or_status(stm_decoder_error_detail(fi->dec), st));
    fi->precision = stm_decoder_input_precision(fi->dec);
    if ((rc = read_arrays(fi)) != 0)
        return rc;
    return 0;
}

/* The names of the missed promises ("" when none), for the text and the JSON. */
static const char *missed_names(uint32_t missed, char *buf, size_t size)
{
    static const char *const names[] = {"kg", "motion", "bound", "sted", "array", "normal"};
    size_t k, used = 0;
    buf[0] = 0;
    for (k = 0; k < 6; ++k)
        if (missed & (1u << k)) {
            int n = snprintf(buf + used, size - used, "%s%s", used ? "," : "", names[k]);
            if (n < 0 || (size_t)n >= size - used)
                break;
            used += (size_t)n;
        }
    return buf;
}

/* The recorded figures as JSON members (null where not recorded). */
static void print_stats_json(FILE *o, const stm_error_stats *es)
{
    char names[64];
    fputs("\"kg_percent\": ", o);
    json_number(o, es->recorded ? es->kg_percent : NAN);
    fputs(", \"motion_percent\": ", o);
    json_number(o, es->recorded ? es->motion_percent : NAN);
    fputs(", \"max_error\": ", o);
    json_number(o, es->recorded ? es->max_error : NAN);
    fputs(", \"sted\": ", o);
    json_number(o, es->recorded ? es->sted : NAN);
    fputs(", \"missed\": ", o);
    if (es->recorded)
        json_string(o, missed_names(es->missed, names, sizeof names));
    else
        fputs("null", o);
}

/* ---------------------------------------------------------------------------------
 * JSON (keys in tools/README.md)
 * ------------------------------------------------------------------------------ */

/* A recorded parameter, 0 when the file does not have it. */
static double param_or_zero(const stm_decoder *dec, stm_param p)
{
    double v = 0;
    return stm_decoder_get_param(dec, p, &v) == STM_OK ? v : 0;
}

/* The rate control the file was written with, from its parameters (stm.h: the first
 * control set wins; none set is the visual default, target_kg 0, which files before
 * 0.6.0 cannot have): a key for the JSON and a sentence for the text. */
static const char *rate_control(const stm_decoder *dec, char *text, size_t size)
{
    double mean = param_or_zero(dec, STM_PARAM_TARGET_NORMAL);
    double p95 = param_or_zero(dec, STM_PARAM_TARGET_NORMAL_P95);
    if (param_or_zero(dec, STM_PARAM_CODEC) != STM_CODEC_TRAJECTORY) {
        snprintf(text, size, "omega (the paper's codecs promise no error)");
        return "omega";
    }
    if (param_or_zero(dec, STM_PARAM_MAX_ERROR) > 0 ||
        param_or_zero(dec, STM_PARAM_MAX_ERROR_REL) > 0) {
        snprintf(text, size, "error bound on every coordinate");
        return "bound";
    }
    if (param_or_zero(dec, STM_PARAM_STEP) > 0) {
        snprintf(text, size, "fixed step");
        return "step";
    }
    if (param_or_zero(dec, STM_PARAM_TARGET_STED) > 0) {
        snprintf(text, size, "STED target %g", param_or_zero(dec, STM_PARAM_TARGET_STED));
        return "sted";
    }
    if (param_or_zero(dec, STM_PARAM_TARGET_KG) > 0) {
        snprintf(text, size, "KG target %g %%", param_or_zero(dec, STM_PARAM_TARGET_KG));
        return "kg";
    }
    snprintf(text, size,
             "the visual default (STED <= %g, vertex normals <= %g deg mean and %g deg "
             "95th percentile, KG <= %g %%)",
             STM_VISUAL_STED, mean > 0 ? mean : STM_VISUAL_NORMAL_MEAN,
             p95 > 0 ? p95 : STM_VISUAL_NORMAL_P95, STM_VISUAL_KG);
    return "visual";
}

/* "params": every parameter this library knows that the file records. */
static void print_params_json(FILE *o, const stm_decoder *dec)
{
    int first_param = 1;
    unsigned i;
    fputs(",\n  \"params\": {", o);
    for (i = 0; i < stm_param_count(); ++i) {
        const stm_param p = stm_param_at(i);
        const char *name = stm_param_name(p);
        double value;
        if (stm_decoder_get_param(dec, p, &value) != STM_OK)
            continue;
        fputs(first_param ? "\n    " : ",\n    ", o);
        first_param = 0;
        json_string(o, name);
        fputs(": ", o);
        json_number(o, value);
    }
    fputs(first_param ? "}" : "\n  }", o);
}

static void print_segments_json(FILE *o, const file_info *fi)
{
    uint32_t s, g;
    fprintf(o, ",\n  \"segments\": [");
    for (s = 0; s < fi->num_segments; ++s) {
        const segment_row *r = &fi->rows[s];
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
        fputs("], \"origin\": [", o);
        for (g = 0; g < 3; ++g) {
            json_number(o, r->origin[g]);
            fputs(g < 2 ? ", " : "], ", o);
        }
        print_stats_json(o, &r->stats);
        fputs("}", o);
    }
    fputs(fi->num_segments ? "\n  ]" : "]", o); /* the object is closed after the arrays */
}

static void print_arrays_json(FILE *o, const file_info *fi)
{
    uint32_t i;
    fprintf(o, ",\n  \"array_bytes\": %llu", (unsigned long long)fi->array_bytes);
    fprintf(o, ",\n  \"arrays\": [");
    for (i = 0; i < fi->num_arrays; ++i) {
        const stm_array_info *a = &fi->array_info[i];
        const stm_array_stats *st = &fi->array_stats[i];
        fprintf(o, "%s\n    {\"name\": ", i ? "," : "");
        json_string(o, a->name);
        fprintf(o, ", \"association\": \"%s\", \"dtype\": \"%s\", \"components\": %lu, "
                   "\"static\": %s, \"bound\": ",
                a->association == STM_CELL_DATA ? "cell" : "point", stm_dtype_name(a->dtype),
                (unsigned long)a->components, (a->flags & STM_ARRAY_STATIC) ? "true" : "false");
        json_number(o, st->bound);
        fputs(", \"max_error_rel\": ", o);
        json_number(o, a->max_error_rel);
        fputs(", \"reference_range\": ", o);
        json_number(o, a->reference_range);
        fprintf(o, ", \"bytes\": %llu, \"values\": %llu, \"bits_per_value\": ",
                (unsigned long long)st->bytes, (unsigned long long)st->num_values);
        json_number(o, array_bits_per_value(st));
        fputs(", \"max_error\": ", o);
        json_number(o, st->max_error);
        fputs(", \"rms_error\": ", o);
        json_number(o, st->rms_error);
        fprintf(o, ", \"exact_values\": %llu, \"missed\": %s}",
                (unsigned long long)st->exact_values, st->missed ? "true" : "false");
    }
    fprintf(o, "%s]\n}\n", fi->num_arrays ? "\n  " : "");
}

static void print_info_json(const file_info *fi)
{
    FILE *o = stdout;
    uint64_t F = fi->num_frames;
    unsigned fv = fi->format_version;
    fputs("{\n  \"file\": ", o);
    json_string(o, fi->input);
    fprintf(o, ",\n  \"format_version\": \"%u.%u\"", fv >> 8, fv & 0xffu);
    fprintf(o, ",\n  \"vertices\": %lu", (unsigned long)fi->num_vertices);
    fprintf(o, ",\n  \"cells\": %llu", (unsigned long long)fi->num_cells);
    fprintf(o, ",\n  \"connectivity_size\": %llu", (unsigned long long)fi->conn_size);
    fprintf(o, ",\n  \"connectivity_encoding\": %lu", (unsigned long)fi->conn_encoding);
    fprintf(o, ",\n  \"frames\": %llu", (unsigned long long)F);
    fputs(",\n  \"first_time\": ", o);
    json_number(o, F ? fi->times[0] : NAN);
    fputs(",\n  \"last_time\": ", o);
    json_number(o, F ? fi->times[F - 1] : NAN);
    fprintf(o, ",\n  \"truncated\": %s",
            stm_decoder_is_truncated(fi->dec) ? "true" : "false");
    fprintf(o, ",\n  \"bytes\": %llu", (unsigned long long)fi->file_size);
    fputs(",\n  \"connectivity_bytes\": ", o);
    if (fi->conn_bytes)
        fprintf(o, "%llu", (unsigned long long)fi->conn_bytes);
    else
        fputs("null", o);
    fputs(",\n  \"bpvf\": ", o);
    json_number(o, fi->bpvf);
    fputs(",\n  \"bpvf_without_connectivity\": ", o);
    json_number(o, fi->conn_bytes ? fi->bpvf_nc : NAN);
    fprintf(o, ",\n  \"input_precision\": %u", fi->precision);
    fputs(",\n  \"achieved\": {", o);
    print_stats_json(o, &fi->stats);
    fputs("}", o);
    {
        char text[256];
        fputs(",\n  \"rate_control\": ", o);
        json_string(o, rate_control(fi->dec, text, sizeof text));
    }
    print_params_json(o, fi->dec);
    print_segments_json(o, fi);
    print_arrays_json(o, fi);
}

/* ---------------------------------------------------------------------------------
 * Text
 * ------------------------------------------------------------------------------ */

static void print_params_text(const stm_decoder *dec)
{
    unsigned i;
    printf("parameters:\n");
    for (i = 0; i < stm_param_count(); ++i) {
        const stm_param p = stm_param_at(i);
        const char *name = stm_param_name(p);
        double value;
        char vb[40];
        if (stm_decoder_get_param(dec, p, &value) != STM_OK)
            continue;
        format_double(vb, sizeof vb, value);
        printf("  %-12s %s\n", name, vb);
    }
}

/* The segment table; returns the bytes of all segments. */
static uint64_t print_segments_text(const file_info *fi)
{
    uint64_t seg_bytes = 0;
    uint32_t s, g;
    printf("segments:        %lu\n", (unsigned long)fi->num_segments);
    printf("  %5s  %-17s %4s %5s %6s %10s %9s %9s %10s %9s %-7s %s\n", "#", "frames", "case",
           "codec", "groups", "bytes", "KG %", "motion %", "max error", "STED", "missed",
           "vertices/components per group");
    for (s = 0; s < fi->num_segments; ++s) {
        const segment_row *r = &fi->rows[s];
        char range[48];
        snprintf(range, sizeof range, "%llu-%llu", (unsigned long long)r->first_frame,
                 (unsigned long long)(r->first_frame + r->num_frames - 1));
        char names[64];
        printf("  %5lu  %-17s %4lu %5lu %6lu %10llu %9.4g %9.4g %10.4g %9.4g %-7s ",
               (unsigned long)s, range, (unsigned long)r->seg_case, (unsigned long)r->codec,
               (unsigned long)r->num_groups, (unsigned long long)r->bytes,
               r->stats.kg_percent, r->stats.motion_percent, r->stats.max_error, r->stats.sted,
               !r->stats.recorded ? "-"
               : r->stats.missed  ? missed_names(r->stats.missed, names, sizeof names)
                                  : "no");
        for (g = 0; g < r->num_groups; ++g)
            printf("%s%lu/%lu", g ? " " : "", (unsigned long)r->group_vertices[g],
                   (unsigned long)r->group_components[g]);
        printf("\n");
        seg_bytes += r->bytes;
    }
    return seg_bytes;
}

/* The array table (format 1.3): what is stored of each array and how well. */
static void print_arrays_text(const file_info *fi)
{
    uint32_t i;
    if (!fi->num_arrays)
        return;
    printf("arrays:          %lu\n", (unsigned long)fi->num_arrays);
    printf("  %-24s %-5s %-7s %4s %-6s %11s %10s %9s %11s %11s %8s %s\n", "name", "of",
           "dtype", "comp", "kind", "bound", "bytes", "bits/val", "max error", "rms error",
           "exact", "missed");
    for (i = 0; i < fi->num_arrays; ++i) {
        const stm_array_info *a = &fi->array_info[i];
        const stm_array_stats *st = &fi->array_stats[i];
        char bound[32];
        if (st->bound > 0)
            snprintf(bound, sizeof bound, "%.4g", st->bound);
        else
            snprintf(bound, sizeof bound, "exact");
        printf("  %-24s %-5s %-7s %4lu %-6s %11s %10llu %9.4g %11.4g %11.4g %8llu %s\n",
               a->name, a->association == STM_CELL_DATA ? "cell" : "point",
               stm_dtype_name(a->dtype), (unsigned long)a->components,
               (a->flags & STM_ARRAY_STATIC) ? "static" : "varies", bound,
               (unsigned long long)st->bytes, array_bits_per_value(st), st->max_error,
               st->rms_error, (unsigned long long)st->exact_values, st->missed ? "YES" : "no");
    }
}

/* What each CONN encoding is (docs/format.md, docs/connectivity.md). */
static const char *conn_encoding_name(uint32_t encoding)
{
    switch (encoding) {
    case 1: return "the cell arrays deflated";
    case 2: return "the cells range coded in their order";
    case 3: return "the traversal coder, cells and vertices in the file's order";
    case 4: return "the order-keeping traversal coder";
    default: return "unknown";
    }
}

static void print_info_text(const file_info *fi)
{
    uint64_t F = fi->num_frames, seg_bytes;
    unsigned fv = fi->format_version;
    printf("file:            %s\n", fi->input);
    printf("format version:  %u.%u\n", fv >> 8, fv & 0xffu);
    printf("vertices:        %lu\n", (unsigned long)fi->num_vertices);
    printf("cells:           %llu (%llu point ids)\n", (unsigned long long)fi->num_cells,
           (unsigned long long)fi->conn_size);
    printf("connectivity:    encoding %lu (%s)\n", (unsigned long)fi->conn_encoding,
           conn_encoding_name(fi->conn_encoding));
    if (F)
        printf("frames:          %llu (times %g .. %g)\n", (unsigned long long)F,
               fi->times[0], fi->times[F - 1]);
    else
        printf("frames:          0\n");
    printf("truncated:       %s\n", stm_decoder_is_truncated(fi->dec) ? "yes" : "no");
    printf("input precision: float%u\n", fi->precision);
    if (fi->num_segments) {
        const segment_row *r0 = &fi->rows[0];
        printf("origin:          %.17g %.17g %.17g (segment 0)\n", r0->origin[0],
               r0->origin[1], r0->origin[2]);
    }
    if (fi->stats.recorded) {
        char names[64];
        char sted[48] = "";
        if (!isnan(fi->stats.sted))
            snprintf(sted, sizeof sted, ", STED %.4g", fi->stats.sted);
        printf("achieved:        KG %.4g %%, motion error %.4g %%, largest error %.4g%s%s%s\n",
               fi->stats.kg_percent, fi->stats.motion_percent, fi->stats.max_error, sted,
               fi->stats.missed ? "; MISSED: " : "",
               fi->stats.missed ? missed_names(fi->stats.missed, names, sizeof names) : "");
    } else {
        printf("achieved:        not recorded (format before 1.2)\n");
    }
    {
        char text[256];
        rate_control(fi->dec, text, sizeof text);
        printf("rate control:    %s\n", text);
    }
    print_params_text(fi->dec);
    seg_bytes = print_segments_text(fi);
    print_arrays_text(fi);
    printf("total bytes:     %llu (segments %llu", (unsigned long long)fi->file_size,
           (unsigned long long)seg_bytes);
    if (fi->conn_bytes)
        printf(", connectivity %llu", (unsigned long long)fi->conn_bytes);
    if (fi->num_arrays)
        printf(", arrays %llu", (unsigned long long)fi->array_bytes);
    printf(")\n");
    printf("bpvf:            %.4f", fi->bpvf);
    if (fi->conn_bytes)
        printf(" (%.4f without connectivity)", fi->bpvf_nc);
    if (fi->num_arrays)
        printf("; positions alone %.4f",
               stm_metric_bpvf(seg_bytes, fi->num_vertices, fi->num_frames));
    printf("\n");
}

int cmd_info(int argc, char **argv)
{
    const char *input = NULL;
    int json = 0, help_shown = 0, rc;
    file_info fi;

    memset(&fi, 0, sizeof fi);
    rc = parse_info_args(argc, argv, &input, &json, &help_shown);
    if (rc != 0 || help_shown)
        return rc;
    rc = read_file_info(input, &fi);
    if (rc == 0 && json)
        print_info_json(&fi);
    else if (rc == 0)
        print_info_text(&fi);
    file_info_free(&fi);
    return rc;
}
