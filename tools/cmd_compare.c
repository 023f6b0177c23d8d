/*
 * cmd_compare.c - `stm compare`: the KG error, motion error, STED, vertex-normal error and
 * maximum error between a reference animation and an approximation, each a .stm file or
 * any input format.
 */
#include "cli_common.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void print_compare_help(FILE *out)
{
    fprintf(out,
            "usage: stm compare A B [--mesh REST.obj] [--json]\n"
            "\n"
            "A is the reference (original), B the approximation.  Each is a .stm file, a\n"
            "PC2/MDD cache, or a directory/glob of OBJ frames; both need the same vertex\n"
            "and frame counts.  Prints the KG error (percent), the motion error\n"
            "(percent), STED (a fraction) and the vertex-normal error (the angle between\n"
            "A's and B's vertex normals in degrees: mean, 95th percentile, max), whose\n"
            "cells come from --mesh, else from A, else from B (unavailable without any),\n"
            "and the largest absolute coordinate error, also relative to the\n"
            "bounding-box diagonal of A.\n"
            "\n"
            "A .stm file written with --reorder 2 is compared in the input's vertex order:\n"
            "its vertices and cells are mapped back through its stm_original_point_ids.\n"
            "One written with --reorder 1 keeps no ids: a warning says so.\n"
            "\n"
            "options:\n"
            "  --mesh REST.obj   faces for STED and the normal error (nothing else)\n"
            "  --json            one JSON object (keys in tools/README.md)\n");
}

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
    an->xyz = alloc_frames_or_report(an->num_frames, an->num_vertices, path);
    return an->xyz ? 0 : EXIT_DATA;
}

/* A file written with STM_PARAM_REORDER 2: its frames and cells are mapped back to the
 * input's vertex order through stm_original_point_ids (checked to be a permutation).
 * 0, or an exit status. */
static int map_back_ids(const char *path, stm_decoder *dec, animation *an)
{
    uint32_t index, V = an->num_vertices, v, *ids, *seen;
    stm_array_info info;
    double reorder = 0;
    float *xyz;
    uint64_t f;
    size_t k;
    if (stm_decoder_find_array(dec, "stm_original_point_ids", STM_POINT_DATA, &index) !=
        STM_OK) {
        if (stm_decoder_get_param(dec, STM_PARAM_REORDER, &reorder) == STM_OK && reorder > 0)
            warning("%s was written with --reorder %g and keeps no original ids: its "
                    "vertices are compared in the file's order",
                    path, reorder);
        return 0;
    }
    if (stm_decoder_array_info(dec, index, &info) != STM_OK || info.dtype != STM_DTYPE_UINT32 ||
        info.components != 1)
        return report(EXIT_DATA, "%s: stm_original_point_ids is not one uint32 per vertex",
                      path);
    ids = (uint32_t *)malloc((size_t)V * sizeof(uint32_t) + 1);
    seen = (uint32_t *)calloc((size_t)V + 1, sizeof(uint32_t));
    xyz = an->num_frames ? alloc_frames_or_report(an->num_frames, V, path) : NULL;
    if (an->num_frames && !xyz) { /* reported */
        free(ids);
        free(seen);
        return EXIT_DATA;
    }
    if (!ids || !seen) {
        free(ids);
        free(seen);
        free(xyz);
        return report(EXIT_DATA, "%s: out of memory mapping the original ids", path);
    }
    if (stm_decoder_read_array(dec, index, 0, 1, ids) != STM_OK) {
        free(ids);
        free(seen);
        free(xyz);
        return report(EXIT_DATA, "%s: %s", path, stm_decoder_error_detail(dec));
    }
    for (v = 0; v < V; v++) {
        if (ids[v] >= V || seen[ids[v]]) {
            free(ids);
            free(seen);
            free(xyz);
            return report(EXIT_DATA, "%s: stm_original_point_ids is not a permutation", path);
        }
        seen[ids[v]] = 1;
    }
    for (f = 0; f < an->num_frames; f++)
        for (v = 0; v < V; v++)
            memcpy(xyz + (f * V + ids[v]) * 3, an->xyz + (f * V + v) * 3, 3 * sizeof(float));
    if (an->num_frames) {
        free(an->xyz);
        an->xyz = xyz;
    }
    for (k = 0; an->c.present && an->c.num_cells && k < an->c.offsets[an->c.num_cells]; k++)
        an->c.conn[k] = ids[an->c.conn[k]];
    free(ids);
    free(seen);
    return 0;
}

