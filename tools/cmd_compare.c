/*
 * cmd_compare.c - `stm compare`: the KG error, STED and maximum error between a
 * reference animation and an approximation, each a .stm file or any input format.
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
            "and frame counts.  Prints the KG error (percent), STED (a fraction; its\n"
            "edges come from --mesh, else from the cells of A, else of B; unavailable\n"
            "without any) and the largest absolute coordinate error, also relative to\n"
            "the bounding-box diagonal of A.\n"
            "\n"
            "options:\n"
            "  --mesh REST.obj   faces for STED (also needed for nothing else)\n"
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
            warning("%s is truncated (no valid index): using its %llu complete frames", path,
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

int cmd_compare(int argc, char **argv)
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