/* A .stm file, decoded whole. */
static int load_stm_file(const char *path, animation *an)
{
    stm_decoder *dec = NULL;
    stm_status st;
    int rc;
    if ((rc = open_decoder(path, &dec)) != 0)
        return rc;
    if (stm_decoder_is_truncated(dec))
        warning("%s is truncated (no valid index): using its %llu complete frames", path,
                (unsigned long long)stm_decoder_num_frames(dec));
    an->num_vertices = stm_decoder_num_vertices(dec);
    an->num_frames = stm_decoder_num_frames(dec);
    /* Every segment checked before the frames are sized from the header's counts. */
    if ((rc = check_segments(dec, path, 0, an->num_frames)) != 0 ||
        (rc = alloc_frames(an, path)) != 0) {
        stm_decoder_free(dec);
        return rc;
    }
    if (!cells_from_decoder(&an->c, dec)) {
        rc = report(EXIT_DATA, "%s: cannot read the cells: %s", path,
                    detail_or_status(stm_decoder_error_detail(dec), STM_ERROR_OUT_OF_MEMORY));
        stm_decoder_free(dec);
        return rc;
    }
    if (an->num_frames &&
        (st = stm_decoder_read_frames(dec, 0, an->num_frames, an->xyz)) != STM_OK) {
        rc = report(EXIT_DATA, "%s: %s", path,
                    detail_or_status(stm_decoder_error_detail(dec), st));
        stm_decoder_free(dec);
        return rc;
    }
    if ((rc = map_back_ids(path, dec, an)) != 0) {
        stm_decoder_free(dec);
        return rc;
    }
    if (an->c.num_cells == 0)
        cells_free(&an->c); /* a point cloud: no edges for STED */
    stm_decoder_free(dec);
    return 0;
}

/* A PC2/MDD cache or OBJ frames, read whole (with the cells of OBJ frames). */
static int load_animation_file(const char *path, animation *an)
{
    stm_aio_reader *r = NULL;
    char err[1024];
    size_t got = 0;
    const stm_aio_mesh *m;
    int rc;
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
    return 0;
}

/* Load a whole animation (.stm or any input format). */
static int load_animation(const char *path, animation *an)
{
    int rc;
    memset(an, 0, sizeof *an);
    rc = is_stm_path(path) ? load_stm_file(path, an) : load_animation_file(path, an);
    if (rc != 0)
        return rc;
    if (an->num_frames == 0)
        return report(EXIT_DATA, "%s holds no frame", path);
    return 0;
}

typedef struct compare_options {
    const char *inputs[2]; /* the reference A, the approximation B */
    const char *mesh_path;
    int json;
    int help_shown; /* --help: the help is printed, nothing else is done */
} compare_options;

/* The measures, NaN where unavailable. */
typedef struct comparison {
    stm_status kg_st, max_st, sted_st, motion_st, normal_st;
    double kg, max_abs, diag, sted, sted_s, sted_t, motion;
    stm_normal_error normal; /* valid when normal_st is STM_OK */
    const cells *sc;         /* the cells STED and the normal error used; NULL: none */
    const char *sted_source; /* the file they came from */
} comparison;

/* The command line; 0 with o->help_shown after --help. */
static int parse_compare_args(int argc, char **argv, compare_options *o)
{
    args a;
    int rc, n_inputs = 0;
    memset(o, 0, sizeof *o);
    args_init(&a, "compare", argc, argv);
    while (args_next(&a)) {
        if (a.positional) {
            if (n_inputs == 2)
                return report(EXIT_USAGE, "compare: two inputs expected, got a third: '%s'",
                              a.positional);
            o->inputs[n_inputs++] = a.positional;
        } else if (args_is(&a, "--help", "-h")) {
            print_compare_help(stdout);
            o->help_shown = 1;
            return 0;
        } else if (args_is(&a, "--json", NULL)) {
            if ((rc = reject_inline_value(&a)) != 0)
                return rc;
            o->json = 1;
        } else if (args_is(&a, "--mesh", NULL)) {
            if (!(o->mesh_path = args_value(&a)))
                return EXIT_USAGE;
        } else {
            return unknown_option(&a);
        }
    }
    if (n_inputs != 2)
        return report(EXIT_USAGE, "compare: two inputs expected (see 'stm compare --help')");
    return 0;
}

/* Both animations, which must have the same vertex and frame counts. */
static int load_both(const compare_options *o, animation *A, animation *B)
{
    int rc;
    if ((rc = load_animation(o->inputs[0], A)) != 0)
        return rc;
    if ((rc = load_animation(o->inputs[1], B)) != 0)
        return rc;
    if (A->num_vertices != B->num_vertices)
        return report(EXIT_DATA, "%s has %lu vertices but %s has %lu", o->inputs[0],
                      (unsigned long)A->num_vertices, o->inputs[1],
                      (unsigned long)B->num_vertices);
    if (A->num_frames != B->num_frames)
        return report(EXIT_DATA, "%s has %llu frames but %s has %llu", o->inputs[0],
                      (unsigned long long)A->num_frames, o->inputs[1],
                      (unsigned long long)B->num_frames);
    return 0;
}

/* The cells of STED and the normal error: those of --mesh (kept in *mesh and *mesh_cells),
 * else those of A, else of B; none if --mesh has no faces. */
static int choose_sted_cells(const compare_options *o, const animation *A,
                             const animation *B, stm_aio_mesh *mesh, cells *mesh_cells,
                             comparison *cmp)
{
    char err[1024];
    if (o->mesh_path) {
        if (is_directory(o->mesh_path))
            return report(EXIT_DATA, "compare: --mesh %s is a directory, not an OBJ file",
                          o->mesh_path);
        if (stm_aio_read_obj(o->mesh_path, mesh, err, sizeof err) != STM_AIO_OK)
            return report(EXIT_DATA, "%s", err);
        if (mesh->num_vertices != A->num_vertices)
            return report(EXIT_DATA, "the mesh %s has %lu vertices but %s has %lu",
                          o->mesh_path, (unsigned long)mesh->num_vertices, o->inputs[0],
                          (unsigned long)A->num_vertices);
        if (mesh->num_cells > 0) {
            if (!cells_from_mesh(mesh_cells, mesh))
                return report(EXIT_DATA, "out of memory");
            cmp->sc = mesh_cells;
            cmp->sted_source = o->mesh_path;
        }
    } else if (A->c.present) {
        cmp->sc = &A->c;
        cmp->sted_source = o->inputs[0];
    } else if (B->c.present) {
        cmp->sc = &B->c;
        cmp->sted_source = o->inputs[1];
    }
    return 0;
}

/* KG error, motion error, maximum error and (with cells) STED and the normal error of B
 * against A. */
static void measure(const animation *A, const animation *B, comparison *cmp)
{
    const cells *sc = cmp->sc;
    cmp->kg = cmp->max_abs = cmp->diag = cmp->sted = cmp->sted_s = cmp->sted_t = NAN;
    cmp->sted_st = cmp->normal_st = STM_ERROR_INVALID_ARGUMENT;
    cmp->kg_st = stm_metric_kg_error(A->num_vertices, A->num_frames, A->xyz, B->xyz,
                                     &cmp->kg);
    cmp->motion_st = stm_metric_motion_error(A->num_vertices, A->num_frames, A->xyz, B->xyz,
                                             NULL, NULL, &cmp->motion);
    if (cmp->motion_st != STM_OK)
        cmp->motion = NAN;
    cmp->max_st = stm_metric_max_error(A->num_vertices, A->num_frames, A->xyz, B->xyz,
                                       &cmp->max_abs, &cmp->diag);
    if (sc)
        cmp->sted_st = stm_metric_sted(A->num_vertices, A->num_frames, A->xyz, B->xyz,
                                       sc->num_cells, sc->types, sc->offsets, sc->conn, NULL,
                                       &cmp->sted, &cmp->sted_s, &cmp->sted_t);
    if (sc)
        cmp->normal_st = stm_metric_normal_error(A->num_vertices, A->num_frames, A->xyz,
                                                 B->xyz, sc->num_cells, sc->types,
                                                 sc->offsets, sc->conn, NULL, &cmp->normal);
    if (cmp->kg_st != STM_OK)
        cmp->kg = NAN;
    if (cmp->max_st != STM_OK)
        cmp->max_abs = cmp->diag = NAN;
    if (!sc || cmp->sted_st != STM_OK)
        cmp->sted = cmp->sted_s = cmp->sted_t = NAN;
}

/* The normal error's keys: numbers (null when unavailable or nothing was measured) and
 * the counts (null when unavailable). */
static void print_normal_json(FILE *out, const comparison *cmp)
{
    const int ok = cmp->normal_st == STM_OK;
    fputs(",\n  \"normal_mean_deg\": ", out);
    json_number(out, ok ? cmp->normal.mean_deg : NAN);
    fputs(",\n  \"normal_p95_deg\": ", out);
    json_number(out, ok ? cmp->normal.p95_deg : NAN);
    fputs(",\n  \"normal_max_deg\": ", out);
    json_number(out, ok ? cmp->normal.max_deg : NAN);
    if (ok)
        fprintf(out,
                ",\n  \"normal_counted\": %llu,\n  \"normal_degenerate\": %llu"
                ",\n  \"normal_faceless\": %lu",
                (unsigned long long)cmp->normal.counted,
                (unsigned long long)cmp->normal.degenerate,
                (unsigned long)cmp->normal.faceless);
    else
        fputs(",\n  \"normal_counted\": null,\n  \"normal_degenerate\": null"
              ",\n  \"normal_faceless\": null", out);
}

static void print_compare_json(const compare_options *o, const animation *A,
                               const comparison *cmp)
{
    FILE *out = stdout;
    fputs("{\n  \"reference\": ", out);
    json_string(out, o->inputs[0]);
    fputs(",\n  \"test\": ", out);
    json_string(out, o->inputs[1]);
    fprintf(out, ",\n  \"vertices\": %lu,\n  \"frames\": %llu",
            (unsigned long)A->num_vertices, (unsigned long long)A->num_frames);
    fputs(",\n  \"kg_percent\": ", out);
    json_number(out, cmp->kg);
    fputs(",\n  \"motion_percent\": ", out);
    json_number(out, cmp->motion);
    fputs(",\n  \"sted\": ", out);
    json_number(out, cmp->sted);
    fputs(",\n  \"sted_spatial\": ", out);
    json_number(out, cmp->sted_s);
    fputs(",\n  \"sted_temporal\": ", out);
    json_number(out, cmp->sted_t);
    fputs(",\n  \"sted_edges_from\": ", out);
    if (cmp->sted_source)
        json_string(out, cmp->sted_source);
    else
        fputs("null", out);
    print_normal_json(out, cmp);
    fputs(",\n  \"max_abs_error\": ", out);
    json_number(out, cmp->max_abs);
    fputs(",\n  \"bbox_diagonal\": ", out);
    json_number(out, cmp->diag);
    fputs(",\n  \"max_rel_error\": ", out);
    json_number(out, cmp->diag > 0 ? cmp->max_abs / cmp->diag : NAN);
    fputs("\n}\n", out);
}

static void print_compare_text(const compare_options *o, const animation *A,
                               const comparison *cmp)
{
    printf("reference:  %s\n", o->inputs[0]);
    printf("test:       %s\n", o->inputs[1]);
    printf("vertices:   %lu, frames: %llu\n", (unsigned long)A->num_vertices,
           (unsigned long long)A->num_frames);
    if (cmp->kg_st == STM_OK)
        printf("KG error:   %.6g %%\n", cmp->kg);
    else if (cmp->kg_st == STM_ERROR_INVALID_ARGUMENT)
        printf("KG error:   undefined (the reference never leaves its frame centroids)\n");
    else
        printf("KG error:   unavailable (%s)\n", stm_status_string(cmp->kg_st));
    if (cmp->motion_st == STM_OK)
        printf("motion:     %.6g %% (error of the displacement from frame 0, against it)\n",
               cmp->motion);
    else
        printf("motion:     undefined (the reference does not move)\n");
    if (!cmp->sc)
        printf("STED:       unavailable (no cells: give --mesh REST.obj)\n");
    else if (cmp->sted_st != STM_OK)
        printf("STED:       unavailable (%s)\n", stm_status_string(cmp->sted_st));
    else
        printf("STED:       %.6g (spatial %.6g, temporal %.6g; edges from %s)\n", cmp->sted,
               cmp->sted_s, cmp->sted_t, cmp->sted_source);
    if (!cmp->sc)
        printf("normals:    unavailable (no cells: give --mesh REST.obj)\n");
    else if (cmp->normal_st != STM_OK)
        printf("normals:    unavailable (%s)\n", stm_status_string(cmp->normal_st));
    else if (cmp->normal.counted == 0)
        printf("normals:    unavailable (no face, or every normal zero)\n");
    else
        printf("normals:    mean %.3f, p95 %.3f, max %.3f degrees (%llu vertex-frames; "
               "%llu zero normals and %lu vertices on no face left out)\n",
               cmp->normal.mean_deg, cmp->normal.p95_deg, cmp->normal.max_deg,
               (unsigned long long)cmp->normal.counted,
               (unsigned long long)cmp->normal.degenerate, (unsigned long)cmp->normal.faceless);
    if (cmp->max_st == STM_OK)
        printf("max error:  %.6g (%.6g of the bbox diagonal %.6g)\n", cmp->max_abs,
               cmp->diag > 0 ? cmp->max_abs / cmp->diag : 0.0, cmp->diag);
    else
        printf("max error:  unavailable (%s)\n", stm_status_string(cmp->max_st));
}

int cmd_compare(int argc, char **argv)
{
    compare_options o;
    animation A, B;
    cells mesh_cells;
    stm_aio_mesh mesh;
    comparison cmp;
    int rc;

    memset(&A, 0, sizeof A);
    memset(&B, 0, sizeof B);
    memset(&mesh_cells, 0, sizeof mesh_cells);
    memset(&mesh, 0, sizeof mesh);
    memset(&cmp, 0, sizeof cmp);
    rc = parse_compare_args(argc, argv, &o);
    if (rc != 0 || o.help_shown)
        return rc;
    rc = load_both(&o, &A, &B);
    if (rc == 0)
        rc = choose_sted_cells(&o, &A, &B, &mesh, &mesh_cells, &cmp);
    if (rc == 0) {
        measure(&A, &B, &cmp);
        if (o.json)
            print_compare_json(&o, &A, &cmp);
        else
            print_compare_text(&o, &A, &cmp);
    }
    animation_free(&A);
    animation_free(&B);
    cells_free(&mesh_cells);
    stm_aio_mesh_free(&mesh);
    return rc;
}
